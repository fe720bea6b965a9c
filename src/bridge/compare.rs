//! e_rel (eq. 4.5) between the fields of two runs whose grids share the spacing h but not
//! their extent (two engines fill different parts of the plough frame).
//!
//! Both grids put node (i, j) at (X, Y) = (i h, j h) from the tip (docs/METHOD.md §5), so a node of one
//! grid is a node of the other when its integer indices (i0 + ix, j0 + iy) lie in both. A field
//! is compared on those common nodes where both values are finite (valid in both runs), with
//! [`crate::output::compare::e_rel`]: for two runs |f_1 − f_2|₂ / |f_1 + f_2|₂, the same for
//! each, and undefined (`None`) when no node is shared or f_1 + f_2 vanishes on all of them.
//! Units: e_rel is a pure number; the fields keep their own units (1/time for D).

use crate::grid::Grid;
use crate::kinematics::fields::Kinematics;
use crate::output::compare::e_rel;
use serde::Serialize;

/// Fields that cannot be compared.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CompareError {
    #[error("the grids' spacings differ (h = {a} and h = {b}): their nodes do not coincide")]
    Spacing { a: f64, b: f64 },
    #[error("field {field}: {found} values for a grid of {expected} nodes")]
    Length {
        field: String,
        expected: usize,
        found: usize,
    },
}

/// e_rel of one field between two runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldDiff {
    pub field: String,
    /// Common nodes where the field is finite in both runs.
    pub nodes: usize,
    /// e_rel (4.5); `None` when undefined (no shared node, or a vanishing mean).
    pub e_rel: Option<f64>,
}

/// The nodes both grids hold: pairs of flat indices (into `a`, into `b`), in `a`'s order.
pub fn common_nodes(a: &Grid, b: &Grid) -> Result<Vec<(usize, usize)>, CompareError> {
    if (a.h - b.h).abs() > 1e-12 * a.h.abs().max(b.h.abs()) {
        return Err(CompareError::Spacing { a: a.h, b: b.h });
    }
    let span = |i0: i64, n: usize| (i0, i0 + n as i64);
    let (ax, bx) = (span(a.i0, a.nx), span(b.i0, b.nx));
    let (ay, by) = (span(a.j0, a.ny), span(b.j0, b.ny));
    let (i_lo, i_hi) = (ax.0.max(bx.0), ax.1.min(bx.1));
    let (j_lo, j_hi) = (ay.0.max(by.0), ay.1.min(by.1));
    let mut pairs = Vec::new();
    for j in j_lo..j_hi {
        for i in i_lo..i_hi {
            let ka = a.index((i - a.i0) as usize, (j - a.j0) as usize);
            let kb = b.index((i - b.i0) as usize, (j - b.j0) as usize);
            pairs.push((ka, kb));
        }
    }
    Ok(pairs)
}

/// e_rel of the field `name`, given on grid `a` as `fa` and on grid `b` as `fb`, over the
/// common nodes where both are finite.
pub fn field_e_rel(
    name: &str,
    (a, fa): (&Grid, &[f64]),
    (b, fb): (&Grid, &[f64]),
) -> Result<FieldDiff, CompareError> {
    for (g, f) in [(a, fa), (b, fb)] {
        if f.len() != g.len() {
            return Err(CompareError::Length {
                field: name.to_string(),
                expected: g.len(),
                found: f.len(),
            });
        }
    }
    let (va, vb): (Vec<f64>, Vec<f64>) = common_nodes(a, b)?
        .into_iter()
        .map(|(ka, kb)| (fa[ka], fb[kb]))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .unzip();
    let e = if va.is_empty() {
        None
    } else {
        e_rel(&[&va, &vb])[0]
    };
    Ok(FieldDiff {
        field: name.to_string(),
        nodes: va.len(),
        e_rel: e,
    })
}

/// e_rel of the strain rates D_xx, D_yy, D_xy of two runs, on the nodes valid in both.
pub fn strain_rates(a: &Kinematics, b: &Kinematics) -> Result<Vec<FieldDiff>, CompareError> {
    let masked = |k: &Kinematics, f: &[f64]| -> Vec<f64> {
        f.iter()
            .zip(&k.valid)
            .map(|(&v, &ok)| if ok { v } else { f64::NAN })
            .collect()
    };
    [
        ("Dxx", &a.dxx, &b.dxx),
        ("Dyy", &a.dyy, &b.dyy),
        ("Dxy", &a.dxy, &b.dxy),
    ]
    .into_iter()
    .map(|(name, fa, fb)| field_e_rel(name, (&a.grid, &masked(a, fa)), (&b.grid, &masked(b, fb))))
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(i0: i64, j0: i64, nx: usize, ny: usize) -> Grid {
        Grid {
            h: 0.5,
            i0,
            j0,
            nx,
            ny,
        }
    }

    #[test]
    fn common_nodes_are_matched_by_their_indices_from_the_tip() {
        let a = grid(-2, 0, 5, 3); // i −2..2, j 0..2
        let b = grid(0, 1, 4, 4); // i 0..3, j 1..4
        let pairs = common_nodes(&a, &b).unwrap();
        // Common: i 0..2, j 1..2: 6 nodes, each at the same (X, Y) in both.
        assert_eq!(pairs.len(), 6);
        for (ka, kb) in pairs {
            let ((ia, ja), (ib, jb)) = (a.coords(ka), b.coords(kb));
            assert_eq!((a.x(ia), a.y(ja)), (b.x(ib), b.y(jb)));
        }
        assert!(common_nodes(&a, &grid(10, 0, 2, 2)).unwrap().is_empty());
        let coarse = Grid { h: 1.0, ..a };
        assert_eq!(
            common_nodes(&a, &coarse),
            Err(CompareError::Spacing { a: 0.5, b: 1.0 })
        );
    }

    #[test]
    fn one_field_on_two_grids_has_no_difference() {
        let (a, b) = (grid(-4, -2, 12, 9), grid(-1, 0, 15, 5));
        let f = |x: f64, y: f64| 1.0 + x * y - 0.3 * x;
        let d = field_e_rel("f", (&a, &a.at_nodes(f)), (&b, &b.at_nodes(f))).unwrap();
        // Common: i from −1 to 7, j from 0 to 4.
        assert_eq!(d.nodes, 9 * 5);
        assert_eq!(d.e_rel, Some(0.0));
    }

    #[test]
    fn e_rel_is_taken_on_the_common_finite_nodes_only() {
        let (a, b) = (grid(0, 0, 3, 1), grid(1, 0, 3, 1));
        // Common nodes i = 1, 2; i = 3 exists only in b and must not count.
        let fa = [100.0, 1.0, 2.0];
        let fb = [1.5, 1.0, 1e9];
        let d = field_e_rel("f", (&a, &fa), (&b, &fb)).unwrap();
        // |(1, 2) − (1.5, 1)| / |(1, 2) + (1.5, 1)| = sqrt(1.25 / 15.25).
        assert_eq!(d.nodes, 2);
        assert!((d.e_rel.unwrap() - (1.25f64 / 15.25).sqrt()).abs() < 1e-15);
        // An invalid node in either run drops out: only i = 2 is left, |2 − 1| / |2 + 1|.
        let fb_nan = [f64::NAN, 1.0, 1e9];
        let d = field_e_rel("f", (&a, &fa), (&b, &fb_nan)).unwrap();
        assert_eq!((d.nodes, d.e_rel), (1, Some(1.0 / 3.0)));
        let none = field_e_rel("f", (&a, &fa), (&grid(7, 0, 1, 1), &[1.0])).unwrap();
        assert_eq!((none.nodes, none.e_rel), (0, None));
        assert!(matches!(
            field_e_rel("f", (&a, &fa[..2]), (&b, &fb)),
            Err(CompareError::Length { .. })
        ));
    }

    #[test]
    fn strain_rates_respect_the_valid_masks() {
        let g = grid(0, 0, 2, 1);
        // D_xx from `dxx` at X = 0 and h, D_yy = 1, D_xy = 0; the mask set apart from the values.
        let k = |dxx: [f64; 2], valid: [bool; 2]| {
            let node = |x: f64, _| {
                let lxx = dxx[(x / g.h).round() as usize];
                Some(([0.0; 2], [[lxx, 0.0], [0.0, 1.0]], [0.0; 2]))
            };
            let mut k = Kinematics::filled(g, 0.0, 90.0, node);
            k.valid = valid.to_vec();
            k
        };
        let a = k([1.0, 5.0], [true, false]);
        let b = k([1.0, -5.0], [true, true]);
        let d = strain_rates(&a, &b).unwrap();
        let names: Vec<&str> = d.iter().map(|d| d.field.as_str()).collect();
        assert_eq!(names, ["Dxx", "Dyy", "Dxy"]);
        assert_eq!((d[0].nodes, d[0].e_rel), (1, Some(0.0)));
        assert_eq!(d[2].e_rel, None, "D_xy vanishes everywhere: undefined");
    }
}
