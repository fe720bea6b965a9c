//! Stress on the grid and the force of the grains on the plough's face (paper §5.3,
//! eqs. 5.1, 5.8–5.11; docs/METHOD.md §3, §4.9, §5 `forces.json`).
//!
//! Inputs: p per node (stress units), the flowing mask, D̂, the rheology, the face and the
//! height Y_top up to which the face carries grains. Outputs: σ = −p1 + k p D̂ at flowing
//! nodes and −p1 at the other valid nodes ahead of the face (NaN elsewhere), and
//! F = ∫ σ·n̂ ds with ds = dY / sin α, per unit width (force per length in 2D), with its
//! normal and tangential parts F_N = n̂·F, F_T = t̂·F computed as vectors (not with the paper's
//! shear sign of (5.10)), and the lab components F_x, F_y.
//!
//! In each row σ is extrapolated linearly in X to the face X_p(Y) = −Y cot α from the first
//! two valid nodes ahead of it when both are in the same state (flowing or not), else the
//! first node's σ is used. The rows 0 ≤ Y < Y_top and a zero traction at Y_top are integrated
//! by the trapezoid rule; rows without a node within 2h of the face are bridged.

use super::rheology::{Rheology, Stress, max_principal};
use super::yield_region::{RowStart, YieldRegion};
use super::{Face, KineticsError};
use crate::kinematics::Kinematics;
use crate::util::stats::mean_var;
use serde::Serialize;

/// σ on the grid: `[σxx, σxy, σyy]` per node; NaN where p is undefined.
#[derive(Debug, Clone, PartialEq)]
pub struct StressField {
    pub sxx: Vec<f64>,
    pub sxy: Vec<f64>,
    pub syy: Vec<f64>,
}

impl StressField {
    fn at(&self, k: usize) -> Stress {
        [self.sxx[k], self.sxy[k], self.syy[k]]
    }
}

/// σ = −p1 + k p D̂ at flowing nodes, −p1 at the other nodes where p is defined; and the
/// count of nodes with p > 0 whose largest principal stress is tensile.
pub fn stress_field(
    kin: &Kinematics,
    rheology: &dyn Rheology,
    p: &[f64],
    flowing: &[bool],
) -> (StressField, usize) {
    let n = kin.grid.len();
    let mut s = StressField {
        sxx: vec![f64::NAN; n],
        sxy: vec![f64::NAN; n],
        syy: vec![f64::NAN; n],
    };
    let mut tensile = 0;
    for k in 0..n {
        if !p[k].is_finite() {
            continue;
        }
        let dhat = flowing[k].then(|| {
            let d = kin.dnorm[k];
            [kin.dxx[k] / d, kin.dxy[k] / d, kin.dyy[k] / d]
        });
        let sigma = rheology.stress(p[k], dhat);
        if p[k] > 0.0 && max_principal(sigma) > 1e-12 * p[k] {
            tensile += 1;
        }
        [s.sxx[k], s.sxy[k], s.syy[k]] = sigma;
    }
    (s, tensile)
}

/// Force components per unit width (or × width): F_x, F_y, F_N = n̂·F, F_T = t̂·F.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ForceComponents {
    pub fx: f64,
    pub fy: f64,
    #[serde(rename = "fn")]
    pub f_n: f64,
    #[serde(rename = "ft")]
    pub f_t: f64,
}

impl ForceComponents {
    /// The components of the force vector `f` = (F_x, F_y) in the lab and in the face's axes.
    pub fn from_vector(face: &Face, f: [f64; 2]) -> Self {
        let (n, t) = (face.normal(), face.tangent());
        ForceComponents {
            fx: f[0],
            fy: f[1],
            f_n: n[0] * f[0] + n[1] * f[1],
            f_t: t[0] * f[0] + t[1] * f[1],
        }
    }

    /// The face's friction angle δ = atan(F_T / −F_N), degrees (positive when the grains drag
    /// the plough up its face; see [`delta_deg`]).
    pub fn delta_deg(&self) -> f64 {
        delta_deg(self.f_n, self.f_t)
    }

    /// Each component × `w` (per unit width to the plough's total).
    pub fn scaled(self, w: f64) -> Self {
        ForceComponents {
            fx: self.fx * w,
            fy: self.fy * w,
            f_n: self.f_n * w,
            f_t: self.f_t * w,
        }
    }
}

/// The force of the grains on the plough's face.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PloughForce {
    /// Per unit width (force / length in 2D).
    pub per_width: ForceComponents,
    /// × the scene's `plough.width`.
    pub total: ForceComponents,
    pub width: f64,
    /// Upper end of the integral: where the free surface meets the face, capped at the
    /// blade's top.
    pub y_top: f64,
    /// The rows that entered the integral: (Y, traction σ·n̂ at the face).
    pub face_traction: Vec<(f64, [f64; 2])>,
}

/// The values `at(k)` of row `iy`'s nodes extrapolated to the face as σ is (docs/METHOD.md
/// §4.9), and the row's first node; `None` when the row has no valid node within 2h of the
/// face.
fn at_face<const N: usize>(
    kin: &Kinematics,
    face: &Face,
    region: &YieldRegion,
    iy: usize,
    at: impl Fn(usize) -> [f64; N],
) -> Option<([f64; N], usize)> {
    let g = &kin.grid;
    let RowStart::Node { ix } = region.start[iy] else {
        return None;
    };
    let k1 = g.index(ix, iy);
    let s1 = at(k1);
    let second = (ix + 1..g.nx).find(|&i| kin.valid[g.index(i, iy)]);
    let Some(i2) = second.filter(|&i| region.flowing[g.index(i, iy)] == region.flowing[k1]) else {
        return Some((s1, k1));
    };
    let s2 = at(g.index(i2, iy));
    let (x1, x2) = (g.x(ix), g.x(i2));
    let w = (face.x_p(g.y(iy)) - x1) / (x2 - x1);
    Some((std::array::from_fn(|c| s1[c] + w * (s2[c] - s1[c])), k1))
}

/// The face's shear from Coulomb friction on the plough (the option `wall-friction`,
/// docs/METHOD.md §4.10): σ_nt = μ p at the face, μ = min(k/√2, μ_w), acting along the grains'
/// slip, in place of σ_nt = k p D̂_nt. The normal traction stays the rheology's.
#[derive(Debug, Clone, Copy)]
pub struct WallFriction<'a> {
    /// μ = min(k/√2, μ_w).
    pub mu: f64,
    /// p per node, extrapolated to the face as σ is.
    pub p: &'a [f64],
}

impl<'a> WallFriction<'a> {
    /// The closure for the grains' friction on the plough μ_w, capped at the most shear ratio
    /// σ_nt / p the rheology carries, k/√2 (D̂ a pure shear on the face's axes, eq. 5.1).
    pub fn new(k: f64, mu_w: f64, p: &'a [f64]) -> WallFriction<'a> {
        WallFriction {
            mu: mu_w.min(k / std::f64::consts::SQRT_2),
            p,
        }
    }

    /// The traction `t` with its tangential part replaced by μ p along `slip`'s sign (the
    /// grains' velocity along t̂ in the plough's frame: the friction drags the plough their
    /// way); no shear where they do not slip.
    pub fn traction(&self, face: &Face, t: [f64; 2], p: f64, slip: f64) -> [f64; 2] {
        let (n, tt) = (face.normal(), face.tangent());
        let t_n = t[0] * n[0] + t[1] * n[1];
        let t_t = if slip == 0.0 {
            0.0
        } else {
            self.mu * p * slip.signum()
        };
        [t_n * n[0] + t_t * tt[0], t_n * n[1] + t_t * tt[1]]
    }
}

/// The traction σ·n̂ at the face in row `iy`: σ extrapolated to the face (docs/METHOD.md §4.9),
/// its shear from `wall` when given.
fn row_traction(
    kin: &Kinematics,
    face: &Face,
    region: &YieldRegion,
    stress: &StressField,
    wall: Option<&WallFriction>,
    iy: usize,
) -> Option<[f64; 2]> {
    let Some(w) = wall else {
        let (s, _) = at_face(kin, face, region, iy, |k| stress.at(k))?;
        return Some(face.traction(s));
    };
    let ([sxx, sxy, syy, p], k1) = at_face(kin, face, region, iy, |k| {
        let [a, b, c] = stress.at(k);
        [a, b, c, w.p[k]]
    })?;
    let tt = face.tangent();
    let slip = kin.vx[k1] * tt[0] + kin.vy[k1] * tt[1];
    Some(w.traction(face, face.traction([sxx, sxy, syy]), p, slip))
}

/// F = ∫ σ·n̂ dY / sin α over 0 ≤ Y ≤ Y_top by the trapezoid rule (docs/METHOD.md §4.9), the
/// face's shear from `wall` when given.
pub fn face_force(
    kin: &Kinematics,
    face: &Face,
    region: &YieldRegion,
    stress: &StressField,
    wall: Option<&WallFriction>,
    y_top: f64,
    width: f64,
) -> Result<(PloughForce, Vec<String>), KineticsError> {
    let g = &kin.grid;
    let tol = 1e-9 * g.h;
    let mut warnings = Vec::new();
    let mut points: Vec<(f64, [f64; 2])> = Vec::new();
    for iy in 0..g.ny {
        let y = g.y(iy);
        if y < -tol || y >= y_top - tol {
            continue;
        }
        if let Some(t) = row_traction(kin, face, region, stress, wall, iy) {
            points.push((y, t));
        }
    }
    if y_top <= tol {
        warnings.push(format!(
            "the free surface meets the face at Y = {y_top} ≤ 0 (the tip): no grains on the \
             face, the force is zero. Check plough.depth and plough.type against the dumps \
             (`espm-post scene --from DUMPDIR` measures both)"
        ));
    } else if points.is_empty() {
        return Err(KineticsError::NoFaceData { y_top });
    }
    if let Some(&(y0, _)) = points.first()
        && y0 > tol
    {
        warnings.push(format!(
            "the force integral starts at Y = {y0}, not at the tip: the rows below have no \
             face value, their part is missing. A region reaching below the tip (--region \
             YMIN < 0) and more frames fill them"
        ));
    }
    if let Some(&(y1, _)) = points.last()
        && y_top - y1 > g.h * (1.0 + 1e-9)
    {
        warnings.push(format!(
            "the last row with a face value is Y = {y1}, more than h below Y_top = {y_top}: the \
             traction is taken linear from there to zero at Y_top. More frames, or a coarser \
             grid (--grid), put samples in the rows near the surface"
        ));
    }
    let f = trapezoid(&points, y_top).map(|c| c / face.sin);
    let per_width = ForceComponents::from_vector(face, f);
    Ok((
        PloughForce {
            per_width,
            total: per_width.scaled(width),
            width,
            y_top,
            face_traction: points,
        },
        warnings,
    ))
}

/// ∫ t dY over the points, then linearly to a zero traction at `y_top`.
fn trapezoid(points: &[(f64, [f64; 2])], y_top: f64) -> [f64; 2] {
    let mut f = [0.0; 2];
    let ends = points
        .iter()
        .copied()
        .chain(std::iter::once((y_top, [0.0, 0.0])));
    let mut prev: Option<(f64, [f64; 2])> = None;
    for (y, t) in ends {
        if let Some((y0, t0)) = prev {
            for c in 0..2 {
                f[c] += 0.5 * (y - y0) * (t0[c] + t[c]);
            }
        }
        prev = Some((y, t));
    }
    if points.is_empty() { [0.0; 2] } else { f }
}

/// The direct DEM force on the plough for comparison (docs/METHOD.md §4, comparisons).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DemForce {
    pub fx: f64,
    pub fy: f64,
    /// Standard errors of the frame means.
    pub fx_stderr: f64,
    pub fy_stderr: f64,
    /// Dump frames averaged.
    pub frames: usize,
    /// The part from the contacts on the face side of the blade, and from those behind it
    /// (`crate::kinematics::sides`), when the dumps carry the plough's contact lists.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub front: Option<SideForce>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub back: Option<SideForce>,
    /// The front's part from the grains at or above the tip's centre: what ESPM's face
    /// integral covers (the rest presses on the tip's underside).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub front_above_tip: Option<SideForce>,
}

/// The DEM force from the contacts on one side of the blade: lab components and F_N = n̂·F,
/// F_T = t̂·F on the face's axes, each a mean over frames with its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SideForce {
    /// The means (`fx`, `fy`, `fn`, `ft` in `forces.json`).
    #[serde(flatten)]
    pub force: ForceComponents,
    pub fx_stderr: f64,
    pub fy_stderr: f64,
    pub fn_stderr: f64,
    pub ft_stderr: f64,
    /// Frames averaged.
    pub frames: usize,
}

impl SideForce {
    /// The mean of per-frame forces `f` (lab x, y) with standard errors (frames taken as
    /// independent), projected on `face`; `None` without frames.
    pub fn of_frames(f: &[[f64; 2]], face: &Face) -> Option<SideForce> {
        if f.is_empty() {
            return None;
        }
        let (n, t) = (face.normal(), face.tangent());
        let rows: Vec<[f64; 4]> = f
            .iter()
            .map(|v| {
                let dot = |a: [f64; 2]| a[0] * v[0] + a[1] * v[1];
                [v[0], v[1], dot(n), dot(t)]
            })
            .collect();
        let k = rows.len() as f64;
        let stat = |c: usize| {
            let (m, var) = mean_var(&rows.iter().map(|r| r[c]).collect::<Vec<_>>());
            (m, (var / k).sqrt())
        };
        let [(fx, sx), (fy, sy), (f_n, sn), (f_t, st)] = [stat(0), stat(1), stat(2), stat(3)];
        Some(SideForce {
            force: ForceComponents { fx, fy, f_n, f_t },
            fx_stderr: sx,
            fy_stderr: sy,
            fn_stderr: sn,
            ft_stderr: st,
            frames: f.len(),
        })
    }

    /// The frame-weighted mean of several windows' forces, with the standard error of that
    /// mean (windows independent); `None` when there is none.
    pub fn pooled(parts: &[SideForce]) -> Option<SideForce> {
        let p = crate::util::stats::Pooled::new(parts, |p| p.frames)?;
        Some(SideForce {
            force: ForceComponents {
                fx: p.mean(|p| p.force.fx),
                fy: p.mean(|p| p.force.fy),
                f_n: p.mean(|p| p.force.f_n),
                f_t: p.mean(|p| p.force.f_t),
            },
            fx_stderr: p.stderr(|p| p.fx_stderr),
            fy_stderr: p.stderr(|p| p.fy_stderr),
            fn_stderr: p.stderr(|p| p.fn_stderr),
            ft_stderr: p.stderr(|p| p.ft_stderr),
            frames: parts.iter().map(|p| p.frames).sum(),
        })
    }
}

/// δ = atan(F_T / −F_N) in degrees: the angle of a force on the face from its inward normal
/// (the grains press on the face, F_N < 0), taken with atan2 so that a face pulled outward
/// (F_N > 0) reads beyond ±90° rather than as a small angle. NaN for no force at all (a side
/// of the blade no grain touched), whose angle is undefined.
pub fn delta_deg(f_n: f64, f_t: f64) -> f64 {
    if f_n == 0.0 && f_t == 0.0 {
        return f64::NAN;
    }
    f_t.atan2(-f_n).to_degrees()
}

/// The settings that produced a force, as `forces.json` records them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForceSettings {
    pub rheology: &'static str,
    pub grid: f64,
    pub beta: f64,
    pub phi_deg: f64,
    pub k: f64,
    pub alpha_deg: f64,
    pub gravity: f64,
    pub rho: f64,
    /// Where ρ came from: "--density", "espm.density" or "grains.density × phi_b".
    pub rho_source: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phi_b: Option<f64>,
    pub h_bed: f64,
    pub y_top: f64,
    pub width: f64,
    pub dnorm_max: f64,
    pub dnorm_c: f64,
    /// The pressure's discretisation error by step doubling, relative to the run's largest p
    /// (a warning names it from 2%).
    pub step_error: f64,
    /// The method's preset (docs/METHOD.md §4.10; `paper`: §4 as written).
    pub method: &'static str,
    /// Anything else the caller records (spar, window, files), free-form.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// The path of a null in the JSON (serde_json writes non-finite floats as null).
pub(crate) fn non_finite(v: &serde_json::Value, at: &str) -> Option<String> {
    match v {
        serde_json::Value::Null => Some(at.to_string()),
        serde_json::Value::Object(m) => m
            .iter()
            .find_map(|(key, x)| non_finite(x, &format!("{at}.{key}"))),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| non_finite(x, &format!("{at}[{i}]"))),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delta_is_atan_of_ft_over_minus_fn_and_beyond_90_degrees_for_a_pulled_face() {
        assert!((delta_deg(-2.0, 1.0) - 0.5f64.atan().to_degrees()).abs() < 1e-12);
        assert!((delta_deg(-2.0, -1.0) + 0.5f64.atan().to_degrees()).abs() < 1e-12);
        assert!(delta_deg(2.0, 1.0) > 90.0);
        assert!(delta_deg(0.0, -0.0).is_nan(), "no force, no angle");
        let c = ForceComponents {
            fx: 0.0,
            fy: 0.0,
            f_n: -3.0,
            f_t: 3.0,
        };
        assert!((c.delta_deg() - 45.0).abs() < 1e-12);
    }

    #[test]
    fn trapezoid_is_exact_for_a_linear_traction_to_zero() {
        let pts: Vec<(f64, [f64; 2])> = (0..4)
            .map(|j| {
                let y = j as f64 * 0.5;
                (y, [2.0 - y, -(2.0 - y)])
            })
            .collect();
        let f = trapezoid(&pts, 2.0);
        assert!((f[0] - 2.0).abs() < 1e-14 && (f[1] + 2.0).abs() < 1e-14);
        assert_eq!(trapezoid(&[], 2.0), [0.0, 0.0]);
    }

    #[test]
    fn wall_friction_replaces_the_shear_along_the_slip_and_keeps_the_normal_traction() {
        let face = Face::new(50.0);
        let k = 1.0;
        let w = WallFriction::new(k, 0.3, &[]);
        assert_eq!(w.mu, 0.3);
        assert!((WallFriction::new(k, 2.0, &[]).mu - k / 2f64.sqrt()).abs() < 1e-15);
        let t = [-3.0, 1.0];
        let before = ForceComponents::from_vector(&face, t);
        for (slip, sign) in [(0.7, 1.0), (-0.2, -1.0), (0.0, 0.0)] {
            let after = ForceComponents::from_vector(&face, w.traction(&face, t, 5.0, slip));
            assert!((after.f_n - before.f_n).abs() < 1e-14);
            assert!(
                (after.f_t - sign * 0.3 * 5.0).abs() < 1e-14,
                "{slip}: {}",
                after.f_t
            );
        }
    }

    #[test]
    fn normal_and_tangential_parts_are_projections() {
        let face = Face::new(50.0);
        let c = ForceComponents::from_vector(&face, [-3.0, 1.0]);
        let (n, t) = (face.normal(), face.tangent());
        assert!((c.f_n * n[0] + c.f_t * t[0] + 3.0).abs() < 1e-14);
        assert!((c.f_n * n[1] + c.f_t * t[1] - 1.0).abs() < 1e-14);
    }
}
