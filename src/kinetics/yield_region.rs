//! The yield region: which nodes flow, and the flowing run of each row from the plough's face
//! to the yield boundary X_b(Y) (paper §5.2.1, Fig. 14; docs/METHOD.md §4.6).
//!
//! Inputs: |D| (1/time) and the validity mask of the kinematics, the face, the free surface and
//! β. Outputs: |D|_max over the valid nodes of the bed (ahead of the face, or in the tip's row
//! or below it, docs/METHOD.md §4.2) at or below the free surface,
//! |D|_c = β|D|_max, the flowing mask (|D| > |D|_c at such nodes), and per row the start node
//! (the first valid node with X ≥ X_p(Y), which must lie within 2h of the face) and, when that
//! node flows, the contiguous flowing run from it (no gap bridged) ending at X_b.

use super::Face;
use super::surface::FreeSurface;
use crate::kinematics::Kinematics;

/// A |D|_max this small against max|V|/h is round-off of a rigid field, not flow.
const NO_FLOW_RELATIVE: f64 = 1e-9;

/// The quantile of |D| that stands for |D|_max under the option `dmax-quantile`: the top 1%
/// of the bed's nodes (tens of nodes on the paper's grid) may be spikes without moving it.
pub const DMAX_QUANTILE: f64 = 0.99;

/// How |D|_max and each row's boundary are found: `paper` (the default) or the options of
/// docs/METHOD.md §4.10.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RegionRule {
    /// Option `dmax-quantile`: |D|_max from a quantile over the bed away from the tip and the
    /// spill region; `None`: the largest node (§4.6).
    pub dmax: Option<DmaxQuantile>,
    /// Option `outer-contour`: each row's run ends at its farthest flowing node reached from
    /// the face through valid bed; `false`: at the end of the contiguous flowing run.
    pub outer_contour: bool,
}

/// |D|_max as a quantile of |D| over the bed's nodes off the face layer, leaving out the
/// tip's neighbourhood and the grains above the blade's top.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DmaxQuantile {
    /// The quantile, in (0, 1] (R's type 7: linear between order statistics).
    pub q: f64,
    /// Nodes closer to the tip than this are left out (the velocity turns the corner there).
    pub tip_radius: f64,
    /// Nodes above this height are left out (grains spilling over the blade); `None`: no cap.
    pub blade_top: Option<f64>,
}

impl DmaxQuantile {
    /// The option's rule for a grid of spacing `h` and large grains of diameter `d`: q = 0.99,
    /// r = max(2h, 2d) (the tip's disc and a grain layer about it, and the two cells a
    /// difference and a bin reach).
    pub fn new(h: f64, d: f64, blade_top: Option<f64>) -> DmaxQuantile {
        DmaxQuantile {
            q: DMAX_QUANTILE,
            tip_radius: (2.0 * h).max(2.0 * d),
            blade_top,
        }
    }

    /// True when node (x, y) counts for |D|_max.
    fn counts(&self, x: f64, y: f64) -> bool {
        x.hypot(y) >= self.tip_radius && self.blade_top.is_none_or(|top| y <= top)
    }
}

/// The q-quantile of `v` (R's type 7); 0 when `v` is empty.
fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (pos - lo as f64) * (v[hi] - v[lo])
}

/// How a row meets the plough's face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RowStart {
    /// No valid node ahead of the face in this row.
    Masked,
    /// The first valid node ahead of the face lies farther than 2h from it (at column `ix`).
    TooFar { ix: usize },
    /// The first valid node ahead of the face, within 2h of it.
    Node { ix: usize },
}

/// The yield region of one window.
#[derive(Debug, Clone, PartialEq)]
pub struct YieldRegion {
    /// |D|_max (1/time) over the valid nodes ahead of the face and below the free surface.
    pub dnorm_max: f64,
    /// |D|_c = β|D|_max (0 when nothing flows).
    pub dnorm_c: f64,
    /// True when |D|_max is zero or at round-off level: no node flows.
    pub no_flow: bool,
    /// Per node: flowing (|D| > |D|_c at a valid node ahead of the face, below the surface).
    pub flowing: Vec<bool>,
    /// Per row: how the row meets the face.
    pub start: Vec<RowStart>,
    /// Per row: the flowing run from the face, as (first, last) column; `None` when the
    /// row's start node does not flow.
    pub run: Vec<Option<(usize, usize)>>,
}

impl YieldRegion {
    /// X_b(Y) of row `iy`: the X of the run's last node.
    pub fn x_b(&self, kin: &Kinematics, iy: usize) -> Option<f64> {
        self.run[iy].map(|(_, last)| kin.grid.x(last))
    }
}

/// True at valid nodes of the bed (ahead of the face, or in the tip's row or a row below it,
/// whatever X: the face ends at the tip, docs/METHOD.md §4.2) at or below the free surface.
pub fn material(kin: &Kinematics, face: &Face, surface: &FreeSurface) -> Vec<bool> {
    let g = &kin.grid;
    (0..g.len())
        .map(|k| {
            let (ix, iy) = g.coords(k);
            let (x, y) = (g.x(ix), g.y(iy));
            kin.valid[k] && face.material(x, y, g.h) && surface.below(g, ix, iy)
        })
        .collect()
}

/// Finds the flowing nodes and each row's run (docs/METHOD.md §4.6) by `rule`. |D|_max is taken
/// over the grains off the face layer (`Kinematics::face_layer`, empty but for the option
/// `no-slip-face`): the slip on the face is a boundary layer whose |D| grows as 1/d.
pub fn find(
    kin: &Kinematics,
    face: &Face,
    surface: &FreeSurface,
    beta: f64,
    rule: &RegionRule,
) -> YieldRegion {
    let g = &kin.grid;
    let grains = material(kin, face, surface);
    let bed: Vec<usize> = (0..g.len())
        .filter(|&k| grains[k] && !kin.face_layer[k])
        .collect();
    let dnorm_max = match rule.dmax {
        None => bed.iter().map(|&k| kin.dnorm[k]).fold(0.0, f64::max),
        Some(dq) => {
            let counted = |&&k: &&usize| {
                let (ix, iy) = g.coords(k);
                dq.counts(g.x(ix), g.y(iy))
            };
            let mut kept: Vec<f64> = bed.iter().filter(counted).map(|&k| kin.dnorm[k]).collect();
            if kept.is_empty() {
                // A bed that lies all about the tip or above the blade: no node is left out.
                kept = bed.iter().map(|&k| kin.dnorm[k]).collect();
            }
            quantile(kept, dq.q)
        }
    };
    let vmax = (0..g.len())
        .filter(|&k| kin.valid[k])
        .map(|k| kin.vx[k].hypot(kin.vy[k]))
        .fold(0.0, f64::max);
    let no_flow = dnorm_max <= NO_FLOW_RELATIVE * vmax / g.h;
    let dnorm_c = if no_flow { 0.0 } else { beta * dnorm_max };
    let mut flowing: Vec<bool> = (0..g.len())
        .map(|k| !no_flow && grains[k] && kin.dnorm[k] > dnorm_c)
        .collect();
    let mut start = Vec::with_capacity(g.ny);
    let mut run = Vec::with_capacity(g.ny);
    for iy in 0..g.ny {
        let s = row_start(kin, face, iy);
        run.push(match s {
            RowStart::Node { ix } if rule.outer_contour => outer_run(g, &grains, &flowing, ix, iy),
            RowStart::Node { ix } if flowing[g.index(ix, iy)] => {
                let last = (ix..g.nx)
                    .take_while(|&i| flowing[g.index(i, iy)])
                    .last()
                    .expect("the start node flows");
                Some((ix, last))
            }
            _ => None,
        });
        start.push(s);
    }
    if rule.outer_contour {
        // The region between the face and the outer contour flows (paper §5.2.1).
        for (iy, r) in run.iter().enumerate() {
            for ix in r.iter().flat_map(|&(first, last)| first..=last) {
                flowing[g.index(ix, iy)] = true;
            }
        }
    }
    YieldRegion {
        dnorm_max,
        dnorm_c,
        no_flow,
        flowing,
        start,
        run,
    }
}

/// The run of row `iy` from its start node `ix` to the outer |D| = |D|_c contour: the farthest
/// flowing node of the stretch of bed nodes (`grains`) that holds `ix`, whether `ix` itself
/// flows or not; `None` when no node of that stretch flows.
fn outer_run(
    g: &crate::grid::Grid,
    grains: &[bool],
    flowing: &[bool],
    ix: usize,
    iy: usize,
) -> Option<(usize, usize)> {
    (ix..g.nx)
        .take_while(|&i| grains[g.index(i, iy)])
        .filter(|&i| flowing[g.index(i, iy)])
        .last()
        .map(|last| (ix, last))
}

/// The first valid node ahead of the face in row `iy`, and whether it is within 2h of it.
fn row_start(kin: &Kinematics, face: &Face, iy: usize) -> RowStart {
    let g = &kin.grid;
    let y = g.y(iy);
    let Some(ix) = (0..g.nx).find(|&ix| kin.valid[g.index(ix, iy)] && face.ahead(g.x(ix), y, g.h))
    else {
        return RowStart::Masked;
    };
    if g.x(ix) - face.x_p(y) <= 2.0 * g.h * (1.0 + 1e-9) {
        RowStart::Node { ix }
    } else {
        RowStart::TooFar { ix }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    /// Kinematics on a 6 × 3 grid (X = 0 … 2.5, Y = 0 … 1, h = 0.5) with the given |D| and
    /// validity; everything else zero.
    fn kin(dnorm: &[f64], valid: &[bool]) -> Kinematics {
        kin_on(
            Grid {
                h: 0.5,
                i0: 0,
                j0: 0,
                nx: 6,
                ny: 3,
            },
            dnorm,
            valid,
        )
    }

    fn kin_on(grid: Grid, dnorm: &[f64], valid: &[bool]) -> Kinematics {
        let z = vec![0.0; grid.len()];
        Kinematics {
            grid,
            t: 0.0,
            valid: valid.to_vec(),
            face_layer: vec![false; valid.len()],
            vx: vec![1.0; grid.len()],
            vy: z.clone(),
            lxx: z.clone(),
            lxy: z.clone(),
            lyx: z.clone(),
            lyy: z.clone(),
            dxx: z.clone(),
            dxy: dnorm.iter().map(|d| d / 2f64.sqrt()).collect(),
            dyy: z.clone(),
            dnorm: dnorm.to_vec(),
            dilatation: z.clone(),
            spin: z.clone(),
            dnn: z.clone(),
            dtt: z.clone(),
            dnt: z.clone(),
            ax: z.clone(),
            ay: z,
        }
    }

    #[test]
    fn runs_start_at_the_face_stop_at_gaps_and_ignore_grains_above_the_surface() {
        #[rustfmt::skip]
        let dnorm = [
            4.0, 3.0, 0.1, 3.0, 3.0, 0.0, // Y = 0: run 0..1, the flowing 3, 4 lie beyond a gap
            0.1, 3.0, 3.0, 3.0, 0.0, 0.0, // Y = 0.5: start node rigid, whole row lithostatic
            9.0, 9.0, 9.0, 9.0, 9.0, 9.0, // Y = 1: above the surface, not grains
        ];
        let mut valid = [true; 18];
        valid[2] = false; // a masked node ends the run of row 0
        let k = kin(&dnorm, &valid);
        let face = Face::new(90.0);
        let surface = FreeSurface::flat(&k.grid, 0.75);
        let r = find(&k, &face, &surface, 0.05, &RegionRule::default());
        assert_eq!(r.dnorm_max, 4.0);
        assert_eq!(r.dnorm_c, 0.2);
        assert!(!r.no_flow);
        assert_eq!(r.run, vec![Some((0, 1)), None, None]);
        assert_eq!(r.x_b(&k, 0), Some(0.5));
        assert_eq!(r.start[1], RowStart::Node { ix: 0 });
        assert!(r.flowing[3] && r.flowing[7] && !r.flowing[12]);
    }

    #[test]
    fn the_quantile_ignores_a_spike_the_tip_and_the_spill_above_the_blade() {
        // 20 × 10 grid, X = 0 … 9.5, Y = 0 … 4.5, a vertical face at X = 0.
        let grid = Grid {
            h: 0.5,
            i0: 0,
            j0: 0,
            nx: 20,
            ny: 10,
        };
        let mut dnorm = vec![1.0; grid.len()];
        dnorm[grid.index(12, 5)] = 1000.0; // one noisy node
        dnorm[grid.index(0, 0)] = 500.0; // the tip's corner
        dnorm[grid.index(1, 1)] = 500.0;
        for ix in 0..20 {
            dnorm[grid.index(ix, 9)] = 50.0; // Y = 4.5: spilling over a blade ending at 4
        }
        let k = kin_on(grid, &dnorm, &vec![true; grid.len()]);
        let (face, surface) = (Face::new(90.0), FreeSurface::flat(&k.grid, 10.0));
        let paper = find(&k, &face, &surface, 0.05, &RegionRule::default());
        assert_eq!(paper.dnorm_max, 1000.0);
        let rule = RegionRule {
            dmax: Some(DmaxQuantile {
                q: DMAX_QUANTILE,
                tip_radius: 1.0,
                blade_top: Some(4.0),
            }),
            outer_contour: false,
        };
        let r = find(&k, &face, &surface, 0.05, &rule);
        assert_eq!(r.dnorm_max, 1.0);
        assert!((r.dnorm_c - 0.05).abs() < 1e-15);
        // Without the exclusions the spill row (10% of the nodes) sets the quantile.
        let no_cap = DmaxQuantile {
            blade_top: None,
            ..rule.dmax.unwrap()
        };
        let all = find(
            &k,
            &face,
            &surface,
            0.05,
            &RegionRule {
                dmax: Some(no_cap),
                ..rule
            },
        );
        assert_eq!(all.dnorm_max, 50.0);
        // A bed all within the tip's radius: nothing is left out rather than everything.
        let near = DmaxQuantile {
            tip_radius: 100.0,
            ..no_cap
        };
        let near = find(
            &k,
            &face,
            &surface,
            0.05,
            &RegionRule {
                dmax: Some(near),
                ..rule
            },
        );
        assert_eq!((near.dnorm_max, near.no_flow), (500.0, false));
        assert_eq!(quantile(vec![3.0, 1.0, 2.0], 0.5), 2.0);
        assert_eq!(quantile(vec![0.0, 10.0], 0.99), 9.9);
    }

    #[test]
    fn the_outer_contour_takes_the_farthest_band_the_run_from_the_face_the_first() {
        #[rustfmt::skip]
        let dnorm = [
            4.0, 4.0, 0.1, 0.1, 4.0, 0.1, // Y = 0: two bands; outer ends at X = 2
            0.1, 4.0, 4.0, 0.1, 0.1, 0.1, // Y = 0.5: the face node rigid, a band beyond it
            4.0, 0.1, 0.1, 4.0, 4.0, 4.0, // Y = 1: a masked node before the second band
        ];
        let mut valid = [true; 18];
        valid[14] = false;
        let k = kin(&dnorm, &valid);
        let (face, surface) = (Face::new(90.0), FreeSurface::flat(&k.grid, 5.0));
        let paper = find(&k, &face, &surface, 0.05, &RegionRule::default());
        assert_eq!(paper.run, vec![Some((0, 1)), None, Some((0, 0))]);
        let outer = RegionRule {
            outer_contour: true,
            ..RegionRule::default()
        };
        let r = find(&k, &face, &surface, 0.05, &outer);
        assert_eq!(r.run, vec![Some((0, 4)), Some((0, 2)), Some((0, 0))]);
        assert_eq!(r.x_b(&k, 0), Some(2.0));
        // The region inside the outer contour flows; beyond it and past the gap it is as before.
        assert!(r.flowing[2] && r.flowing[3] && r.flowing[6] && !r.flowing[5]);
        assert!(!r.flowing[13] && r.flowing[15]);
    }

    #[test]
    fn the_first_node_must_be_within_two_cells_of_the_face() {
        let dnorm = [1.0; 18];
        let mut valid = [true; 18];
        valid[..5].iter_mut().for_each(|v| *v = false);
        valid[6..8].iter_mut().for_each(|v| *v = false);
        valid[12..18].iter_mut().for_each(|v| *v = false);
        let k = kin(&dnorm, &valid);
        let r = find(
            &k,
            &Face::new(90.0),
            &FreeSurface::flat(&k.grid, 5.0),
            0.05,
            &RegionRule::default(),
        );
        assert_eq!(r.start[0], RowStart::TooFar { ix: 5 });
        assert_eq!(r.start[1], RowStart::Node { ix: 2 });
        assert_eq!(r.start[2], RowStart::Masked);
        assert_eq!(r.run, vec![None, Some((2, 5)), None]);
    }

    #[test]
    fn the_face_ends_at_the_tip_so_the_rows_below_it_count_whatever_x() {
        // 4 × 3 grid, X = −1 … 0.5, Y = −0.5 … 0.5; α = 45°, so X_p(0.5) = −0.5.
        let grid = Grid {
            h: 0.5,
            i0: -2,
            j0: -1,
            nx: 4,
            ny: 3,
        };
        #[rustfmt::skip]
        let dnorm = [
            6.0, 1.0, 1.0, 1.0, // Y = −0.5: below the tip, all bed, X = −1 included
            1.0, 1.0, 1.0, 1.0, // Y = 0: the tip's row, all bed
            9.0, 1.0, 1.0, 1.0, // Y = 0.5: X = −1 lies behind the face, not bed
        ];
        let k = kin_on(grid, &dnorm, &[true; 12]);
        let r = find(
            &k,
            &Face::new(45.0),
            &FreeSurface::flat(&k.grid, 5.0),
            0.05,
            &RegionRule::default(),
        );
        assert_eq!(r.dnorm_max, 6.0);
        assert!(r.flowing[0] && r.flowing[4] && !r.flowing[8] && r.flowing[9]);
    }
}
