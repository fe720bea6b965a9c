//! `fields.vti`: a [`FieldSet`] as VTK XML ImageData (ParaView: File ▸ Open).
//!
//! One piece with `WholeExtent = "0 nx−1 0 ny−1 0 0"`, `Origin = "X0 Y0 0"` (node (0, 0)) and
//! `Spacing = "h h h"`; VTK's point order (X fastest) is the fields' row-major order. Every
//! field that is no component of a vector or tensor is a `Float64` point array, NaN outside
//! its mask (ParaView shows NaN in its "NaN colour" and thresholds ignore it); then every
//! vector ([`super::CompositeKind::Vector`], e.g. `V`) a 3-component `Float64` array (x, y, 0),
//! and every tensor (e.g. `D`, `sigma`) a 6-component one in VTK's order of a symmetric
//! tensor (xx, yy, zz, xy, yz, xz), which ParaView reads as a tensor and whose components it
//! names `XX` … `XZ`: the tensor of the plane, its out-of-plane components 0 (for σ that is
//! not a plane-strain σ_zz); a node outside the components' mask is NaN in every component.
//! A field that makes up a vector or tensor is written only there, once (`vx` is `V`'s X,
//! `sxy` is `sigma`'s XY); `fields.h5` holds every field as its own dataset. The first
//! scalar field, vector and tensor are `PointData`'s active `Scalars`, `Vectors` and
//! `Tensors` (ParaView's Glyph orients by the active vectors). Last, every mask is a `UInt8`
//! point array (1 valid, 0 not), e.g. `valid`. The arrays are `format="appended"`: after the
//! XML, `<AppendedData encoding="raw">`, an underscore, then per array a UInt64
//! little-endian byte count and the little-endian values, each array's `offset` counted from
//! the byte after the underscore (`header_type="UInt64"`, `byte_order="LittleEndian"`). This
//! is what ParaView's own writer puts out by default; raw binary keeps NaN exact and is a
//! quarter smaller than base64. Settings are not written here (they are in `fields.h5`). The
//! file obeys the writing rules of [`crate::output`].

use super::{Composite, CompositeKind, Field, FieldSet, Mask, OutputError};
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

/// Writes `set` to `path` (normally `OUT/fields.vti`) through [`crate::util::fs::write_with`]
/// (a fresh private file, every write and its `fsync` checked, then renamed over `path`).
pub fn write_vti(set: &FieldSet, path: &Path) -> Result<(), OutputError> {
    crate::util::fs::write_with(path, |tmp| {
        let mut file = std::fs::File::create_new(tmp).map_err(io_err(tmp))?;
        write_vti_to(set, &mut file, tmp)
    })
}

/// Checks `set` and writes it as `fields.vti` into `out`, in order: the XML head (each
/// array's offset follows from the arrays' sizes), then each array's appended block as soon
/// as it is made (one array in memory at a time), then the tail. An I/O error names `path`,
/// the file `out` writes.
pub fn write_vti_to(set: &FieldSet, out: &mut impl Write, path: &Path) -> Result<(), OutputError> {
    set.check()?;
    let arrays = arrays(set);
    out.write_all(xml_head(set, &arrays).as_bytes())
        .map_err(io_err(path))?;
    let mut block = Vec::new();
    for a in &arrays {
        block.clear();
        block.extend_from_slice(&(a.bytes(set) as u64).to_le_bytes());
        a.append_values(set, &mut block);
        out.write_all(&block).map_err(io_err(path))?;
    }
    out.write_all(b"\n  </AppendedData>\n</VTKFile>\n")
        .map_err(io_err(path))
}

/// The [`OutputError::Io`] of writing `path`.
fn io_err(path: &Path) -> impl Fn(std::io::Error) -> OutputError + '_ {
    |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// One point array of the file.
enum Array<'a> {
    /// A field that is no component of a vector or tensor.
    Scalar(&'a Field),
    Composite(&'a Composite),
    Mask(&'a Mask),
}

/// The point arrays in the order written: fields, vectors and tensors, masks.
fn arrays(set: &FieldSet) -> Vec<Array<'_>> {
    let component = |f: &Field| {
        set.composites
            .iter()
            .any(|c| c.components.contains(&f.name))
    };
    let scalars = set.fields.iter().filter(|f| !component(f));
    scalars
        .map(Array::Scalar)
        .chain(set.composites.iter().map(Array::Composite))
        .chain(set.masks.iter().map(Array::Mask))
        .collect()
}

impl Array<'_> {
    fn name(&self) -> &str {
        match self {
            Array::Scalar(f) => &f.name,
            Array::Composite(c) => &c.name,
            Array::Mask(m) => &m.name,
        }
    }

    /// Its VTK type.
    fn ty(&self) -> &'static str {
        match self {
            Array::Mask(_) => "UInt8",
            _ => "Float64",
        }
    }

    /// Its VTK components: 1, or 3 for a vector and 6 for a symmetric tensor.
    fn components(&self) -> usize {
        match self {
            Array::Composite(c) => layout(c.kind).len(),
            _ => 1,
        }
    }

    /// Bytes of its values.
    fn bytes(&self, set: &FieldSet) -> usize {
        let size = if matches!(self, Array::Mask(_)) { 1 } else { 8 };
        size * self.components() * set.grid.len()
    }

    /// Appends its little-endian values, point by point, to `out`. A field is NaN outside
    /// its mask; a composite takes its components' values in place, 0 out of the plane,
    /// every component NaN where the components' mask is false; a mask is 1 or 0. `set` is
    /// checked ([`FieldSet::check`]).
    fn append_values(&self, set: &FieldSet, out: &mut Vec<u8>) {
        let mask = |name: &str| &set.mask(name).expect("checked mask").valid;
        match self {
            Array::Scalar(f) => {
                for (v, &valid) in f.values.iter().zip(mask(&f.mask)) {
                    out.extend_from_slice(&if valid { *v } else { f64::NAN }.to_le_bytes());
                }
            }
            Array::Composite(c) => {
                let parts: Vec<&Field> = c
                    .components
                    .iter()
                    .map(|n| set.field(n).expect("checked composite"))
                    .collect();
                let layout = layout(c.kind);
                for (k, &valid) in mask(&parts[0].mask).iter().enumerate() {
                    for slot in layout {
                        let v = match slot {
                            _ if !valid => f64::NAN,
                            Some(p) => parts[*p].values[k],
                            None => 0.0,
                        };
                        out.extend_from_slice(&v.to_le_bytes());
                    }
                }
            }
            Array::Mask(m) => out.extend(m.valid.iter().map(|&v| u8::from(v))),
        }
    }
}

/// Where each VTK component of a composite of `kind` comes from: one of its parts, or `None`
/// for 0.
fn layout(kind: CompositeKind) -> &'static [Option<usize>] {
    match kind {
        CompositeKind::Vector => &[Some(0), Some(1), None],
        // xx, yy, zz, xy, yz, xz: VTK's order of a symmetric tensor's six components.
        CompositeKind::Tensor => &[Some(0), Some(2), None, Some(1), None, None],
    }
}

/// The XML up to and including the underscore that starts the appended data.
fn xml_head(set: &FieldSet, arrays: &[Array]) -> String {
    let g = set.grid;
    let extent = format!(
        "0 {} 0 {} 0 0",
        g.nx.saturating_sub(1),
        g.ny.saturating_sub(1)
    );
    let (x0, y0) = (g.i0 as f64 * g.h, g.j0 as f64 * g.h);
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n",
    );
    let _ = writeln!(
        s,
        "  <ImageData WholeExtent=\"{extent}\" Origin=\"{x0:?} {y0:?} 0\" Spacing=\"{h:?} {h:?} {h:?}\">",
        h = g.h
    );
    let _ = writeln!(s, "    <Piece Extent=\"{extent}\">");
    let _ = writeln!(s, "      <PointData{}>", active_arrays(arrays));
    let mut offset = 0;
    for a in arrays {
        let _ = writeln!(
            s,
            "        <DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" \
             format=\"appended\" offset=\"{offset}\"/>",
            a.ty(),
            a.name(),
            a.components()
        );
        offset += 8 + a.bytes(set);
    }
    s.push_str("      </PointData>\n      <CellData>\n      </CellData>\n");
    s.push_str("    </Piece>\n  </ImageData>\n  <AppendedData encoding=\"raw\">\n   _");
    s
}

/// `PointData`'s attributes naming the active scalars, vectors and tensors (the first of each
/// written).
fn active_arrays(arrays: &[Array]) -> String {
    let scalar = arrays.iter().find(|a| matches!(a, Array::Scalar(_)));
    let composite = |kind| {
        let of_kind = |a: &&Array| matches!(a, Array::Composite(c) if c.kind == kind);
        arrays.iter().find(of_kind).map(Array::name)
    };
    [
        ("Scalars", scalar.map(Array::name)),
        ("Vectors", composite(CompositeKind::Vector)),
        ("Tensors", composite(CompositeKind::Tensor)),
    ]
    .into_iter()
    .filter_map(|(key, name)| name.map(|n| format!(" {key}=\"{n}\"")))
    .collect()
}
