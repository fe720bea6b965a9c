//! The angle of repose of the scene's grains: a column collapsed in the built-in DEM.
//!
//! A column of W × 2W (in large diameters) is poured from a loose lattice against the left wall
//! x = 0 behind a gate x = W, on a rough base (a row of touching fixed discs of the large
//! diameter, centres on y = 0, over 6W; then a flat floor to an end wall at 12W) under the
//! scene's gravity, and settled. The gate is removed (a
//! new system without it: the contacts' tangential history restarts, at rest) and the grains
//! run out until their rms speed falls below [`AT_REST`] √(g d) (at most [`MAX_RUNOUT`]). The
//! deposit's surface, the top of the highest grain in each column one large diameter wide, is
//! fitted by a straight line where it lies between 20% and 80% of its highest point; the angle
//! is atan of minus its slope. A collapsed column's final slope is a dynamic angle (the grains
//! stop from flowing), known to lie somewhat below the static angle of a slowly built heap.

use crate::dem::bed::{grain_type, grains_to_fill, shuffled_sizes};
use crate::dem::law::ContactLaw;
use crate::dem::{Body, Config, DemError, System, Wall};
use crate::scene::Scene;
use crate::util::stats::{LineFit, fit_line};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// Run-out ends when the grains' rms speed is below this fraction of √(g d_large).
pub const AT_REST: f64 = 2e-3;
/// Longest run-out (time units).
pub const MAX_RUNOUT: f64 = 60.0;
/// The container's length in column widths (the rough base covers its first half).
pub const BASE_LENGTH: f64 = 12.0;
/// Settling time behind the gate.
pub const SETTLE: f64 = 8.0;

/// The column's size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReposeSettings {
    /// Column width W in large diameters (its height is 2W).
    pub width: f64,
    pub seed: u64,
}

/// The measured angle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Repose {
    pub angle_deg: f64,
    /// From the line fit's standard error of the slope.
    pub angle_stderr_deg: f64,
    pub points: usize,
    pub grains: usize,
    /// Run-out time, and whether the grains came to rest in it.
    pub runout_time: f64,
    pub at_rest: bool,
    /// The surface: (x, height) per column.
    pub surface: Vec<(f64, f64)>,
}

fn config(scene: &Scene, walls: Vec<Wall>) -> Config {
    Config {
        law: ContactLaw::from_grains(&scene.grains),
        density: scene.grains.density,
        gravity: [0.0, -scene.gravity],
        period: None,
        dt: scene.dt,
        rotation: scene.grains.rotation,
        walls,
        skin: scene.dem.skin * scene.small_diameter(),
        sleep: None,
    }
}

fn wall(origin: [f64; 2], normal: [f64; 2]) -> Wall {
    Wall { origin, normal }
}

/// The column's grains on a loose lattice (odd rows offset by half a pitch, random velocities
/// up to √(g d)/2: a square lattice settles in vertical chains), and the base's discs.
fn bodies(scene: &Scene, s: &ReposeSettings) -> (Vec<Body>, usize, f64) {
    let g = &scene.grains;
    let d = scene.large_diameter();
    let width = s.width * d;
    let total = grains_to_fill(g, width * 2.0 * width);
    let (mut rng, sizes) = shuffled_sizes(&g.fractions, total, s.seed);
    let pitch = 1.1 * d;
    let cols = ((width / pitch).floor() as usize).max(1);
    let dx = width / cols as f64;
    let v0 = 0.5 * (scene.gravity * d).sqrt();
    let mut out: Vec<Body> = sizes
        .iter()
        .enumerate()
        .map(|(n, &k)| Body {
            id: n as u64 + 1,
            kind: grain_type(k, scene.plough.atom_type),
            radius: g.diameters[k] / 2.0,
            pos: [
                (n % cols) as f64 * dx + (0.25 + 0.5 * ((n / cols) % 2) as f64) * dx,
                d + (n / cols) as f64 * pitch,
            ],
            vel: [rng.random_range(-v0..v0), rng.random_range(-v0..v0)],
            driven: false,
        })
        .collect();
    let base_len = 0.5 * BASE_LENGTH * width;
    let discs = (base_len / d).ceil() as usize;
    for k in 0..discs {
        out.push(Body {
            id: (total + k) as u64 + 1,
            kind: scene.plough.atom_type,
            radius: d / 2.0,
            pos: [(k as f64 + 0.5) * d, 0.0],
            vel: [0.0; 2],
            driven: true,
        });
    }
    (out, total, width)
}

/// Runs the collapse and measures the angle.
pub fn run(scene: &Scene, s: &ReposeSettings) -> Result<Repose, DemError> {
    let (bodies, grains, width) = bodies(scene, s);
    let left = wall([0.0, 0.0], [1.0, 0.0]);
    let gate = wall([width, 0.0], [-1.0, 0.0]);
    // Beyond the rough base a flat floor and an end wall keep grains that run out that far
    // (μ = 0.07 grains left the scene without them).
    let floor = wall([0.0, 0.0], [0.0, 1.0]);
    let end = wall([BASE_LENGTH * width, 0.0], [-1.0, 0.0]);
    let dt = scene.dt;
    let mut sys = System::new(config(scene, vec![left, gate, floor, end]), &bodies)?;
    sys.run((SETTLE / dt).round() as u64)?;
    let mut sys = System::new(config(scene, vec![left, floor, end]), &sys.bodies())?;
    let d = scene.large_diameter();
    let mass: f64 = (0..grains).map(|i| sys.mass(i)).sum();
    let check = (0.5 / dt).round() as u64;
    let (mut t, mut at_rest) = (0.0, false);
    while t < MAX_RUNOUT && !at_rest {
        sys.run(check)?;
        t += check as f64 * dt;
        let rms = (2.0 * sys.energy().kinetic / mass).sqrt();
        at_rest = t > 2.0 && rms < AT_REST * (scene.gravity * d).sqrt();
    }
    let tops: Vec<[f64; 2]> = (0..grains)
        .map(|i| {
            let p = sys.pos(i);
            [p[0], p[1] + sys.radius(i)]
        })
        .collect();
    let surface = surface(&tops, d);
    let (angle_deg, angle_stderr_deg, points) =
        slope_angle(&surface).ok_or_else(|| DemError::Setting {
            key: "calibrate.repose".into(),
            message: "the deposit's surface has fewer than three points on its slope".into(),
        })?;
    Ok(Repose {
        angle_deg,
        angle_stderr_deg,
        points,
        grains,
        runout_time: t,
        at_rest,
        surface,
    })
}

/// The highest top in each column [k w, (k + 1) w) from x = 0, up to the last occupied one;
/// (column centre, height).
pub fn surface(tops: &[[f64; 2]], w: f64) -> Vec<(f64, f64)> {
    let n = tops
        .iter()
        .map(|p| (p[0] / w).floor().max(0.0) as usize + 1)
        .max()
        .unwrap_or(0);
    let mut h = vec![f64::NAN; n];
    for p in tops {
        let k = (p[0] / w).floor().max(0.0) as usize;
        if h[k].is_nan() || p[1] > h[k] {
            h[k] = p[1];
        }
    }
    h.iter()
        .enumerate()
        .filter(|(_, y)| y.is_finite())
        .map(|(k, &y)| ((k as f64 + 0.5) * w, y))
        .collect()
}

/// The angle (degrees) of a line fitted to the surface points between 20% and 80% of the
/// highest, its standard error and the number of points; `None` under three points.
pub fn slope_angle(surface: &[(f64, f64)]) -> Option<(f64, f64, usize)> {
    let top = surface.iter().map(|p| p.1).fold(f64::MIN, f64::max);
    let pts: Vec<(f64, f64)> = surface
        .iter()
        .filter(|p| p.1 >= 0.2 * top && p.1 <= 0.8 * top)
        .copied()
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let LineFit { b, se_b, .. } = fit_line(&pts)?;
    let angle = (-b).atan().to_degrees();
    Some((angle, (se_b / (1.0 + b * b)).to_degrees(), pts.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_slope_gives_its_angle() {
        let tan = 30f64.to_radians().tan();
        let tops: Vec<[f64; 2]> = (0..40)
            .flat_map(|k| {
                let x = 0.25 + 0.5 * k as f64;
                let h = (15.0 - tan * x).max(0.3);
                [[x, h], [x, h - 1.0]]
            })
            .collect();
        let s = surface(&tops, 0.5);
        let (angle, se, n) = slope_angle(&s).unwrap();
        assert!((angle - 30.0).abs() < 1e-9 && se < 1e-9, "{angle}");
        assert!(n > 5);
    }
}
