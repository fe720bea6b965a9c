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

use super::{Composite, CompositeKind, Field, FieldSet, OutputError};
use rayon::prelude::*;
use std::fmt::Write;
use std::path::Path;

/// Writes `set` to `path` (normally `OUT/fields.vti`) with
/// [`crate::util::fs::write_atomic_parts`] (every write and its `fsync` checked).
pub fn write_vti(set: &FieldSet, path: &Path) -> Result<(), OutputError> {
    let parts = vti_parts(set)?;
    let parts: Vec<&[u8]> = parts.iter().map(Vec::as_slice).collect();
    Ok(crate::util::fs::write_atomic_parts(path, &parts)?)
}

/// The bytes of `fields.vti`, in the order they are written: the XML head, each array's
/// appended block, the tail.
pub fn vti_parts(set: &FieldSet) -> Result<Vec<Vec<u8>>, OutputError> {
    set.check()?;
    let blocks = appended_blocks(set);
    let mut parts = vec![xml_head(set, &blocks).into_bytes()];
    parts.extend(blocks.into_iter().map(|b| b.bytes));
    parts.push(b"\n  </AppendedData>\n</VTKFile>\n".to_vec());
    Ok(parts)
}

/// One point array: its VTK type, name, components and appended block (byte count and
/// values).
struct Block<'a> {
    ty: &'static str,
    name: &'a str,
    components: usize,
    bytes: Vec<u8>,
}

/// The appended blocks of every array: fields, vectors and tensors, masks.
fn appended_blocks(set: &FieldSet) -> Vec<Block<'_>> {
    let floats = |name, components, values: Vec<f64>| Block {
        ty: "Float64",
        name,
        components,
        bytes: block(
            8 * values.len(),
            values.iter().flat_map(|v| v.to_le_bytes()),
        ),
    };
    let scalars = scalar_fields(set);
    let fields = scalars
        .par_iter()
        .map(|f| floats(f.name.as_str(), 1, set.written_values(f)));
    let composites = set.composites.par_iter().map(|c| {
        let (components, values) = composite_values(set, c);
        floats(c.name.as_str(), components, values)
    });
    let masks = set.masks.par_iter().map(|m| Block {
        ty: "UInt8",
        name: m.name.as_str(),
        components: 1,
        bytes: block(m.valid.len(), m.valid.iter().map(|&v| u8::from(v))),
    });
    fields.chain(composites).chain(masks).collect()
}

/// The fields written as scalar arrays: those that are no component of a vector or tensor.
fn scalar_fields(set: &FieldSet) -> Vec<&Field> {
    let component = |f: &Field| {
        set.composites
            .iter()
            .any(|c| c.components.contains(&f.name))
    };
    set.fields.iter().filter(|f| !component(f)).collect()
}

/// The VTK components of composite `c` (3 for a vector, 6 for a symmetric tensor) and their values,
/// point by point: its components' written values in place, 0 out of the plane, every
/// component NaN where the components' mask is false. `c` is checked ([`FieldSet::check`]).
fn composite_values(set: &FieldSet, c: &Composite) -> (usize, Vec<f64>) {
    let parts: Vec<Vec<f64>> = c
        .components
        .iter()
        .map(|n| set.written_values(set.field(n).expect("checked composite")))
        .collect();
    // Where each VTK component comes from: a part, or None for 0.
    let layout: &[Option<usize>] = match c.kind {
        CompositeKind::Vector => &[Some(0), Some(1), None],
        // xx, yy, zz, xy, yz, xz: VTK's order of a symmetric tensor's six components.
        CompositeKind::Tensor => &[Some(0), Some(2), None, Some(1), None, None],
    };
    let mut values = Vec::with_capacity(layout.len() * set.grid.len());
    for (k, first) in parts[0].iter().enumerate() {
        let masked = first.is_nan();
        values.extend(layout.iter().map(|slot| match slot {
            _ if masked => f64::NAN,
            Some(p) => parts[*p][k],
            None => 0.0,
        }));
    }
    (layout.len(), values)
}

/// An appended block: the UInt64 count of the `len` bytes `data`, then `data`.
fn block(len: usize, data: impl Iterator<Item = u8>) -> Vec<u8> {
    let mut out = Vec::with_capacity(8 + len);
    out.extend_from_slice(&(len as u64).to_le_bytes());
    out.extend(data);
    out
}

/// The XML up to and including the underscore that starts the appended data.
fn xml_head(set: &FieldSet, blocks: &[Block]) -> String {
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
    let _ = writeln!(s, "      <PointData{}>", active_arrays(set));
    let mut offset = 0;
    for b in blocks {
        let _ = writeln!(
            s,
            "        <DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" \
             format=\"appended\" offset=\"{offset}\"/>",
            b.ty, b.name, b.components
        );
        offset += b.bytes.len();
    }
    s.push_str("      </PointData>\n      <CellData>\n      </CellData>\n");
    s.push_str("    </Piece>\n  </ImageData>\n  <AppendedData encoding=\"raw\">\n   _");
    s
}

/// `PointData`'s attributes naming the active scalars, vectors and tensors (the first of each
/// written).
fn active_arrays(set: &FieldSet) -> String {
    let first = |kind| {
        set.composites
            .iter()
            .find(|c| c.kind == kind)
            .map(|c| c.name.as_str())
    };
    [
        (
            "Scalars",
            scalar_fields(set).first().map(|f| f.name.as_str()),
        ),
        ("Vectors", first(CompositeKind::Vector)),
        ("Tensors", first(CompositeKind::Tensor)),
    ]
    .into_iter()
    .filter_map(|(key, name)| name.map(|n| format!(" {key}=\"{n}\"")))
    .collect()
}
