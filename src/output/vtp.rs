//! Polylines of the plane as VTK XML PolyData (`geometry.vtp`: the plough's face and the free
//! surface, for ParaView to draw over `fields.vti`).
//!
//! One piece: every [`Polyline`] is one VTK line cell through its points, at Z = 0 in the
//! plough frame (the frame of `fields.vti`); the cell array `part` (`Int32`) holds each line's
//! [`Polyline::part`], so that ParaView can colour or threshold by it. Everything is ASCII
//! (the files are small), numbers in Rust's shortest round-trip form. A non-finite
//! coordinate, or a line of fewer than two points, is an error. The pipeline writes the text
//! into the run's [`crate::util::fs::OutputSet`].

use super::OutputError;
use std::fmt::Write;
use std::path::Path;

/// A line through `points` (X, Y), tagged with the code `part`.
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    pub part: i32,
    pub points: Vec<[f64; 2]>,
}

/// The text of a `.vtp` file holding `lines`, in order. `path` names the file in errors.
pub fn vtp_text(lines: &[Polyline], path: &Path) -> Result<String, OutputError> {
    check(lines, path)?;
    let points: usize = lines.iter().map(|l| l.points.len()).sum();
    let mut s = String::from("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n  <PolyData>\n",
    );
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{points}\" NumberOfVerts=\"0\" NumberOfLines=\"{}\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"0\">",
        lines.len()
    );
    let xyz = lines
        .iter()
        .flat_map(|l| &l.points)
        .map(|[x, y]| format!("{x:?} {y:?} 0"));
    push_array(
        &mut s,
        "<Points>",
        "type=\"Float64\" NumberOfComponents=\"3\"",
        xyz,
    );
    s.push_str("      </Points>\n");
    let mut ends = Vec::with_capacity(lines.len());
    let mut end = 0;
    for l in lines {
        end += l.points.len();
        ends.push(end);
    }
    s.push_str("      <Lines>\n");
    push_array(
        &mut s,
        "",
        "type=\"Int64\" Name=\"connectivity\"",
        (0..points).map(|k| k.to_string()),
    );
    push_array(
        &mut s,
        "",
        "type=\"Int64\" Name=\"offsets\"",
        ends.iter().map(|e| e.to_string()),
    );
    s.push_str("      </Lines>\n");
    push_array(
        &mut s,
        "<CellData Scalars=\"part\">",
        "type=\"Int32\" Name=\"part\"",
        lines.iter().map(|l| l.part.to_string()),
    );
    s.push_str("      </CellData>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    Ok(s)
}

/// Appends `open` (a section's opening tag, or nothing) and an ASCII `DataArray` with
/// attributes `attrs` holding `values`.
fn push_array(s: &mut String, open: &str, attrs: &str, values: impl Iterator<Item = String>) {
    if !open.is_empty() {
        let _ = writeln!(s, "      {open}");
    }
    let _ = writeln!(s, "        <DataArray {attrs} format=\"ascii\">");
    let values: Vec<String> = values.collect();
    let _ = writeln!(s, "          {}", values.join(" "));
    s.push_str("        </DataArray>\n");
}

fn check(lines: &[Polyline], path: &Path) -> Result<(), OutputError> {
    let format = |message: String| OutputError::Format {
        path: path.to_path_buf(),
        message,
    };
    for (n, l) in lines.iter().enumerate() {
        if l.points.len() < 2 {
            return Err(format(format!(
                "line {n} (part {}) has {} points, a line needs two",
                l.part,
                l.points.len()
            )));
        }
        if let Some(p) = l.points.iter().find(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(format(format!(
                "line {n} (part {}) has the point ({}, {}), not finite",
                l.part, p[0], p[1]
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines() -> Vec<Polyline> {
        vec![
            Polyline {
                part: 0,
                points: vec![[0.0, 0.0], [-1.5, 2.0]],
            },
            Polyline {
                part: 1,
                points: vec![[0.5, 3.0], [1.0, 3.25], [1.5, 3.0]],
            },
        ]
    }

    #[test]
    fn lines_become_cells_with_offsets_and_parts() {
        let s = vtp_text(&lines(), Path::new("g.vtp")).unwrap();
        assert!(s.contains("NumberOfPoints=\"5\""), "{s}");
        assert!(s.contains("NumberOfLines=\"2\""), "{s}");
        assert!(
            s.contains("0.0 0.0 0 -1.5 2.0 0 0.5 3.0 0 1.0 3.25 0 1.5 3.0 0"),
            "{s}"
        );
        assert!(s.contains("\n          0 1 2 3 4\n"), "{s}");
        assert!(s.contains("\n          2 5\n"), "{s}");
        assert!(s.contains("\n          0 1\n"), "{s}");
    }

    #[test]
    fn short_or_non_finite_lines_are_refused() {
        let mut l = lines();
        l[1].points.truncate(1);
        let e = vtp_text(&l, Path::new("g.vtp")).unwrap_err().to_string();
        assert!(
            e.contains("g.vtp") && e.contains("line 1 (part 1) has 1 points"),
            "{e}"
        );
        let mut l = lines();
        l[0].points[1][1] = f64::NAN;
        let e = vtp_text(&l, Path::new("g.vtp")).unwrap_err().to_string();
        assert!(e.contains("(-1.5, NaN), not finite"), "{e}");
    }
}
