//! Field files read back: fields.h5 by hdf5_metno (and h5dump, h5py when present) with its
//! coordinates, units and mask descriptions; fields.vti, its vectors and tensors, by a small
//! parser here (and ParaView's pvpython when present, Glyph on V); a real run's fields.h5,
//! fields.vti and geometry.vtp against each other; the profile CSV, the refusal of non-finite
//! values, and `espm-post compare`. A missing h5dump, h5py or pvpython skips its test with a
//! message, and fails it when `CI` is set.

mod util;

use espm::grid::Grid;
use espm::kinematics::diff::EdgeOrder;
use espm::kinematics::fields::{VelocityField, kinematics};
use espm::output::h5::{read_h5, write_h5};
use espm::output::profile::write_profile;
use espm::output::vti::write_vti;
use espm::output::{Attr, FieldSet, OutputError, Quantity};
use espm::scene::Units;
use hdf5_metno as hdf5;
use hdf5_metno::types::{FixedAscii, VarLenUnicode};
use std::path::Path;
use std::process::Command;
use std::sync::{Mutex, MutexGuard};
use util::{DEBIAN_PYTHON, require_h5py, require_tool};

/// Serialises the tests that write HDF5 files or start processes. A child started while
/// another test thread has an HDF5 file open inherits its descriptor, and with it HDF5's
/// lock on the file, so that a later open of that file fails with "unable to lock file".
fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

fn grid() -> Grid {
    Grid {
        h: 0.5,
        i0: -3,
        j0: -1,
        nx: 7,
        ny: 4,
    }
}

/// Two fields on two masks with distinct values everywhere (finite values under a false mask
/// too, which must come out as NaN), and settings of both kinds.
fn field_set() -> FieldSet {
    let g = grid();
    let n = g.len();
    let valid: Vec<bool> = (0..n).map(|k| k % 5 != 2).collect();
    let ahead: Vec<bool> = (0..n).map(|k| g.x(g.coords(k).0) > -1.0).collect();
    let p: Vec<f64> = (0..n).map(|k| 0.1 * k as f64 - 1.0 / 3.0).collect();
    let mut q: Vec<f64> = (0..n).map(|k| (k as f64).sqrt() * 1e-7).collect();
    q[0] = f64::NAN; // outside `ahead`
    FieldSet::new(g, Units::Si)
        .with_mask("valid", "every node but each fifth", valid)
        .with_mask("ahead", "X > -1", ahead)
        .with_field("Dxx", Quantity::Rate, p, "valid")
        .with_field("pressure", Quantity::Stress, q, "ahead")
        .with_attr("spar", 0.6)
        .with_attr("edge", "second")
        .with_attr("phi_deg", 25.0)
}

/// `a` and `b` are equal bit for bit (so NaN equals NaN).
fn assert_bits(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(x.to_bits(), y.to_bits(), "{what}[{k}]: {x} vs {y}");
    }
}

#[test]
fn fields_h5_reads_back_exactly_with_hdf5_metno() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fields.h5");
    let set = field_set();
    write_h5(&set, &path).unwrap();

    let file = hdf5::File::open(&path).unwrap();
    let attr = |name: &str| -> f64 { file.attr(name).unwrap().read_scalar().unwrap() };
    assert_eq!(attr("X0"), -1.5);
    assert_eq!(attr("Y0"), -0.5);
    assert_eq!(attr("h"), 0.5);
    let nx: u64 = file.attr("nx").unwrap().read_scalar().unwrap();
    let ny: u64 = file.attr("ny").unwrap().read_scalar().unwrap();
    assert_eq!((nx, ny), (7, 4));
    for field in &set.fields {
        let ds = file.dataset(&field.name).unwrap();
        assert_eq!(ds.shape(), vec![4, 7], "{}: shape (ny, nx)", field.name);
        let values: Vec<f64> = ds.read_raw().unwrap();
        assert_bits(&values, &set.written_values(field), &field.name);
        let mask: VarLenUnicode = ds.attr("mask").unwrap().read_scalar().unwrap();
        assert_eq!(mask.as_str(), field.mask);
        // Row-major: [iy, ix] is node (ix, iy).
        let array = ds.read_2d::<f64>().unwrap();
        let (ix, iy) = (4, 2);
        let k = grid().index(ix, iy);
        assert_eq!(
            array[[iy, ix]].to_bits(),
            set.written_values(field)[k].to_bits()
        );
    }
    let q = file.dataset("pressure").unwrap().read_raw::<f64>().unwrap();
    assert!(
        q[0].is_nan() && q[grid().index(0, 1)].is_nan(),
        "NaN outside `ahead`"
    );
    let valid: Vec<u8> = file.dataset("masks/valid").unwrap().read_raw().unwrap();
    let want: Vec<u8> = set.masks[0].valid.iter().map(|&v| u8::from(v)).collect();
    assert_eq!(valid, want);
    let text = |loc: &hdf5::Location, name: &str| -> String {
        let s: VarLenUnicode = loc.attr(name).unwrap().read_scalar().unwrap();
        s.as_str().to_string()
    };
    assert_eq!(text(&file, "program"), "espm-post");
    assert_eq!(text(&file, "version"), env!("CARGO_PKG_VERSION"));
    assert_eq!(text(&file, "units"), "si");
    let x: Vec<f64> = file.dataset("X").unwrap().read_raw().unwrap();
    let y: Vec<f64> = file.dataset("Y").unwrap().read_raw().unwrap();
    assert_eq!(x, [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5], "X: the nodes' X");
    assert_eq!(y, [-0.5, 0.0, 0.5, 1.0], "Y: the nodes' Y");
    for (name, units, quantity) in [
        ("X", "m", "length"),
        ("Y", "m", "length"),
        ("Dxx", "1/s", "rate"),
        ("pressure", "Pa", "stress"),
    ] {
        let ds = file.dataset(name).unwrap();
        assert_eq!(text(&ds, "units"), units, "{name}");
        assert_eq!(text(&ds, "quantity"), quantity, "{name}");
    }
    // X and Y are dimension scales, attached to every field's and mask's two dimensions.
    for name in ["X", "Y"] {
        let ds = file.dataset(name).unwrap();
        let class: FixedAscii<16> = ds.attr("CLASS").unwrap().read_scalar().unwrap();
        assert_eq!(class.as_str(), "DIMENSION_SCALE", "{name}");
        let refs = ds.attr("REFERENCE_LIST").unwrap().shape();
        assert_eq!(
            refs,
            [set.fields.len() + set.masks.len()],
            "{name}: attached to"
        );
    }
    for name in ["Dxx", "masks/valid"] {
        let dims = file.dataset(name).unwrap().attr("DIMENSION_LIST").unwrap();
        assert_eq!(dims.shape(), [2], "{name}: a scale per dimension");
    }
    let ahead = file.dataset("masks/ahead").unwrap();
    assert_eq!(text(&ahead, "description"), "X > -1");
    let settings = file.group("settings").unwrap();
    let spar: f64 = settings.attr("spar").unwrap().read_scalar().unwrap();
    assert_eq!(spar, 0.6);
    let edge: VarLenUnicode = settings.attr("edge").unwrap().read_scalar().unwrap();
    assert_eq!(edge.as_str(), "second");
}

#[test]
fn fields_h5_round_trips_through_read_h5() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fields.h5");
    let set = field_set();
    write_h5(&set, &path).unwrap();
    let back = read_h5(&path).unwrap();
    assert_eq!(back.grid, set.grid);
    assert_eq!(back.masks, set.masks);
    assert_eq!(back.field_names(), set.field_names());
    assert_eq!(back.units, Units::Si);
    for (a, b) in back.fields.iter().zip(&set.fields) {
        assert_eq!(a.mask, b.mask);
        assert_eq!(a.quantity, b.quantity);
        assert_bits(&a.values, &set.written_values(b), &a.name);
    }
    let mut attrs = set.attrs.clone();
    attrs.sort_by(|a, b| a.0.cmp(&b.0));
    assert_eq!(back.attrs, attrs, "settings come back in name order");
}

#[test]
fn h5dump_reads_fields_h5() {
    let _serial = serial();
    if !require_tool("h5dump") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fields.h5");
    write_h5(&field_set(), &path).unwrap();
    let out = Command::new("h5dump").arg(&path).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "DATASET \"Dxx\"",
        "DATASPACE  SIMPLE { ( 4, 7 ) / ( 4, 7 ) }",
        "ATTRIBUTE \"spar\"",
        "DATASET \"valid\"",
        "(0,0): -0.333333, -0.233333, nan, -0.0333333",
    ] {
        assert!(
            text.contains(needle),
            "h5dump output lacks {needle:?}:\n{text}"
        );
    }
}

#[test]
fn h5py_reads_fields_h5() {
    let _serial = serial();
    if !require_h5py() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fields.h5");
    let set = field_set();
    write_h5(&set, &path).unwrap();
    let script = r#"
import sys, h5py, math
f = h5py.File(sys.argv[1], "r")
d = f["Dxx"]
print(d.shape[0], d.shape[1], d.dtype)
print(repr(float(d[2, 4])), math.isnan(d[0, 2]))
print(f.attrs["X0"], f.attrs["Y0"], f.attrs["h"], f.attrs["layout"])
print(f["settings"].attrs["spar"], f["settings"].attrs["edge"], int(f["masks/valid"][0, 2]))
print(f["pressure"].attrs["mask"])
print(f["X"][:].tolist(), f["Y"][:].tolist(), f["pressure"].attrs["units"], f.attrs["version"])
"#;
    let out = Command::new(DEBIAN_PYTHON)
        .args(["-c", script])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "4 7 float64");
    let k = grid().index(4, 2);
    let want = set.fields[0].values[k];
    assert_eq!(lines[1], format!("{want:?} True"));
    assert!(
        lines[2].starts_with("-1.5 -0.5 0.5 row-major"),
        "{}",
        lines[2]
    );
    assert_eq!(lines[3], "0.6 second 0");
    assert_eq!(lines[4], "ahead");
    assert_eq!(
        lines[5],
        format!(
            "[-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5] [-0.5, 0.0, 0.5, 1.0] Pa {}",
            env!("CARGO_PKG_VERSION")
        )
    );
}

/// A parsed `fields.vti`: the ImageData attributes and the point arrays.
struct Vti {
    whole_extent: String,
    origin: String,
    spacing: String,
    /// The `PointData` tag's text (its active Scalars, Vectors, Tensors).
    point_data: String,
    /// (name, type, components, bytes) of every point array.
    arrays: Vec<(String, String, usize, Vec<u8>)>,
}

/// The value of attribute `name` in the tag text `tag`.
fn xml_attr(tag: &str, name: &str) -> String {
    let key = format!(" {name}=\"");
    let start = tag
        .find(&key)
        .unwrap_or_else(|| panic!("no {name} in {tag}"))
        + key.len();
    tag[start..start + tag[start..].find('"').unwrap()].to_string()
}

/// Parses the subset of VTK XML ImageData the writer uses (raw appended arrays), checking
/// its structure.
fn parse_vti(file: &[u8]) -> Vti {
    let marker = b"<AppendedData encoding=\"raw\">";
    let appended = file
        .windows(marker.len())
        .position(|w| w == marker)
        .expect("no raw <AppendedData>");
    let text = std::str::from_utf8(&file[..appended]).expect("the XML part is text");
    let underscore = appended + file[appended..].iter().position(|&b| b == b'_').unwrap();
    let data = &file[underscore + 1..];
    assert!(text.starts_with("<?xml version=\"1.0\"?>"));
    let tag = |name: &str| -> &str {
        let start = text
            .find(&format!("<{name} "))
            .unwrap_or_else(|| panic!("no <{name}>"));
        &text[start..start + text[start..].find('>').unwrap()]
    };
    let vtk = tag("VTKFile");
    assert_eq!(xml_attr(vtk, "type"), "ImageData");
    assert_eq!(xml_attr(vtk, "byte_order"), "LittleEndian");
    assert_eq!(xml_attr(vtk, "header_type"), "UInt64");
    let image = tag("ImageData");
    assert_eq!(
        xml_attr(tag("Piece"), "Extent"),
        xml_attr(image, "WholeExtent")
    );
    let mut arrays = Vec::new();
    let mut end = 0;
    let mut rest = text;
    while let Some(start) = rest.find("<DataArray ") {
        let open_end = start + rest[start..].find("/>").unwrap();
        let open = &rest[start..open_end];
        assert_eq!(xml_attr(open, "format"), "appended");
        let components: usize = xml_attr(open, "NumberOfComponents").parse().unwrap();
        let offset: usize = xml_attr(open, "offset").parse().unwrap();
        assert_eq!(offset, end, "arrays follow each other");
        let count = u64::from_le_bytes(data[offset..offset + 8].try_into().unwrap()) as usize;
        end = offset + 8 + count;
        arrays.push((
            xml_attr(open, "Name"),
            xml_attr(open, "type"),
            components,
            data[offset + 8..end].to_vec(),
        ));
        rest = &rest[open_end..];
    }
    for closing in ["</PointData>", "</Piece>", "</ImageData>"] {
        assert!(text.contains(closing), "{closing} missing");
    }
    assert_eq!(&data[end..], b"\n  </AppendedData>\n</VTKFile>\n");
    Vti {
        whole_extent: xml_attr(image, "WholeExtent"),
        origin: xml_attr(image, "Origin"),
        spacing: xml_attr(image, "Spacing"),
        point_data: text[text.find("<PointData").unwrap()..]
            .split('>')
            .next()
            .unwrap()
            .to_string(),
        arrays,
    }
}

#[test]
fn fields_vti_parses_back_to_the_same_grid_and_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fields.vti");
    let set = field_set();
    write_vti(&set, &path).unwrap();
    let vti = parse_vti(&std::fs::read(&path).unwrap());
    assert_eq!(vti.whole_extent, "0 6 0 3 0 0");
    assert_eq!(vti.origin, "-1.5 -0.5 0");
    assert_eq!(vti.spacing, "0.5 0.5 0.5");
    let names: Vec<&str> = vti.arrays.iter().map(|a| a.0.as_str()).collect();
    assert_eq!(names, ["Dxx", "pressure", "valid", "ahead"]);
    for (field, (_, ty, components, bytes)) in set.fields.iter().zip(&vti.arrays) {
        assert_eq!((ty.as_str(), *components), ("Float64", 1));
        let values: Vec<f64> = bytes
            .chunks(8)
            .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
            .collect();
        assert_bits(&values, &set.written_values(field), &field.name);
    }
    for (mask, (_, ty, _, bytes)) in set.masks.iter().zip(&vti.arrays[2..]) {
        assert_eq!(ty, "UInt8");
        let want: Vec<u8> = mask.valid.iter().map(|&v| u8::from(v)).collect();
        assert_eq!(bytes, &want);
    }
}

#[test]
fn paraview_reads_fields_vti() {
    let _serial = serial();
    if !require_tool("pvpython") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fields.vti");
    let set = field_set();
    write_vti(&set, &path).unwrap();
    let script = r#"
import sys, math
from vtkmodules.vtkIOXML import vtkXMLImageDataReader
r = vtkXMLImageDataReader()
r.SetFileName(sys.argv[1])
r.Update()
im = r.GetOutput()
pd = im.GetPointData()
print(*im.GetDimensions(), *im.GetOrigin(), *im.GetSpacing())
print(*[pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())])
d = pd.GetArray("Dxx")
print(repr(d.GetValue(18)), math.isnan(d.GetValue(2)), pd.GetArray("valid").GetValue(2))
x = im.GetPoint(18)
print(x[0], x[1])
"#;
    let out = Command::new("pvpython")
        .args(["-c", script])
        .arg(&path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("ERROR"), "{stderr}");
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "7 4 1 -1.5 -0.5 0.0 0.5 0.5 0.5");
    assert_eq!(lines[1], "Dxx pressure valid ahead");
    assert_eq!(lines[2], format!("{:?} True 0", set.fields[0].values[18]));
    let (ix, iy) = grid().coords(18);
    assert_eq!(lines[3], format!("{:?} {:?}", grid().x(ix), grid().y(iy)));
}

/// `field_set` with a velocity and a stress on `valid`, the vector `V` and the tensor `sigma`.
fn composite_set() -> FieldSet {
    let n = grid().len();
    let f = |scale: f64| {
        (0..n)
            .map(|k| scale * (k as f64 + 1.0))
            .collect::<Vec<f64>>()
    };
    field_set()
        .with_field("vx", Quantity::Velocity, f(1.0), "valid")
        .with_field("vy", Quantity::Velocity, f(-2.0), "valid")
        .with_field("sxx", Quantity::Stress, f(3.0), "valid")
        .with_field("sxy", Quantity::Stress, f(0.5), "valid")
        .with_field("syy", Quantity::Stress, f(-4.0), "valid")
        .with_vector("V", ["vx", "vy"])
        .with_tensor("sigma", ["sxx", "sxy", "syy"])
}

/// The Float64 values of a point array's bytes.
fn floats(bytes: &[u8]) -> Vec<f64> {
    bytes
        .chunks(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect()
}

#[test]
fn fields_vti_holds_v_as_a_vector_and_sigma_as_a_tensor() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fields.vti");
    let set = composite_set();
    write_vti(&set, &path).unwrap();
    let vti = parse_vti(&std::fs::read(&path).unwrap());
    let names: Vec<&str> = vti.arrays.iter().map(|a| a.0.as_str()).collect();
    assert_eq!(
        names,
        ["Dxx", "pressure", "V", "sigma", "valid", "ahead"],
        "the components of V and sigma are written only in them"
    );
    assert!(
        vti.point_data
            .contains(r#"Scalars="Dxx" Vectors="V" Tensors="sigma""#),
        "{}",
        vti.point_data
    );
    let array = |name: &str| vti.arrays.iter().find(|a| a.0 == name).unwrap();
    let (_, ty, components, bytes) = array("V");
    assert_eq!((ty.as_str(), *components), ("Float64", 3));
    let v = floats(bytes);
    let (_, _, components, bytes) = array("sigma");
    assert_eq!(*components, 6);
    let sigma = floats(bytes);
    let field = |name: &str| set.written_values(set.field(name).unwrap());
    let (vx, vy) = (field("vx"), field("vy"));
    let (sxx, sxy, syy) = (field("sxx"), field("sxy"), field("syy"));
    let valid = &set.mask("valid").unwrap().valid;
    for k in 0..grid().len() {
        let (vk, sk) = (&v[3 * k..3 * k + 3], &sigma[6 * k..6 * k + 6]);
        if valid[k] {
            assert_eq!(vk, [vx[k], vy[k], 0.0], "V at node {k}");
            // VTK's symmetric order: xx, yy, zz, xy, yz, xz.
            let want = [sxx[k], syy[k], 0.0, sxy[k], 0.0, 0.0];
            assert_eq!(sk, want, "sigma at node {k}");
        } else {
            assert!(
                vk.iter().chain(sk).all(|x| x.is_nan()),
                "node {k} is masked"
            );
        }
    }
    assert!(!valid[2], "the set masks node 2");
}

#[test]
fn paraview_reads_the_vector_and_the_tensor_and_glyphs_v() {
    let _serial = serial();
    if !require_tool("pvpython") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fields.vti");
    write_vti(&composite_set(), &path).unwrap();
    let script = r#"
import sys
from paraview.simple import Calculator, XMLImageDataReader, Glyph
from paraview import servermanager as sm
r = XMLImageDataReader(FileName=[sys.argv[1]])
im = sm.Fetch(r)
pd = im.GetPointData()
v, s = pd.GetVectors(), pd.GetTensors()
print(v.GetName(), v.GetNumberOfComponents(), s.GetName(), s.GetNumberOfComponents())
print(*v.GetTuple3(18), *s.GetTuple6(18))
g = Glyph(Input=r, GlyphType="Arrow", OrientationArray=["POINTS", "V"],
          ScaleArray=["POINTS", "No scale array"], GlyphMode="All Points")
g.UpdatePipeline()
print(sm.Fetch(g).GetNumberOfPoints() > 0)
for name in ["V", "sigma"]:
    a = r.PointData[name]
    print(name, *[a.GetComponentName(c) for c in range(a.GetNumberOfComponents())])
c = Calculator(Input=r, Function="V_X + sigma_XY")
c.UpdatePipeline()
print(sm.Fetch(c).GetPointData().GetArray("Result").GetTuple1(18))
"#;
    let out = Command::new("pvpython")
        .args(["--force-offscreen-rendering", "-c", script])
        .arg(&path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("ERROR"), "{stderr}");
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0], "V 3 sigma 6",
        "a 6-component array is read as a tensor"
    );
    let n = 19.0;
    // V (x, y, 0), then sigma in VTK's symmetric order (xx, yy, zz, xy, yz, xz).
    let want = [n, -2.0 * n, 0.0, 3.0 * n, -4.0 * n, 0.0, 0.5 * n, 0.0, 0.0];
    let want: Vec<String> = want.iter().map(|x| format!("{x:?}")).collect();
    assert_eq!(lines[1], want.join(" "));
    assert_eq!(lines[2], "True", "Glyph made arrows from V");
    // The components a user colours by, or names in the Calculator (V_X, sigma_XY).
    assert_eq!(lines[3], "V X Y Z");
    assert_eq!(lines[4], "sigma XX YY ZZ XY YZ XZ");
    assert_eq!(
        lines[5],
        format!("{:?}", n + 0.5 * n),
        "V_X + sigma_XY at node 18"
    );
}

#[test]
fn profile_csv_holds_every_field_along_the_row() {
    let dir = tempfile::tempdir().unwrap();
    let set = field_set();
    let path = write_profile(&set, 0.5, dir.path()).unwrap();
    assert_eq!(path.file_name().unwrap(), "profile_y0.5.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "X,Dxx,pressure,valid,ahead");
    let iy = 2; // Y = (−1 + 2) h = 0.5
    for (ix, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let k = grid().index(ix, iy);
        assert_eq!(cells[0].parse::<f64>().unwrap(), grid().x(ix));
        for (c, field) in cells[1..3].iter().zip(&set.fields) {
            let got: f64 = c.parse().unwrap();
            assert_eq!(got.to_bits(), set.written_values(field)[k].to_bits());
        }
        assert_eq!(cells[3], if set.masks[0].valid[k] { "1" } else { "0" });
        assert_eq!(cells[4], if set.masks[1].valid[k] { "1" } else { "0" });
    }
    assert_eq!(text.lines().count(), 1 + grid().nx);
    let e = write_profile(&set, 0.7, dir.path()).unwrap_err();
    assert!(matches!(e, OutputError::RowOffGrid { .. }), "{e}");
    assert!(write_profile(&set, 9.0, dir.path()).is_err());
}

#[test]
fn non_finite_values_inside_a_mask_are_refused_and_nothing_is_written() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let h5 = dir.path().join("fields.h5");
    let vti = dir.path().join("fields.vti");
    write_h5(&field_set(), &h5).unwrap();
    let before = std::fs::read(&h5).unwrap();
    let mut bad = field_set();
    bad.fields[1].values[10] = f64::NAN; // node 10 is ahead: inside the mask
    let e = write_h5(&bad, &h5).unwrap_err();
    assert!(e.to_string().contains("`pressure` at node (3, 1)"), "{e}");
    assert!(matches!(
        write_vti(&bad, &vti),
        Err(OutputError::NonFinite { .. })
    ));
    assert!(write_profile(&bad, 0.0, dir.path()).is_err());
    let mut bad = field_set();
    bad.fields[1].values[0] = f64::INFINITY; // masked, but not NaN
    assert!(matches!(
        write_h5(&bad, &h5),
        Err(OutputError::NonFinite { .. })
    ));
    assert_eq!(
        std::fs::read(&h5).unwrap(),
        before,
        "the earlier file is untouched"
    );
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["fields.h5"], "no temporary or partial file is left");
}

#[test]
fn a_write_into_a_directory_that_cannot_be_made_fails_with_the_path() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    // A missing directory is created (util::fs::write_atomic); one under a file cannot be.
    std::fs::write(dir.path().join("file"), b"").unwrap();
    let path = dir.path().join("file/such/dir/fields.vti");
    let e = write_vti(&field_set(), &path).unwrap_err();
    assert!(e.to_string().contains("file/such/dir"), "{e}");
    assert!(write_h5(&field_set(), &dir.path().join("file/fields.h5")).is_err());
    write_vti(&field_set(), &dir.path().join("new/dir/fields.vti")).unwrap();
}

/// Kinematics of a simple shear of rate `rate` on a 12 × 8 grid, as a FieldSet.
fn shear_set(rate: f64, h: f64) -> FieldSet {
    let g = Grid {
        h,
        i0: 0,
        j0: 0,
        nx: 12,
        ny: 8,
    };
    let n = g.len();
    let valid: Vec<bool> = (0..n).map(|k| k != 40).collect();
    let vx = (0..n).map(|k| rate * g.y(g.coords(k).1)).collect();
    let w = VelocityField {
        grid: g,
        t: 0.0,
        vx,
        vy: vec![0.0; n],
        valid,
    };
    let k = kinematics(&[w], 50.0, EdgeOrder::Second, None)
        .unwrap()
        .remove(0);
    FieldSet::kinematics(&k, Units::Lj).with_attr("rate", rate)
}

#[test]
fn kinematics_field_sets_carry_the_documented_names() {
    let set = shear_set(1.0, 0.5);
    assert_eq!(
        set.field_names(),
        [
            "vx",
            "vy",
            "Lxx",
            "Lxy",
            "Lyx",
            "Lyy",
            "Dxx",
            "Dxy",
            "Dyy",
            "Dnorm",
            "dilatation",
            "spin",
            "Dnn",
            "Dtt",
            "Dnt",
            "ax",
            "ay"
        ]
    );
    assert!(set.check().is_ok());
    assert_eq!(set.attrs[0], ("t".to_string(), Attr::Number(0.0)));
    let composites: Vec<(&str, Vec<&str>)> = set
        .composites
        .iter()
        .map(|c| {
            (
                c.name.as_str(),
                c.components.iter().map(String::as_str).collect(),
            )
        })
        .collect();
    assert_eq!(
        composites,
        [
            ("V", vec!["vx", "vy"]),
            ("a", vec!["ax", "ay"]),
            ("D", vec!["Dxx", "Dxy", "Dyy"])
        ]
    );
    let quantity = |name: &str| set.field(name).unwrap().quantity;
    assert_eq!(quantity("vy"), Quantity::Velocity);
    assert_eq!(quantity("spin"), Quantity::Rate);
    assert_eq!(quantity("ax"), Quantity::Acceleration);
}

fn espm_post(args: &[&Path]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_espm-post"))
        .arg("compare")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn compare_along_a_row_and_for_chosen_fields() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.h5"), dir.path().join("b.h5"));
    write_h5(&shear_set(1.0, 0.5), &a).unwrap();
    write_h5(&shear_set(2.0, 0.5), &b).unwrap();
    let row = Path::new("--profile-y=1.5");
    let field = Path::new("--field=vx,Dnt");
    let out = espm_post(&[&a, &b, row, field]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("along the row Y = 1.5"), "{text}");
    let fields: Vec<&str> = text.lines().skip(4).map(|l| &l[..3]).collect();
    assert_eq!(fields, ["vx ", "Dnt"], "{text}");
    // Row Y = 1.5 holds node 40 (ix = 4, iy = 3), which is masked: 11 shared nodes.
    // Both fields scale with the rate: e_rel = |1 − 2| / |1 + 2| = 1/3.
    for line in text.lines().skip(4) {
        let cells: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(cells[1..], ["11", "0.333333", "0.333333"], "{text}");
    }
    let out = espm_post(&[&a, &b, Path::new("--field=pressure")]);
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        !out.status.success() && err.contains("no field `pressure`"),
        "{err}"
    );
    let junk = dir.path().join("junk.h5");
    std::fs::write(&junk, b"not hdf5").unwrap();
    let out = espm_post(&[&a, &junk]);
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!out.status.success() && err.contains("junk.h5"), "{err}");
}

#[test]
fn compare_prints_e_rel_between_two_runs() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.h5"), dir.path().join("b.h5"));
    write_h5(&shear_set(1.0, 0.5), &a).unwrap();
    write_h5(&shear_set(3.0, 0.5), &b).unwrap();
    let out = espm_post(&[&a, &b]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    // Dxy = 1/2 and 3/2 at every shared node: |f1 − f2| / |f1 + f2| = 1/2.
    let line = text.lines().find(|l| l.starts_with("Dxy")).expect(&text);
    let cells: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(cells[2..], ["0.500000", "0.500000"], "{text}");
    let valid = shear_set(1.0, 0.5).masks[0]
        .valid
        .iter()
        .filter(|&&v| v)
        .count();
    assert_eq!(cells[1], valid.to_string());
    // Dxx vanishes in both runs: e_rel is undefined, and says so.
    let line = text.lines().find(|l| l.starts_with("Dxx")).expect(&text);
    assert!(line.contains("undefined"), "{text}");
    assert!(text.contains(&a.display().to_string()), "{text}");
}

#[test]
fn compare_refuses_different_grids_and_names_both_files() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.h5"), dir.path().join("b.h5"));
    write_h5(&shear_set(1.0, 0.5), &a).unwrap();
    write_h5(&shear_set(1.0, 0.25), &b).unwrap();
    let out = espm_post(&[&a, &b]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("grids differ"), "{err}");
    assert!(err.contains("a.h5") && err.contains("b.h5"), "{err}");
    assert!(err.contains("h = 0.25"), "{err}");
}

/// The numbers of the ASCII `DataArray` named `name` (or, for `name` = "Points", the
/// points') in a `.vtp` text.
fn vtp_array(text: &str, name: &str) -> Vec<f64> {
    let key = if name == "Points" {
        "<Points>".to_string()
    } else {
        format!("Name=\"{name}\"")
    };
    let key = text.find(&key).unwrap_or_else(|| panic!("no {name}"));
    // The first DataArray that ends after the key: the named one, or the first of <Points>.
    let close = key + text[key..].find("</DataArray>").unwrap();
    let open = text[..close].rfind("<DataArray").unwrap();
    let body = &text[open..close];
    let body = &body[body.find('>').unwrap() + 1..];
    body.split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

/// Where `fields.vti` holds the fields that make up its vectors and tensors: the array, its
/// components and the component (VTK's symmetric order xx, yy, zz, xy, yz, xz for a tensor).
const IN_COMPOSITES: [(&str, &str, usize, usize); 10] = [
    ("vx", "V", 3, 0),
    ("vy", "V", 3, 1),
    ("ax", "a", 3, 0),
    ("ay", "a", 3, 1),
    ("Dxx", "D", 6, 0),
    ("Dyy", "D", 6, 1),
    ("Dxy", "D", 6, 3),
    ("sxx", "sigma", 6, 0),
    ("syy", "sigma", 6, 1),
    ("sxy", "sigma", 6, 3),
];

/// A run on the LIGGGHTS fixture writes one set of masked fields to both files: every field of
/// `fields.h5` is in `fields.vti` bit for bit, once (as its own array, or as its component of
/// `V`, `a`, `D` or `sigma`, whose out-of-plane components are 0 or NaN), p and σ are NaN
/// exactly off `bed` (no 0 above the free surface), and `geometry.vtp` holds the face and a
/// free surface above every `bed` node.
#[test]
fn a_run_writes_the_same_masked_fields_to_h5_and_vti_and_its_geometry() {
    let _serial = serial();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let fixture = util::repo("fixtures/liggghts/plough_small");
    let o = util::espm_post(&[fixture.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", util::text(&o));
    let set = read_h5(&out.join("fields.h5")).unwrap();
    let vti = parse_vti(&std::fs::read(out.join("fields.vti")).unwrap());
    let array = |name: &str| {
        let a = vti.arrays.iter().find(|a| a.0 == name);
        a.unwrap_or_else(|| panic!("no {name} in fields.vti"))
    };
    for f in &set.fields {
        let values = match IN_COMPOSITES.iter().find(|c| c.0 == f.name) {
            Some(&(_, composite, n, c)) => {
                let a = array(composite);
                assert_eq!(a.2, n, "{composite}'s components");
                floats(&a.3).chunks(n).map(|node| node[c]).collect()
            }
            None => floats(&array(&f.name).3),
        };
        assert_bits(&values, &f.values, &f.name);
    }
    let names: Vec<&str> = vti.arrays.iter().map(|a| a.0.as_str()).collect();
    for (name, ..) in IN_COMPOSITES {
        assert!(!names.contains(&name), "{name} is written twice: {names:?}");
    }
    for (composite, out_of_plane) in [("V", &[2][..]), ("D", &[2, 4, 5]), ("sigma", &[2, 4, 5])] {
        let a = array(composite);
        for (k, node) in floats(&a.3).chunks(a.2).enumerate() {
            let masked = node[0].is_nan();
            for &c in out_of_plane {
                assert!(
                    node[c] == 0.0 || (masked && node[c].is_nan()),
                    "{composite} component {c} at node {k}: {}",
                    node[c]
                );
            }
        }
    }
    let bed = &set.mask("bed").unwrap().valid;
    let bytes: Vec<u8> = bed.iter().map(|&b| u8::from(b)).collect();
    assert_eq!(array("bed").3, bytes, "the mask bed");
    let p = &set.field("pressure").unwrap().values;
    for (k, v) in p.iter().enumerate() {
        assert_eq!(v.is_nan(), !bed[k], "p at node {k}: {v}, bed {}", bed[k]);
    }
    let zeros = p.iter().filter(|&&v| v == 0.0).count();
    assert_eq!(zeros, 0, "p = 0 is written at {zeros} nodes");
    check_geometry(
        &std::fs::read_to_string(out.join("geometry.vtp")).unwrap(),
        &set,
    );
}

/// The face from the tip up the 50° line to the blade's top (4.876 above the tip in the
/// fixture's deck), then the free surface through grid columns, above each column's `bed`.
fn check_geometry(text: &str, set: &FieldSet) {
    let xyz = vtp_array(text, "Points");
    let offsets = vtp_array(text, "offsets");
    let parts = vtp_array(text, "part");
    assert_eq!(parts.len(), offsets.len());
    assert_eq!(parts[0], 0.0, "the face first");
    assert_eq!(offsets[0], 2.0, "the face is one segment");
    assert!(parts[1..].iter().all(|&p| p == 1.0), "{parts:?}");
    let tan = 50f64.to_radians().tan();
    assert_eq!(&xyz[..3], [0.0, 0.0, 0.0], "the face starts at the tip");
    let (x, y) = (xyz[3], xyz[4]);
    assert!(
        (x + y / tan).abs() < 1e-9 && (y - 4.876).abs() < 0.01,
        "face top ({x}, {y})"
    );
    let g = set.grid;
    let bed = &set.mask("bed").unwrap().valid;
    let surface: Vec<(f64, f64)> = xyz[6..].chunks(3).map(|p| (p[0], p[1])).collect();
    for ix in 0..g.nx {
        let top = (0..g.ny)
            .filter(|&iy| bed[g.index(ix, iy)])
            .map(|iy| g.y(iy))
            .fold(f64::NEG_INFINITY, f64::max);
        let ys = surface.iter().find(|s| (s.0 - g.x(ix)).abs() < 1e-9);
        match ys {
            Some(&(_, ys)) => assert!(top <= ys + 1e-9, "X = {}: bed at {top} > Y_s {ys}", g.x(ix)),
            None => assert!(top.is_infinite(), "X = {}: bed nodes, no surface", g.x(ix)),
        }
    }
}
