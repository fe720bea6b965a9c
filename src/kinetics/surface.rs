//! Free surface, bulk solid fraction, undisturbed bed height and the lithostatic pressure
//! (paper §5.2.1, Fig. 14b; docs/METHOD.md §4.7).
//!
//! Inputs: the time-averaged solid fraction per node and its occupancy (samples per node) on
//! the kinematics grid, the X of the farthest column that holds grains in every frame, and the
//! large grain diameter; or, for a field input without solid fraction, a flat surface Y = H.
//! Outputs: Y_s(X) per column (length units), the bulk solid fraction φ_b (dimensionless), the
//! undisturbed surface H_bed, and where the free surface meets the plough's face.
//!
//! Y_s of a column is where the solid fraction, scanned from the top down over the nodes ahead
//! of the face, first reaches φ_b/2, linear between node centres. φ_b is the mean solid
//! fraction of the occupied cells of the far columns (60% to 90% of the way from the tip to the
//! farthest full column) lying at least two large diameters below the surface and two above
//! the lowest grains; that surface is found first with the median solid fraction of all
//! occupied cells in place of φ_b. H_bed is the median of Y_s over the far columns.

use super::{Face, KineticsError};
use crate::grid::Grid;
use crate::util::stats::median;

/// The grains' free surface, as the pressure and force stages need it.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeSurface {
    /// Y_s per grid column; `None` where the column holds no grains ahead of the face.
    /// For a flat surface every column holds the same height.
    pub ys: Vec<Option<f64>>,
    /// Per column behind the tip (X < 0), the surface of the furrow under the blade, the free
    /// surface of that column's rows Y ≤ 0; `None` elsewhere, or where no grain lies there.
    pub furrow: Vec<Option<f64>>,
    /// The undisturbed bed surface H_bed; rows above it are surcharge.
    pub h_bed: f64,
    /// Bulk solid fraction φ_b (`None` for a flat surface given without solid fraction).
    pub phi_b: Option<f64>,
    /// The X range of the far columns φ_b and H_bed were measured on.
    pub far_x: Option<(f64, f64)>,
    /// True for a flat surface given as a height: it extends beyond the grid.
    pub flat: bool,
}

/// Solid fraction and occupancy of one time window on the kinematics grid.
#[derive(Debug, Clone, Copy)]
pub struct SolidFraction<'a> {
    /// Time-averaged solid fraction per node (row-major on the kinematics grid).
    pub solid_fraction: &'a [f64],
    /// Samples pooled per node (0: empty cell).
    pub count: &'a [u64],
    /// X of the farthest column that holds grains in every frame (from the binning).
    pub full_column_x: f64,
}

impl FreeSurface {
    /// A flat surface Y = `height` (a field input without solid fraction).
    pub fn flat(grid: &Grid, height: f64) -> FreeSurface {
        FreeSurface {
            ys: vec![Some(height); grid.nx],
            furrow: vec![Some(height); grid.nx],
            h_bed: height,
            phi_b: None,
            far_x: None,
            flat: true,
        }
    }

    /// Y_s of column `ix`.
    pub fn at(&self, ix: usize) -> Option<f64> {
        self.ys.get(ix).copied().flatten()
    }

    /// The free surface over node (ix, iy): the heap's, or, in the rows Y ≤ 0 behind the
    /// tip, the furrow's.
    pub fn over(&self, grid: &Grid, ix: usize, iy: usize) -> Option<f64> {
        match self.furrow.get(ix).copied().flatten() {
            Some(f) if grid.y(iy) <= 1e-9 * grid.h => Some(f),
            _ => self.at(ix),
        }
    }

    /// True when node (ix, iy) lies at or below the free surface over it ([`Self::over`]).
    pub fn below(&self, grid: &Grid, ix: usize, iy: usize) -> bool {
        let y = grid.y(iy);
        self.over(grid, ix, iy)
            .is_some_and(|s| y <= s + 1e-9 * grid.h)
    }

    /// The height where the free surface meets the face line, scanning the columns from the
    /// tip (X = 0) backwards along the face; with a warning when it had to be guessed.
    ///
    /// Between two columns the surface is linear in X. Where the next column holds no grains
    /// ahead of the face (or the grid ends), the surface is continued flat from the last
    /// column, capped at the face's height at the next column.
    pub fn meets_face(&self, grid: &Grid, face: &Face) -> (f64, Option<String>) {
        if self.flat {
            return (self.h_bed, None);
        }
        let Some(first) = (0..grid.nx).rev().find(|&ix| grid.x(ix) <= 1e-9 * grid.h) else {
            return (0.0, Some(no_tip_column(grid)));
        };
        let Some(mut ys_a) = self.at(first) else {
            return (
                0.0,
                Some(format!(
                    "no free surface in the tip column X = {}: no grains ahead of the face there. Check plough.depth and the region (--region)",
                    grid.x(first)
                )),
            );
        };
        let mut x_a = grid.x(first);
        if ys_a <= face.height_at(x_a) {
            return (ys_a.max(0.0), None);
        }
        for ix in (0..first).rev() {
            let x_b = grid.x(ix);
            let Some(ys_b) = self.at(ix) else {
                return (ys_a.min(face.height_at(x_b)), None);
            };
            let (g_a, g_b) = (ys_a - face.height_at(x_a), ys_b - face.height_at(x_b));
            if g_b <= 0.0 {
                let s = g_a / (g_a - g_b);
                return (face.height_at(x_a + s * (x_b - x_a)), None);
            }
            (x_a, ys_a) = (x_b, ys_b);
        }
        (
            ys_a,
            Some(format!(
                "the grid ends (X = {x_a}) before the free surface meets the face; the surface \
                 is continued flat at Y = {ys_a}. Widen the region (--region, espm.region) \
                 behind the tip"
            )),
        )
    }
}

fn no_tip_column(grid: &Grid) -> String {
    format!(
        "the grid starts at X = {} > 0: no column at the plough's face. Set the region's \
         XMIN ≤ 0 (--region, espm.region)",
        grid.x(0)
    )
}

/// Measures the free surface, φ_b and H_bed from the solid fraction (docs/METHOD.md §4.7).
/// `large_d` is the large grain diameter. Returns the surface and warnings.
pub fn measure(
    grid: &Grid,
    face: &Face,
    input: &SolidFraction,
    large_d: f64,
) -> Result<(FreeSurface, Vec<String>), KineticsError> {
    let sf = solid_fraction_or_zero(grid, input)?;
    let occupied: Vec<f64> = (0..grid.len())
        .filter(|&k| input.count[k] > 0)
        .map(|k| sf[k])
        .collect();
    let Some(median_all) = median(occupied) else {
        return Err(KineticsError::NoGrains);
    };
    let far = far_columns(grid, input.full_column_x)?;
    let phi_b = bulk_solid_fraction(grid, face, &sf, input.count, &far, median_all, large_d)?;
    let mut warnings = Vec::new();
    let mut ys = Vec::with_capacity(grid.nx);
    let mut top_hits = Vec::new();
    for ix in 0..grid.nx {
        let (s, top) = column_surface(grid, face, &sf, ix, phi_b / 2.0);
        if top {
            top_hits.push(grid.x(ix));
        }
        ys.push(s);
    }
    if !top_hits.is_empty() {
        warnings.push(format!(
            "grains fill the grid's top row (Y = {}) in {} columns (first X = {}): the free \
             surface there is taken at that row and may be higher. Raise the region's YMAX \
             (--region, espm.region) above the heap",
            grid.y(grid.ny - 1),
            top_hits.len(),
            top_hits[0]
        ));
    }
    let far_ys: Vec<f64> = far.iter().filter_map(|&ix| ys[ix]).collect();
    let h_bed = median(far_ys).ok_or(KineticsError::NoBulkCells {
        x0: grid.x(far[0]),
        x1: grid.x(*far.last().expect("far columns are not empty")),
        why: "no far column has a free surface".into(),
    })?;
    let far_x = Some((grid.x(far[0]), grid.x(far[far.len() - 1])));
    let furrow = (0..grid.nx)
        .map(|ix| furrow_surface(grid, &sf, ix, phi_b / 2.0))
        .collect();
    let surface = FreeSurface {
        ys,
        furrow,
        h_bed,
        phi_b: Some(phi_b),
        far_x,
        flat: false,
    };
    Ok((surface, warnings))
}

/// The solid fraction with empty cells as 0; an occupied cell must hold a finite value ≥ 0.
fn solid_fraction_or_zero(grid: &Grid, input: &SolidFraction) -> Result<Vec<f64>, KineticsError> {
    for (field, len) in [
        ("solid_fraction", input.solid_fraction.len()),
        ("count", input.count.len()),
    ] {
        if len != grid.len() {
            return Err(KineticsError::GridMismatch {
                field,
                len,
                expected: grid.len(),
            });
        }
    }
    let mut sf = vec![0.0; grid.len()];
    for (k, out) in sf.iter_mut().enumerate() {
        if input.count[k] == 0 {
            continue;
        }
        let v = input.solid_fraction[k];
        if !(v.is_finite() && v >= 0.0) {
            let (ix, iy) = grid.coords(k);
            return Err(KineticsError::BadValue {
                field: "solid_fraction",
                ix,
                iy,
                x: grid.x(ix),
                y: grid.y(iy),
                value: v,
            });
        }
        *out = v;
    }
    Ok(sf)
}

/// Columns from 60% to 90% of the way from the tip to the farthest full column.
fn far_columns(grid: &Grid, x_full: f64) -> Result<Vec<usize>, KineticsError> {
    let (x0, x1) = (0.6 * x_full, 0.9 * x_full);
    let tol = 1e-9 * grid.h;
    let cols: Vec<usize> = (0..grid.nx)
        .filter(|&ix| grid.x(ix) >= x0 - tol && grid.x(ix) <= x1 + tol)
        .collect();
    if x_full.is_nan() || x_full <= 0.0 || cols.is_empty() {
        return Err(KineticsError::NoBulkCells {
            x0,
            x1,
            why: format!("no grid column lies there (farthest full column X = {x_full})"),
        });
    }
    Ok(cols)
}

/// φ_b: the mean solid fraction of the bulk cells of the far columns (docs/METHOD.md §4.7).
fn bulk_solid_fraction(
    grid: &Grid,
    face: &Face,
    sf: &[f64],
    count: &[u64],
    far: &[usize],
    median_all: f64,
    large_d: f64,
) -> Result<f64, KineticsError> {
    let (mut sum, mut n) = (0.0, 0usize);
    for &ix in far {
        let Some(top) = column_surface(grid, face, sf, ix, median_all / 2.0).0 else {
            continue;
        };
        let Some(low) = (0..grid.ny).find(|&iy| count[grid.index(ix, iy)] > 0) else {
            continue;
        };
        let low = grid.y(low);
        for iy in 0..grid.ny {
            let (k, y) = (grid.index(ix, iy), grid.y(iy));
            if count[k] > 0 && y <= top - 2.0 * large_d && y >= low + 2.0 * large_d {
                sum += sf[k];
                n += 1;
            }
        }
    }
    if n == 0 {
        return Err(KineticsError::NoBulkCells {
            x0: grid.x(far[0]),
            x1: grid.x(far[far.len() - 1]),
            why: format!(
                "no occupied cell lies two large diameters ({large_d}) below the surface and \
                 above the lowest grains"
            ),
        });
    }
    Ok(sum / n as f64)
}

/// Y_s of column `ix` for the given threshold, scanned from the top down over the heap's nodes:
/// those ahead of the face, down to the blade (a column behind the tip meets the plough there);
/// and whether the top grid row already reaches it.
fn column_surface(
    grid: &Grid,
    face: &Face,
    sf: &[f64],
    ix: usize,
    threshold: f64,
) -> (Option<f64>, bool) {
    let x = grid.x(ix);
    let heap = (0..grid.ny)
        .rev()
        .take_while(|&iy| face.ahead(x, grid.y(iy), grid.h));
    scan_down(grid, sf, ix, heap, threshold)
}

/// For a column behind the tip (X < 0), the surface of the furrow under the blade: the rows
/// Y ≤ 0, bed whatever X (the face ends at the tip, docs/METHOD.md §4.2), scanned from the tip's row
/// down. `None` for the columns X ≥ 0, whose rows Y ≤ 0 the heap's scan covers.
fn furrow_surface(grid: &Grid, sf: &[f64], ix: usize, threshold: f64) -> Option<f64> {
    if grid.x(ix) >= 0.0 {
        return None;
    }
    let rows = (0..grid.ny)
        .rev()
        .skip_while(|&iy| grid.y(iy) > 1e-9 * grid.h);
    scan_down(grid, sf, ix, rows, threshold).0
}

/// Where the solid fraction of column `ix`, over `rows` (adjacent, from the top down), first
/// reaches `threshold`, linear between node centres; and whether the first row already does.
fn scan_down(
    grid: &Grid,
    sf: &[f64],
    ix: usize,
    rows: impl Iterator<Item = usize>,
    threshold: f64,
) -> (Option<f64>, bool) {
    let mut above: Option<(f64, f64)> = None;
    for iy in rows {
        let y = grid.y(iy);
        let s = sf[grid.index(ix, iy)];
        if s >= threshold {
            return match above {
                Some((ya, sa)) => (Some(y + (ya - y) * (s - threshold) / (s - sa)), false),
                None => (Some(y), true),
            };
        }
        above = Some((y, s));
    }
    (None, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid {
            h: 0.5,
            i0: -8,
            j0: -4,
            nx: 49,
            ny: 29,
        }
    }

    /// A bed of solid fraction `phi` filling Y ∈ [ylow, surface(X)], averaged over each cell.
    fn bed(g: &Grid, phi: f64, ylow: f64, surface: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<u64>) {
        let mut sf = vec![0.0; g.len()];
        let mut count = vec![0; g.len()];
        for k in 0..g.len() {
            let (ix, iy) = g.coords(k);
            let (y0, y1) = (g.y(iy) - g.h / 2.0, g.y(iy) + g.h / 2.0);
            let overlap = (y1.min(surface(g.x(ix))) - y0.max(ylow)).clamp(0.0, g.h);
            sf[k] = phi * overlap / g.h;
            count[k] = (overlap > 0.0) as u64 * 10;
        }
        (sf, count)
    }

    #[test]
    fn behind_the_tip_the_rows_at_or_below_it_lie_under_the_furrow() {
        let g = grid();
        let mut s = FreeSurface::flat(&g, 6.0);
        let behind = 2; // X = -3
        s.furrow = vec![None; g.nx];
        s.furrow[behind] = Some(-1.0);
        let row = |y: f64| ((y / g.h) as i64 - g.j0) as usize;
        assert_eq!(s.over(&g, behind, row(-2.0)), Some(-1.0));
        assert_eq!(s.over(&g, behind, row(0.0)), Some(-1.0));
        assert_eq!(
            s.over(&g, behind, row(0.5)),
            Some(6.0),
            "above the tip: the heap's"
        );
        assert_eq!(
            s.over(&g, behind + 1, row(-2.0)),
            Some(6.0),
            "no furrow: the heap's"
        );
        assert!(s.below(&g, behind, row(-2.0)) && !s.below(&g, behind, row(-0.5)));
    }

    #[test]
    fn bulk_fraction_bed_height_and_heap_are_recovered() {
        let g = grid();
        let face = Face::new(60.0);
        let heap = |x: f64| 5.0 + 2.0 * (-(x - 1.0).powi(2) / 4.0).exp();
        let (sf, count) = bed(&g, 0.8, -1.9, heap);
        let input = SolidFraction {
            solid_fraction: &sf,
            count: &count,
            full_column_x: 16.0,
        };
        let (s, warnings) = measure(&g, &face, &input, 0.67).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        assert!((s.phi_b.unwrap() - 0.8).abs() < 1e-12);
        assert!((s.h_bed - 5.0).abs() < 1e-6, "H_bed {}", s.h_bed);
        // Linear interpolation between node centres of a cell-averaged step is off by at
        // most 0.086 h (exact when the surface is at a node or a cell boundary).
        for ix in 0..g.nx {
            let x = g.x(ix);
            if x >= 0.0 {
                assert!((s.at(ix).unwrap() - heap(x)).abs() < 0.086 * g.h, "X {x}");
            }
        }
        assert_eq!(s.far_x, Some((10.0, 14.0)));
    }

    #[test]
    fn surface_meets_face_on_the_face_line() {
        let g = grid();
        let face = Face::new(45.0);
        let (sf, count) = bed(&g, 0.6, -1.9, |_| 2.25);
        let input = SolidFraction {
            solid_fraction: &sf,
            count: &count,
            full_column_x: 16.0,
        };
        let (s, _) = measure(&g, &face, &input, 0.47).unwrap();
        let (y_top, w) = s.meets_face(&g, &face);
        assert!(w.is_none());
        assert!((y_top - 2.25).abs() < 1e-9, "Y_top {y_top}");
    }

    #[test]
    fn an_empty_far_region_is_an_error_that_says_where() {
        let g = grid();
        let face = Face::new(45.0);
        let (sf, count) = bed(&g, 0.6, -1.9, |x| if x < 5.0 { 3.0 } else { -5.0 });
        let input = SolidFraction {
            solid_fraction: &sf,
            count: &count,
            full_column_x: 16.0,
        };
        let err = measure(&g, &face, &input, 0.47).unwrap_err().to_string();
        assert!(err.contains("X = 10") && err.contains("14"), "{err}");
    }
}
