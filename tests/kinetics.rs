//! The kinetics stages (paper §5; docs/METHOD.md §4.5–4.9) on analytic fields: the hydrostatic bed,
//! manufactured solutions with their order of convergence, the extremes users reach, and the
//! sign of the force on a plough that pushes grains.

use espm::grid::Grid;
use espm::kinematics::Kinematics;
use espm::kinetics::rheology::k_of_phi;
use espm::kinetics::surface::SolidFraction;
use espm::kinetics::{
    DemForce, DemPressure, Face, KineticsError, KineticsInput, KineticsResult, SurfaceInput, solve,
};
use espm::pipeline::{ForcesReport, Provenance};
use espm::scene::{Method, MethodOption, Scene};

/// Velocity, velocity gradient L_ij = ∂V_i/∂X_j and acceleration at a point.
#[derive(Debug, Clone, Copy)]
struct Point {
    v: [f64; 2],
    l: [[f64; 2]; 2],
    a: [f64; 2],
}

/// A grid from the face line at Y = `top` to X = `x_max`, rows Y = 0 … `top`.
fn grid(h: f64, alpha: f64, top: f64, x_max: f64) -> Grid {
    let x_min = Face::new(alpha).x_p(top);
    Grid {
        h,
        i0: (x_min / h).floor() as i64,
        j0: 0,
        nx: ((x_max - (x_min / h).floor() * h) / h).round() as usize + 1,
        ny: (top / h).round() as usize + 1,
    }
}

/// The kinematics of an analytic flow; nodes behind the face are invalid (NaN).
fn kinematics(g: Grid, alpha: f64, flow: impl Fn(f64, f64) -> Point) -> Kinematics {
    let face = Face::new(alpha);
    Kinematics::filled(g, 0.0, alpha, |x, y| {
        let p = flow(x, y);
        let finite = p.v.iter().chain(p.l.iter().flatten()).chain(&p.a);
        (face.ahead(x, y, g.h) && finite.copied().all(f64::is_finite)).then_some((p.v, p.l, p.a))
    })
}

/// A scene for the method `paper` (the closed forms below are its).
fn scene(alpha: f64, phi: f64, beta: f64, rho: Option<f64>) -> Scene {
    let mut s = Scene::default();
    s.espm.method = Method::Paper;
    s.plough.angle_deg = alpha;
    s.espm.phi_deg = phi;
    s.espm.beta = beta;
    s.espm.density = rho;
    s.plough.width = 2.5;
    s
}

fn run_flat(kin: &Kinematics, s: &Scene, height: f64) -> Result<KineticsResult, KineticsError> {
    solve(&KineticsInput {
        kin,
        surface: SurfaceInput::Flat { height },
        scene: s,
        blade_top: Some(height),
        density_override: None,
        dem_pressure: None,
    })
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The lithostatic force per unit width on a face of depth H: ρgH²/(2 sin α)·(−n̂).
fn lithostatic_force(rho: f64, g: f64, depth: f64, alpha: f64) -> [f64; 2] {
    let face = Face::new(alpha);
    let m = rho * g * depth * depth / (2.0 * face.sin);
    [-m * face.sin, -m * face.cos]
}

fn assert_force(res: &KineticsResult, expected: [f64; 2], tol: f64) {
    let f = &res.force.per_width;
    assert!(
        rel(f.fx, expected[0]) < tol,
        "fx {} vs {}",
        f.fx,
        expected[0]
    );
    assert!(
        rel(f.fy, expected[1]) < tol,
        "fy {} vs {}",
        f.fy,
        expected[1]
    );
}

fn translation(vc: f64) -> impl Fn(f64, f64) -> Point {
    move |_, _| Point {
        v: [-vc, 0.0],
        l: [[0.0; 2]; 2],
        a: [0.0; 2],
    }
}

#[test]
fn hydrostatic_rigid_translation_gives_the_lithostatic_force() {
    for alpha in [50.0, 90.0, 30.0] {
        let g = grid(0.5, alpha, 10.0, 20.0);
        let kin = kinematics(g, alpha, translation(10.0));
        let s = scene(alpha, 25.0, 0.05, Some(1.3));
        let res = run_flat(&kin, &s, 10.0).unwrap();
        assert_force(&res, lithostatic_force(1.3, 1.0, 10.0, alpha), 1e-6);
        let f = &res.force.per_width;
        let face = Face::new(alpha);
        assert!(rel(f.f_n, -1.3 * 100.0 / (2.0 * face.sin)) < 1e-6);
        assert!(
            f.f_t.abs() < 1e-9,
            "no shear on a hydrostatic face: {}",
            f.f_t
        );
        assert!(rel(res.force.total.fx, 2.5 * f.fx) < 1e-12);
        assert!(res.warnings.iter().any(|w| w.contains("no flow")));
        assert!(res.flowing.iter().all(|&f| !f));
    }
}

/// With `wall-friction` the hydrostatic face carries F_T = μ F_N's magnitude along the grains'
/// slip up the face, μ = μ_w below k/√2 and k/√2 above it; F_N stays lithostatic.
#[test]
fn wall_friction_on_a_hydrostatic_face_is_coulomb_capped_by_the_rheology() {
    let alpha = 50.0;
    let g = grid(0.5, alpha, 10.0, 20.0);
    let kin = kinematics(g, alpha, translation(10.0));
    let face = Face::new(alpha);
    let f_n = -1.3 * 100.0 / (2.0 * face.sin);
    let k = k_of_phi(25.0);
    for (mu_w, mu) in [(0.2, 0.2), (0.9, k / 2f64.sqrt())] {
        let mut s = scene(alpha, 25.0, 0.05, Some(1.3));
        s.grains.friction = mu_w;
        s.espm.options = vec![MethodOption::WallFriction];
        let f = run_flat(&kin, &s, 10.0).unwrap().force.per_width;
        assert!(rel(f.f_n, f_n) < 1e-6, "F_N {} vs {f_n}", f.f_n);
        assert!(
            rel(f.f_t, -mu * f_n) < 1e-6,
            "mu_w {mu_w}: F_T {} vs {}",
            f.f_t,
            -mu * f_n
        );
    }
    // A rough face takes the cap whatever μ_w, and wins over wall-friction's μ_w.
    let mut s = scene(alpha, 25.0, 0.05, Some(1.3));
    s.grains.friction = 0.2;
    s.espm.options = vec![MethodOption::WallFriction, MethodOption::RoughFace];
    let f = run_flat(&kin, &s, 10.0).unwrap().force.per_width;
    let cap = k / 2f64.sqrt();
    assert!(
        rel(f.f_t, -cap * f_n) < 1e-6,
        "rough: F_T {} vs {}",
        f.f_t,
        -cap * f_n
    );
}

/// The simple shear V = (−10 + 0.8 Y, 0) on the face's grid (h = 0.5, 10 deep, 20 long).
fn face_shear(alpha: f64) -> Kinematics {
    let g = grid(0.5, alpha, 10.0, 20.0);
    kinematics(g, alpha, |_, y| Point {
        v: [-10.0 + 0.8 * y, 0.0],
        l: [[0.0, 0.8], [0.0, 0.0]],
        a: [0.0; 2],
    })
}

#[test]
fn hydrostatic_simple_shear_at_zero_friction_gives_the_lithostatic_force() {
    let alpha = 50.0;
    let kin = face_shear(alpha);
    let s = scene(alpha, 0.0, 0.05, Some(1.3));
    let res = run_flat(&kin, &s, 10.0).unwrap();
    // The corner node at the top of the face has no neighbour along Y: the one warning.
    assert!(
        res.warnings
            .iter()
            .all(|w| w.contains("no neighbour along an axis")),
        "{:?}",
        res.warnings
    );
    assert!(res.integrated.iter().filter(|&&i| i).count() > 100);
    assert_force(&res, lithostatic_force(1.3, 1.0, 10.0, alpha), 1e-6);
}

/// Solid fraction `phi` averaged over each cell of a bed filling Y ∈ [ylow, surface(X)].
fn bed(g: &Grid, phi: f64, ylow: f64, surface: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<u64>) {
    let mut sf = vec![0.0; g.len()];
    let mut count = vec![0; g.len()];
    for k in 0..g.len() {
        let (ix, iy) = g.coords(k);
        let (y0, y1) = (g.y(iy) - g.h / 2.0, g.y(iy) + g.h / 2.0);
        let overlap = (y1.min(surface(g.x(ix))) - y0.max(ylow)).clamp(0.0, g.h);
        sf[k] = phi * overlap / g.h;
        count[k] = (overlap > 0.0) as u64 * 20;
    }
    (sf, count)
}

/// A grid from the face line at Y = `top` to `x_max`, rows from `y_min` to `top`.
fn tall_grid(h: f64, alpha: f64, y_min: f64, top: f64, x_max: f64) -> Grid {
    let mut g = grid(h, alpha, top, x_max);
    g.j0 = (y_min / h).round() as i64;
    g.ny = ((top - y_min) / h).round() as usize + 1;
    g
}

#[test]
fn hydrostatic_bed_with_measured_surface_and_density() {
    let alpha = 50.0;
    let g = tall_grid(0.5, alpha, -3.5, 14.0, 30.0);
    let kin = kinematics(g, alpha, translation(5.0));
    let (sf, count) = bed(&g, 0.82, -3.0, |_| 10.0);
    let s = scene(alpha, 30.0, 0.05, None);
    let res = solve(&KineticsInput {
        kin: &kin,
        surface: SurfaceInput::Measured(SolidFraction {
            solid_fraction: &sf,
            count: &count,
            full_column_x: 30.0,
        }),
        scene: &s,
        blade_top: Some(12.0),
        density_override: None,
        dem_pressure: None,
    })
    .unwrap();
    assert!((res.surface.phi_b.unwrap() - 0.82).abs() < 1e-12);
    assert!((res.surface.h_bed - 10.0).abs() < 1e-12);
    assert_eq!(res.rho_source, "grains.density × phi_b");
    let rho = s.grains.density * 0.82;
    assert!(rel(res.rho, rho) < 1e-12);
    assert!(
        (res.force.y_top - 10.0).abs() < 1e-9,
        "Y_top {}",
        res.force.y_top
    );
    assert_force(&res, lithostatic_force(rho, 1.0, 10.0, alpha), 1e-6);
}

#[test]
fn density_override_wins_and_a_flat_field_without_density_is_refused() {
    let alpha = 50.0;
    let kin = kinematics(grid(0.5, alpha, 6.0, 12.0), alpha, translation(1.0));
    let s = scene(alpha, 25.0, 0.05, None);
    let err = run_flat(&kin, &s, 6.0).unwrap_err().to_string();
    assert!(err.contains("espm.density"), "{err}");
    let res = solve(&KineticsInput {
        kin: &kin,
        surface: SurfaceInput::Flat { height: 6.0 },
        scene: &scene(alpha, 25.0, 0.05, Some(2.0)),
        blade_top: Some(6.0),
        density_override: Some(1.5),
        dem_pressure: None,
    })
    .unwrap();
    assert_eq!((res.rho, res.rho_source), (1.5, "--density"));
    assert_force(&res, lithostatic_force(1.5, 1.0, 6.0, alpha), 1e-6);
}

/// A manufactured solution on Y ∈ [0, H], X ∈ [X_p(Y), X_max]: the isochoric velocity of
/// the stream function ψ = γY²/2 + εγℓ² sin(X/ℓ) sin(Y/ℓ) (minus v_c x̂), the pressure
/// p = ρg(H − Y)[1 + c₀(X_max − X)/X_max (1 + 0.3 sin Y)] (lithostatic at X_max and zero at the
/// surface), and the acceleration that σ = −p1 + k p D̂ balances in (5.4)–(5.5).
struct Manufactured {
    alpha: f64,
    phi: f64,
    k: f64,
    rho: f64,
    depth: f64,
    x_max: f64,
}

impl Manufactured {
    const VC: f64 = 2.0;
    const GAMMA: f64 = 1.0;
    const EPS: f64 = 0.4;
    const ELL: f64 = 3.0;
    const C0: f64 = 0.8;

    fn new(phi: f64) -> Self {
        Manufactured {
            alpha: 50.0,
            phi,
            k: k_of_phi(phi),
            rho: 1.1,
            depth: 4.0,
            x_max: 8.0,
        }
    }

    fn velocity(&self, x: f64, y: f64) -> ([f64; 2], [[f64; 2]; 2]) {
        let (g, e, l) = (Self::GAMMA, Self::EPS, Self::ELL);
        let (sx, cx, sy, cy) = ((x / l).sin(), (x / l).cos(), (y / l).sin(), (y / l).cos());
        let v = [
            -Self::VC + g * y + e * g * l * sx * cy,
            -e * g * l * cx * sy,
        ];
        let lxx = e * g * cx * cy;
        let grad = [[lxx, g - e * g * sx * sy], [e * g * sx * sy, -lxx]];
        (v, grad)
    }

    fn dhat(&self, x: f64, y: f64) -> [f64; 3] {
        let (_, l) = self.velocity(x, y);
        let d = [l[0][0], 0.5 * (l[0][1] + l[1][0]), l[1][1]];
        let n = (d[0] * d[0] + 2.0 * d[1] * d[1] + d[2] * d[2]).sqrt();
        d.map(|c| c / n)
    }

    fn p(&self, x: f64, y: f64) -> f64 {
        let shape = 1.0 + Self::C0 * (self.x_max - x) / self.x_max * (1.0 + 0.3 * y.sin());
        self.rho * (self.depth - y) * shape
    }

    /// a from the momentum balances (5.4)–(5.5) with σ = −p1 + k p D̂: ρa = ∇·σ − ρg ŷ. The
    /// derivatives of σ are central differences of the analytic σ (step 1e-5, error ~1e-10).
    /// (5.6), eliminated from these two, then holds for p without being used to build a.
    fn point(&self, x: f64, y: f64) -> Point {
        let (v, l) = self.velocity(x, y);
        let del = 1e-5;
        let ddx =
            |c: usize| (self.stress(x + del, y)[c] - self.stress(x - del, y)[c]) / (2.0 * del);
        let ddy =
            |c: usize| (self.stress(x, y + del)[c] - self.stress(x, y - del)[c]) / (2.0 * del);
        let ax = (ddx(0) + ddy(1)) / self.rho;
        let ay = (ddx(1) + ddy(2)) / self.rho - 1.0;
        Point { v, l, a: [ax, ay] }
    }

    fn stress(&self, x: f64, y: f64) -> [f64; 3] {
        let (p, d) = (self.p(x, y), self.dhat(x, y));
        [
            -p + self.k * p * d[0],
            self.k * p * d[1],
            -p + self.k * p * d[2],
        ]
    }

    /// F per unit width by composite Simpson with 4000 panels.
    fn force(&self) -> [f64; 2] {
        let face = Face::new(self.alpha);
        let n = 4000;
        let dy = self.depth / n as f64;
        let mut f = [0.0; 2];
        for i in 0..=n {
            let y = i as f64 * dy;
            let w = if i == 0 || i == n {
                1.0
            } else {
                [2.0, 4.0][i % 2]
            } * dy
                / 3.0;
            let t = face.traction(self.stress(face.x_p(y), y));
            f[0] += w * t[0] / face.sin;
            f[1] += w * t[1] / face.sin;
        }
        f
    }

    /// Largest relative error of p over the integrated nodes, and of |F|, at spacing h.
    fn errors(&self, h: f64) -> (f64, f64, KineticsResult) {
        self.errors_with(h, &[], 0.0)
    }

    /// [`Self::errors`] with the method's `options` and the velocity gradient perturbed at
    /// each node by `noise` × a fixed pseudo-random number in [−1, 1] (one per component).
    fn errors_with(
        &self,
        h: f64,
        options: &[MethodOption],
        noise: f64,
    ) -> (f64, f64, KineticsResult) {
        let g = grid(h, self.alpha, self.depth, self.x_max);
        let kin = kinematics(g, self.alpha, |x, y| {
            let mut p = self.point(x, y);
            for (c, l) in p.l.iter_mut().flatten().enumerate() {
                *l += noise * pseudo_random(x, y, c);
            }
            p
        });
        let mut s = scene(self.alpha, self.phi, 0.05, Some(self.rho));
        s.espm.options = options.to_vec();
        let res = run_flat(&kin, &s, self.depth).unwrap();
        let (mut ep, mut pmax): (f64, f64) = (0.0, 0.0);
        for k in 0..g.len() {
            if res.integrated[k] {
                let (ix, iy) = g.coords(k);
                let exact = self.p(g.x(ix), g.y(iy));
                ep = ep.max((res.pressure[k] - exact).abs());
                pmax = pmax.max(exact);
            }
        }
        let fe = self.force();
        let f = &res.force.per_width;
        let ef = (f.fx - fe[0]).hypot(f.fy - fe[1]) / fe[0].hypot(fe[1]);
        (ep / pmax, ef, res)
    }
}

/// What a convergence study on the manufactured solution must show: the error ratios of p
/// and F between successive halvings of h, the discretisation estimate over the true p error,
/// and the warning that names the estimate where it passes 2%.
struct Orders {
    p: std::ops::Range<f64>,
    f: std::ops::Range<f64>,
    estimate: std::ops::Range<f64>,
    warning: &'static str,
}

impl Orders {
    /// Checks `runs` (p error, F error, result), from the coarsest h to the finest.
    fn check(&self, phi: f64, runs: &[(f64, f64, KineticsResult)]) {
        for w in runs.windows(2) {
            let (rp, rf) = (w[0].0 / w[1].0, w[0].1 / w[1].1);
            eprintln!("phi {phi} ratios: p {rp:.2}, F {rf:.2}");
            assert!(self.p.contains(&rp), "phi {phi}: p error ratio {rp}");
            assert!(self.f.contains(&rf), "phi {phi}: F error ratio {rf}");
        }
        for (ep, ef, res) in runs {
            eprintln!(
                "phi {phi} h {}: p error {ep:.3e}, F error {ef:.3e}, estimate {:.3e}",
                res.grid.h, res.step_error
            );
            let ratio = res.step_error / ep;
            assert!(
                self.estimate.contains(&ratio),
                "phi {phi}: estimate/error {ratio}"
            );
            assert_eq!(warned(res, self.warning), res.step_error > 0.02);
        }
    }
}

#[test]
fn manufactured_solution_recovers_p_and_f_at_second_order() {
    for phi in [10.0, 25.0, 38.0] {
        let m = Manufactured::new(phi);
        let hs = [0.5, 0.25, 0.125];
        let runs: Vec<(f64, f64, KineticsResult)> = hs.iter().map(|&h| m.errors(h)).collect();
        for (_, _, res) in &runs {
            // Every row from the face to X_max flows and is integrated.
            let g = res.grid;
            assert!(res.yield_boundary.iter().all(|x| x == &Some(g.x(g.nx - 1))));
        }
        // The step-doubling estimate sees the ODE's part of the error (not that of the
        // differences of D̂): the right order of magnitude, and a warning where it is large.
        let orders = Orders {
            p: 3.2..5.0,
            f: 3.0..5.5,
            estimate: 0.15..2.0,
            warning: "step doubling",
        };
        orders.check(phi, &runs);
        if phi < 30.0 {
            assert!(runs[1].0 < 5e-3 && runs[1].1 < 5e-3, "phi {phi}, h = 0.25");
        } else {
            // Near the singular angle A = k²/2 − 1 = −0.19 amplifies the error: 38% in p at
            // h = 0.25 on this field, and the user is told.
            assert!(runs.iter().all(|r| warned(&r.2, "step doubling")));
        }
    }
}

/// A fixed number in [−1, 1] for the point (x, y) and component `c` (a hash, not a generator).
fn pseudo_random(x: f64, y: f64, c: usize) -> f64 {
    let v = ((x * 12.9898 + y * 78.233 + c as f64 * 37.719).sin() * 43758.5453).fract();
    2.0 * v.abs() - 1.0
}

#[test]
fn smoothed_directions_keep_a_smooth_solution_and_damp_noise_in_the_pressure() {
    let m = Manufactured::new(25.0);
    let smooth = [MethodOption::SmoothDirection];
    // On the smooth field (D̂ varies over 3 lengths on a bed 4 deep) smoothing biases p by
    // 5% (1.9e-3 raw, 5.2e-2 smoothed at h = 0.25): the price, largest at the runs' ends.
    let (raw, _, _) = m.errors_with(0.25, &[], 0.0);
    let (smoothed, _, res) = m.errors_with(0.25, &smooth, 0.0);
    eprintln!("clean: p error {raw:.3e} raw, {smoothed:.3e} smoothed");
    assert!(smoothed < 0.08, "{smoothed}");
    assert!(
        res.warnings.iter().all(|w| !w.contains("smooth")),
        "{:?}",
        res.warnings
    );
    // Noise of 10% of the shear rate in L: the raw differences of D̂ amplify it (p 5× off),
    // the smoothed ones do not (8%).
    let (raw, _, _) = m.errors_with(0.25, &[], 0.1);
    let (smoothed, _, _) = m.errors_with(0.25, &smooth, 0.1);
    eprintln!("noisy: p error {raw:.3e} raw, {smoothed:.3e} smoothed");
    assert!(
        smoothed < 0.1 && raw > 1.0,
        "raw {raw}, smoothed {smoothed}"
    );
}

#[test]
fn least_squares_pressure_recovers_p_and_f_at_second_order_and_resists_noise() {
    let lsq = [MethodOption::LsqPressure];
    for phi in [10.0, 25.0, 38.0] {
        let m = Manufactured::new(phi);
        let runs: Vec<(f64, f64, KineticsResult)> = [0.5, 0.25, 0.125]
            .iter()
            .map(|&h| m.errors_with(h, &lsq, 0.0))
            .collect();
        for (_, _, res) in &runs {
            assert!(
                res.warnings.iter().all(|w| !w.contains("ODE")),
                "{:?}",
                res.warnings
            );
        }
        // The 2h estimate is of the error's order, and warned about above 2%.
        let orders = Orders {
            p: 3.0..5.5,
            f: 2.5..6.0,
            estimate: 0.1..3.0,
            warning: "least-squares pressure's",
        };
        orders.check(phi, &runs);
    }
    // Noise of 10% of the shear rate in L, as for smooth-direction: the ODE's raw differences
    // of D̂ amplify it (p 5× off); the balances of σ, which never differentiate D̂ on its own,
    // leave a tenth of that (49%; smooth-direction's smoothing leaves 8%).
    let m = Manufactured::new(25.0);
    let (raw, _, _) = m.errors_with(0.25, &[], 0.1);
    let (least, _, _) = m.errors_with(0.25, &lsq, 0.1);
    eprintln!("noisy: p error {raw:.3e} by the ODE, {least:.3e} by least squares");
    assert!(
        least < 0.6 && least < raw / 5.0,
        "ODE {raw}, least squares {least}"
    );
}

#[test]
fn every_option_keeps_a_uniform_shear_exactly_as_paper_does() {
    let alpha = 50.0;
    let kin = face_shear(alpha);
    let mut s = scene(alpha, 25.0, 0.05, Some(1.3));
    let paper = run_flat(&kin, &s, 10.0).unwrap();
    s.espm.options = vec![
        MethodOption::DmaxQuantile,
        MethodOption::OuterContour,
        MethodOption::SmoothDirection,
        MethodOption::PhysicalSmoothing,
    ];
    let options = run_flat(&kin, &s, 10.0).unwrap();
    // D̂ is constant: its smoothed differences vanish as the raw ones do, the quantile of a
    // uniform |D| is |D|, and every row flows from the face to the end.
    assert!(rel(options.dnorm_max, paper.dnorm_max) < 1e-12);
    assert_eq!(options.flowing, paper.flowing);
    for (a, b) in options.pressure.iter().zip(&paper.pressure) {
        assert!(a.is_nan() && b.is_nan() || (a - b).abs() <= 1e-9 * b.abs().max(1.0));
    }
    assert_force(
        &options,
        [paper.force.per_width.fx, paper.force.per_width.fy],
        1e-9,
    );
}

/// The point values of a steady velocity field: L by central differences of the analytic V
/// (step 1e-6, error ~1e-10), a = L·V.
fn from_velocity(v: impl Fn(f64, f64) -> [f64; 2]) -> impl Fn(f64, f64) -> Point {
    move |x, y| {
        let del = 1e-6;
        let (vxp, vxm) = (v(x + del, y), v(x - del, y));
        let (vyp, vym) = (v(x, y + del), v(x, y - del));
        let l = [0, 1].map(|i| {
            [
                (vxp[i] - vxm[i]) / (2.0 * del),
                (vyp[i] - vym[i]) / (2.0 * del),
            ]
        });
        let vv = v(x, y);
        let a = [0, 1].map(|i| l[i][0] * vv[0] + l[i][1] * vv[1]);
        Point { v: vv, l, a }
    }
}

/// Grains pushed by the plough, in the plough frame: the isochoric corner flow of the stream
/// function ψ = −v_c r g(θ) about the tip (polar angle θ from +X). Below the shear band
/// θ_b = 35°, g = sin θ (rigid, V = −v_c x̂); in the wedge θ_b … θ_f = 180° − α between the band
/// and the face, g is the quadratic in θ that joins it with continuous slope and vanishes on
/// the face (no flow through it). V_r = −v_c g′, V_θ = v_c g: the grains in the wedge are
/// turned up along the face, in radial shear D_rθ = −v_c (g + g″)/(2r), as in a passive failure
/// wedge. The tip itself (r = 0) is singular and left invalid.
fn plough_flow(alpha: f64, vc: f64) -> impl Fn(f64, f64) -> Point {
    let (tb, tf) = (35f64.to_radians(), (180.0 - alpha).to_radians());
    let span = tf - tb;
    let c2 = -tb.sin() - span * tb.cos();
    // g and g′ of θ.
    let g = move |t: f64| -> (f64, f64) {
        if t <= tb {
            (t.sin(), t.cos())
        } else {
            let s = (t - tb) / span;
            (
                tb.sin() + tb.cos() * span * s + c2 * s * s,
                tb.cos() + 2.0 * c2 * s / span,
            )
        }
    };
    let flow = from_velocity(move |x, y| {
        let t = y.atan2(x);
        let (gv, gd) = g(t);
        let (vr, vt) = (-vc * gd, vc * gv);
        [vr * t.cos() - vt * t.sin(), vr * t.sin() + vt * t.cos()]
    });
    move |x, y| {
        if x.hypot(y) < 1e-3 {
            let nan = f64::NAN;
            return Point {
                v: [nan; 2],
                l: [[nan; 2]; 2],
                a: [nan; 2],
            };
        }
        flow(x, y)
    }
}

struct Case {
    alpha: f64,
    phi: f64,
    beta: f64,
    h: f64,
    vc: f64,
}

impl Case {
    fn new() -> Case {
        Case {
            alpha: 50.0,
            phi: 25.0,
            beta: 0.05,
            h: 0.5,
            vc: 2.0,
        }
    }

    fn kinematics(&self) -> Kinematics {
        let g = grid(self.h, self.alpha, 10.0, 24.0);
        kinematics(g, self.alpha, plough_flow(self.alpha, self.vc))
    }

    fn run(&self, kin: &Kinematics) -> Result<KineticsResult, KineticsError> {
        run_flat(
            kin,
            &scene(self.alpha, self.phi, self.beta, Some(1.0)),
            10.0,
        )
    }
}

/// Finite force and finite p, σ at every valid node ahead of the face.
fn assert_finite(res: &KineticsResult, kin: &Kinematics) {
    let f = &res.force.per_width;
    for v in [f.fx, f.fy, f.f_n, f.f_t] {
        assert!(v.is_finite(), "force {f:?}");
    }
    let g = kin.grid;
    let face = Face::new(50.0);
    for k in 0..g.len() {
        let (ix, iy) = g.coords(k);
        if kin.valid[k] && (face.ahead(g.x(ix), g.y(iy), g.h) || res.pressure[k].is_finite()) {
            assert!(res.pressure[k].is_finite(), "p at {ix},{iy}");
            assert!(res.stress.sxx[k].is_finite() && res.stress.sxy[k].is_finite());
        }
    }
    report(res, &Scene::default(), None).to_json().unwrap();
}

/// The corner flow is kinematics only: no stress field balances its acceleration, and from
/// v_c ≈ 10 on its centripetal part drives p tensile near the surface (and is warned of). The
/// sign checks therefore use the speeds where it is near quasi-static.
#[test]
fn a_plough_pushing_grains_feels_a_resisting_compressive_force() {
    for (phi, vc) in [
        (10.0, 0.1),
        (25.0, 1.0),
        (25.0, 5.0),
        (30.0, 2.0),
        (21.3, 1.0),
    ] {
        let case = Case {
            phi,
            vc,
            ..Case::new()
        };
        let kin = case.kinematics();
        let res = case.run(&kin).unwrap();
        assert_finite(&res, &kin);
        let f = &res.force.per_width;
        eprintln!("phi {phi} vc {vc}: {f:?} warnings {:?}", res.warnings);
        assert!(f.fx < 0.0, "F_x {} must resist the motion", f.fx);
        assert!(f.f_n < 0.0, "F·n̂ {} must press on the face", f.f_n);
        assert!(res.integrated.iter().any(|&i| i));
    }
}

/// The outcome of a run: finite output (checked) with its warnings, or the error's message.
fn outcome(case: &Case, kin: &Kinematics) -> Result<KineticsResult, String> {
    match case.run(kin) {
        Ok(res) => {
            assert_finite(&res, kin);
            Ok(res)
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(!msg.is_empty());
            Err(msg)
        }
    }
}

fn warned(res: &KineticsResult, what: &str) -> bool {
    res.warnings.iter().any(|w| w.contains(what))
}

#[test]
fn friction_angles_from_zero_to_sixty_degrees() {
    for phi in [0.0, 10.0, 30.0, 42.2, 45.0, 60.0] {
        let case = Case { phi, ..Case::new() };
        let kin = case.kinematics();
        match outcome(&case, &kin) {
            Ok(res) => {
                assert!(
                    phi != 42.2 || warned(&res, "near-singular"),
                    "{:?}",
                    res.warnings
                );
                if phi > 42.3 {
                    assert!(warned(&res, "k = ") && warned(&res, "> √2"));
                    assert!(res.tensile_nodes > 0 && warned(&res, "tensile principal stress"));
                } else {
                    assert_eq!(res.tensile_nodes, 0, "phi {phi}");
                }
            }
            // Only the singular angle may refuse, and it must say why.
            Err(msg) => assert!(phi == 42.2 && msg.contains("42.2"), "phi {phi}: {msg}"),
        }
    }
}

#[test]
fn yield_thresholds_from_one_to_twenty_percent() {
    let mut flowing = Vec::new();
    for beta in [0.01, 0.2] {
        let case = Case {
            beta,
            ..Case::new()
        };
        let kin = case.kinematics();
        let res = outcome(&case, &kin).unwrap();
        assert!((res.dnorm_c - beta * res.dnorm_max).abs() < 1e-15);
        flowing.push(res.flowing.iter().filter(|&&f| f).count());
    }
    assert!(
        flowing[0] > flowing[1],
        "a smaller β yields more: {flowing:?}"
    );
}

#[test]
fn coarse_and_fine_grids() {
    for h in [0.25, 2.0] {
        let case = Case { h, ..Case::new() };
        let kin = case.kinematics();
        let res = outcome(&case, &kin).unwrap();
        assert!(
            res.force.per_width.fx < 0.0,
            "h {h}: {:?}",
            res.force.per_width
        );
        assert!(res.integrated.iter().any(|&i| i), "h {h}");
    }
}

#[test]
fn an_entirely_masked_row_is_bridged_and_named() {
    let case = Case::new();
    let full = case.run(&case.kinematics()).unwrap();
    let mut kin = case.kinematics();
    let g = kin.grid;
    let iy = g.row_of(3.0).unwrap();
    for ix in 0..g.nx {
        kin.valid[g.index(ix, iy)] = false;
    }
    let res = outcome(&case, &kin).unwrap();
    assert!(
        res.warnings
            .iter()
            .any(|w| w.contains("entirely masked") && w.contains("Y = 3")),
        "{:?}",
        res.warnings
    );
    assert!(res.yield_boundary[iy].is_none());
    let (a, b) = (res.force.per_width.fx, full.force.per_width.fx);
    assert!(rel(a, b) < 0.1, "bridged {a} vs full {b}");
}

#[test]
fn a_row_whose_first_node_is_far_from_the_face_is_named() {
    let case = Case::new();
    let mut kin = case.kinematics();
    let g = kin.grid;
    let iy = g.row_of(2.0).unwrap();
    for ix in 0..g.nx {
        if g.x(ix) < 0.0 {
            kin.valid[g.index(ix, iy)] = false;
        }
    }
    let res = outcome(&case, &kin).unwrap();
    assert!(
        res.warnings
            .iter()
            .any(|w| w.contains("within 2h") && w.contains("Y = 2 (first node X = 0")),
        "{:?}",
        res.warnings
    );
}

#[test]
fn an_all_zero_field_is_lithostatic_with_a_warning() {
    let alpha = 50.0;
    let g = grid(0.5, alpha, 10.0, 24.0);
    let kin = kinematics(g, alpha, |_, _| Point {
        v: [0.0; 2],
        l: [[0.0; 2]; 2],
        a: [0.0; 2],
    });
    let res = run_flat(&kin, &scene(alpha, 30.0, 0.05, Some(1.0)), 10.0).unwrap();
    assert_eq!(res.dnorm_max, 0.0);
    assert!(warned(&res, "no flow"));
    assert_force(&res, lithostatic_force(1.0, 1.0, 10.0, alpha), 1e-6);
}

#[test]
fn a_rigid_translation_with_round_off_strain_rates_is_not_flow() {
    let alpha = 50.0;
    let g = grid(0.5, alpha, 10.0, 24.0);
    // Differences of a smoothed constant 20 leave |D| of order 1e-14: noise, not flow.
    let kin = kinematics(g, alpha, |x, y| Point {
        v: [-20.0, 0.0],
        l: [
            [3e-15 * (7.0 * x).sin(), 2e-15 * (3.0 * y).cos()],
            [1e-15, -1e-15],
        ],
        a: [0.0; 2],
    });
    let res = run_flat(&kin, &scene(alpha, 30.0, 0.05, Some(1.0)), 10.0).unwrap();
    assert!(res.dnorm_max > 0.0 && warned(&res, "no flow"));
    assert!(res.flowing.iter().all(|&f| !f));
    assert_force(&res, lithostatic_force(1.0, 1.0, 10.0, alpha), 1e-6);
}

#[test]
fn slow_and_fast_ploughs() {
    for vc in [0.1, 20.0] {
        let case = Case { vc, ..Case::new() };
        let kin = case.kinematics();
        let res = outcome(&case, &kin).unwrap();
        eprintln!("vc {vc}: {:?} {:?}", res.force.per_width, res.warnings);
        // The inertial term ρa of (5.6) scales as v_c²: at v_c = 20 the synthetic flow's
        // unbalanced acceleration makes p tensile somewhere, which must be said.
        if vc > 10.0 {
            assert!(warned(&res, "p < 0"), "{:?}", res.warnings);
        } else {
            assert!(res.force.per_width.fx < 0.0 && res.force.per_width.f_n < 0.0);
        }
    }
}

fn simple_shear(rate: f64) -> impl Fn(f64, f64) -> Point {
    move |_, y| Point {
        v: [-5.0 + rate * y, 0.0],
        l: [[0.0, rate], [0.0, 0.0]],
        a: [0.0; 2],
    }
}

#[test]
fn surcharge_rows_are_lithostatic_and_grains_above_the_blade_are_reported() {
    let alpha = 50.0;
    let g = tall_grid(0.5, alpha, -3.0, 16.0, 40.0);
    let kin = kinematics(g, alpha, simple_shear(0.5));
    let heap = |x: f64| 8.0 + 3.0 * (-(x / 4.0).powi(2)).exp();
    let (sf, count) = bed(&g, 0.8, -2.5, heap);
    let s = scene(alpha, 25.0, 0.05, Some(1.0));
    let run = |blade_top| {
        solve(&KineticsInput {
            kin: &kin,
            surface: SurfaceInput::Measured(SolidFraction {
                solid_fraction: &sf,
                count: &count,
                full_column_x: 40.0,
            }),
            scene: &s,
            blade_top,
            density_override: None,
            dem_pressure: None,
        })
        .unwrap()
    };
    let res = run(Some(14.0));
    assert!((res.surface.h_bed - 8.0).abs() < 1e-6);
    // The heap meets the face line X = −Y cot α where heap(X_p(Y)) = Y.
    let face = Face::new(alpha);
    let (mut lo, mut hi) = (8.0, 11.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if heap(face.x_p(mid)) > mid {
            lo = mid
        } else {
            hi = mid
        }
    }
    // Past the last column holding grains ahead of the face the surface is continued flat,
    // which here costs 0.14 h.
    assert!(
        (res.force.y_top - lo).abs() < 0.2 * g.h,
        "Y_top {} vs {lo}",
        res.force.y_top
    );
    assert!(!warned(&res, "blade"), "{:?}", res.warnings);
    for iy in 0..g.ny {
        let y = g.y(iy);
        let row_integrated = (0..g.nx).any(|ix| res.integrated[g.index(ix, iy)]);
        assert_eq!(row_integrated, (0.0..=8.0).contains(&y), "row Y = {y}");
    }
    // Surcharge rows keep p = ρg(Y_s − Y) in their column.
    let (ix, iy) = (g.column_of(1.0).unwrap(), g.row_of(9.0).unwrap());
    let ys = res.surface.at(ix).unwrap();
    assert!((res.pressure[g.index(ix, iy)] - (ys - 9.0)).abs() < 1e-12);
    // The heap presses harder than a flat bed; a lower blade cuts the integral and says so.
    assert!(res.force.per_width.fx < lithostatic_force(1.0, 1.0, 8.0, alpha)[0]);
    let low = run(Some(7.5));
    assert!(
        warned(&low, "grains stand above the blade's top"),
        "{:?}",
        low.warnings
    );
    assert_eq!(low.force.y_top, 7.5);
    assert!(low.force.per_width.fx > res.force.per_width.fx);
}

#[test]
fn the_singular_angle_on_simple_shear_gives_a_finite_answer_with_a_warning() {
    let alpha = 50.0;
    let kin = kinematics(grid(0.5, alpha, 10.0, 20.0), alpha, simple_shear(0.5));
    let res = run_flat(&kin, &scene(alpha, 42.2, 0.05, Some(1.0)), 10.0).unwrap();
    assert_finite(&res, &kin);
    let w = res
        .warnings
        .iter()
        .find(|w| w.contains("near-singular"))
        .expect("a near-singular warning");
    assert!(w.contains("row Y = ") && w.contains("X = "), "{w}");
    // A = k²/2 − 1 of simple shear, at every integrated node.
    let k = k_of_phi(42.2);
    for (a, i) in res.ode_a.iter().zip(&res.integrated) {
        if *i {
            assert!((a - (k * k / 2.0 - 1.0)).abs() < 1e-12);
        }
    }
}

#[test]
fn a_sign_change_of_a_within_a_run_is_located() {
    let alpha = 50.0;
    // Shear with a dilatation rate changing sign along X: A = k²D̂xy² − (1 − kD̂xx)², which
    // crosses zero near X = 0 for k just below √2.
    let kin = kinematics(grid(0.5, alpha, 6.0, 12.0), alpha, |x, _| {
        let e = 0.05 * (x - 0.2).tanh();
        Point {
            v: [-5.0, 0.0],
            l: [[e, 0.5], [0.5, e]],
            a: [0.0; 2],
        }
    });
    let res = run_flat(&kin, &scene(alpha, 42.0, 0.05, Some(1.0)), 6.0);
    let res = res.unwrap();
    let w = res
        .warnings
        .iter()
        .find(|w| w.contains("changes sign"))
        .unwrap_or_else(|| panic!("{:?}", res.warnings));
    assert!(w.contains("between X = 0 and 0.5"), "{w}");
    assert_finite(&res, &kin);
}

#[test]
fn bad_input_is_a_typed_error_that_says_where() {
    let alpha = 50.0;
    let mut kin = kinematics(grid(0.5, alpha, 6.0, 12.0), alpha, simple_shear(0.5));
    let s = scene(alpha, 25.0, 0.05, Some(1.0));
    let g = kin.grid;
    let k = g.index(g.column_of(2.0).unwrap(), g.row_of(1.5).unwrap());
    kin.ax[k] = f64::NAN;
    let err = run_flat(&kin, &s, 6.0).unwrap_err().to_string();
    assert!(err.contains("`ax`") && err.contains("X 2, Y 1.5"), "{err}");
    kin.ax.pop();
    let err = run_flat(&kin, &s, 6.0).unwrap_err();
    assert!(
        matches!(err, KineticsError::GridMismatch { field: "ax", .. }),
        "{err}"
    );
}

#[test]
fn forces_json_has_the_design_keys_and_refuses_non_finite_numbers() {
    let alpha = 50.0;
    let kin = kinematics(grid(0.5, alpha, 6.0, 12.0), alpha, translation(1.0));
    let s = scene(alpha, 25.0, 0.05, Some(1.0));
    let res = run_flat(&kin, &s, 6.0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("forces.json");
    let dem = espm::kinetics::force::DemForce {
        fx: -20.0,
        fy: -10.0,
        fx_stderr: 0.5,
        fy_stderr: 0.4,
        frames: 12,
        front: None,
        back: None,
        front_above_tip: None,
    };
    report(&res, &s, Some(dem)).write(&path).unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    for key in ["fx", "fy", "fn", "ft"] {
        assert!(v["espm"][key].is_f64(), "espm.{key}");
    }
    assert!((v["espm"]["fx"].as_f64().unwrap() - res.force.per_width.fx).abs() < 1e-12);
    assert!((v["espm_total"]["fx"].as_f64().unwrap() - 2.5 * res.force.per_width.fx).abs() < 1e-9);
    assert_eq!(v["dem"]["fx"], -20.0);
    assert_eq!(v["settings"]["spar"], 0.6);
    assert_eq!(v["settings"]["rho_source"], "espm.density");
    assert_eq!(v["settings"]["method"], "paper");
    assert_eq!(v["provenance"]["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(v["provenance"]["input"], "in.csv");
    assert!(
        v["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("no flow"))
    );
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["forces.json"], "no temporary file is left");
    let mut bad = report(&res, &s, None);
    bad.espm.fy = f64::INFINITY;
    let err = bad
        .write(&dir.path().join("bad.json"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("espm.fy"), "{err}");
    assert!(!dir.path().join("bad.json").exists());
}

/// The `forces.json` report of one window's kinetics.
fn report(res: &KineticsResult, scene: &Scene, dem: Option<DemForce>) -> ForcesReport {
    let provenance = Provenance::new(std::path::Path::new("in.csv"), None, 0);
    ForcesReport::of_window(res, scene, dem, provenance)
}

/// The last node (X_b) of each row's integrated run of two nodes or more, and whether a run of
/// one node exists.
fn run_ends(res: &KineticsResult) -> (Vec<usize>, bool) {
    let g = res.grid;
    let mut ends = Vec::new();
    let mut single = false;
    for iy in 0..g.ny {
        let nodes: Vec<usize> = (0..g.nx)
            .map(|ix| g.index(ix, iy))
            .filter(|&k| res.integrated[k])
            .collect();
        match nodes.len() {
            0 => {}
            1 => single = true,
            _ => ends.push(*nodes.last().unwrap()),
        }
    }
    (ends, single)
}

/// `overburden-boundary` starts each run where the flowing σ_yy (5.1) carries the overburden,
/// p (1 − k D̂_yy) = ρg(H − Y); `paper` starts it lithostatic.
#[test]
fn the_overburden_boundary_carries_the_column_above_x_b() {
    let case = Case::new();
    let kin = case.kinematics();
    let paper = case.run(&kin).unwrap();
    let mut s = scene(case.alpha, case.phi, case.beta, Some(1.0));
    s.espm.options = vec![MethodOption::OverburdenBoundary];
    let res = run_flat(&kin, &s, 10.0).unwrap();
    let (ends, _) = run_ends(&res);
    assert!(ends.len() >= 5, "{} runs of two nodes or more", ends.len());
    let g = res.grid;
    let mut moved = 0;
    for &k in &ends {
        let (_, iy) = g.coords(k);
        let litho = 10.0 - g.y(iy);
        let dyy = kin.dyy[k] / kin.dnorm[k];
        let near = |a: f64| (a - litho).abs() <= 1e-12 * litho.max(1.0);
        assert!(
            near(paper.pressure[k]),
            "paper: p(X_b) = {}",
            paper.pressure[k]
        );
        assert!(
            near(res.pressure[k] * (1.0 - res.k * dyy)),
            "Y = {}",
            g.y(iy)
        );
        moved += usize::from((res.pressure[k] - litho).abs() > 0.01 * litho);
    }
    assert!(moved >= 5, "{moved} runs start off lithostatic");
    assert!(res.force.per_width.f_n != paper.force.per_width.f_n);
}

/// `passive-boundary` starts every run, a run of one node (the face's) included, at the
/// rheology's passive limit, p (1 − k/√2) = ρg(H − Y), whatever D̂ is there; it takes
/// precedence over `overburden-boundary`.
#[test]
fn the_passive_boundary_starts_every_run_at_the_rankine_limit() {
    let case = Case::new();
    let kin = case.kinematics();
    let mut s = scene(case.alpha, case.phi, case.beta, Some(1.0));
    s.espm.options = vec![
        MethodOption::OverburdenBoundary,
        MethodOption::PassiveBoundary,
    ];
    let res = run_flat(&kin, &s, 10.0).unwrap();
    let carry = 1.0 - res.k / std::f64::consts::SQRT_2;
    assert!((0.4..0.8).contains(&carry), "1 - k/√2 = {carry}");
    let g = res.grid;
    let mut starts = 0;
    for iy in 0..g.ny {
        let Some(k) = (0..g.nx)
            .map(|ix| g.index(ix, iy))
            .rfind(|&k| res.integrated[k])
        else {
            continue;
        };
        let litho = 10.0 - g.y(iy);
        assert!(
            (res.pressure[k] * carry - litho).abs() <= 1e-12 * litho.max(1.0),
            "Y = {}: p(X_b) = {}, lithostatic {litho}",
            g.y(iy),
            res.pressure[k]
        );
        starts += 1;
    }
    let (ends, _) = run_ends(&res);
    assert!(ends.len() >= 5 && starts >= ends.len(), "{starts} starts");
    s.espm.options = vec![MethodOption::OverburdenBoundary];
    let overburden = run_flat(&kin, &s, 10.0).unwrap();
    assert!(
        ends.iter()
            .any(|&k| rel(overburden.pressure[k], res.pressure[k]) > 0.01)
    );
}

/// `dem-boundary` starts each run of two nodes or more at the DEM's continuum pressure, the
/// solid fraction times the grains' mean p_i (5.7); a run of one node (the face's) keeps
/// lithostatic; without the DEM's pressure the option is refused.
#[test]
fn the_dem_boundary_takes_the_dem_pressure_at_x_b() {
    let case = Case::new();
    let kin = case.kinematics();
    let mut s = scene(case.alpha, case.phi, case.beta, Some(1.0));
    s.espm.options = vec![MethodOption::DemBoundary];
    let n = kin.grid.len();
    let (grain_mean, solid_fraction) = (vec![30.0; n], vec![0.8; n]);
    let input = |dem_pressure| KineticsInput {
        kin: &kin,
        surface: SurfaceInput::Flat { height: 10.0 },
        scene: &s,
        blade_top: Some(10.0),
        density_override: None,
        dem_pressure,
    };
    let res = solve(&input(Some(DemPressure {
        grain_mean: &grain_mean,
        solid_fraction: &solid_fraction,
    })))
    .unwrap();
    assert_eq!(res.dem_pressure.as_deref(), Some(&vec![24.0; n][..]));
    let (ends, _) = run_ends(&res);
    assert!(ends.len() >= 5);
    for &k in &ends {
        assert_eq!(res.pressure[k], 24.0, "p(X_b) at node {k}");
    }
    let g = res.grid;
    for iy in 0..g.ny {
        let nodes: Vec<usize> = (0..g.nx)
            .map(|ix| g.index(ix, iy))
            .filter(|&k| res.integrated[k])
            .collect();
        if let [k] = nodes[..] {
            assert!(rel(res.pressure[k], 10.0 - g.y(iy)) < 1e-12, "one-node run");
        }
    }
    assert!(matches!(
        solve(&input(None)),
        Err(KineticsError::NoDemPressure)
    ));
}

/// Past φ ≈ 42° (k > √2) the overburden start would need 1 − k D̂_yy → 0 at some X_b: those
/// rows start lithostatic, and the warning names them (with `lsq-pressure`, which stays
/// finite there).
#[test]
fn the_overburden_boundary_falls_back_to_lithostatic_where_k_dyy_nears_one() {
    let case = Case {
        phi: 55.0,
        ..Case::new()
    };
    let kin = case.kinematics();
    let mut s = scene(case.alpha, case.phi, case.beta, Some(1.0));
    s.espm.options = vec![MethodOption::OverburdenBoundary, MethodOption::LsqPressure];
    let res = run_flat(&kin, &s, 10.0).unwrap();
    let (ends, _) = run_ends(&res);
    let g = res.grid;
    let mut fell_back = 0;
    for &k in &ends {
        let (_, iy) = g.coords(k);
        let litho = 10.0 - g.y(iy);
        let carry = 1.0 - res.k * kin.dyy[k] / kin.dnorm[k];
        let expected = if carry < 0.1 { litho } else { litho / carry };
        fell_back += usize::from(carry < 0.1 && litho > 0.0);
        assert!((res.pressure[k] - expected).abs() <= 1e-9 * expected.max(1.0));
    }
    assert!(fell_back > 0, "no X_b with 1 - k D̂_yy < 0.1 at φ = 55°");
    assert!(warned(&res, "overburden-boundary"), "{:?}", res.warnings);
}

/// `inertial-boundary` raises each run's p(X_b) by ρ ∫_{X_b}^{X_e} a_x dX, the momentum the bed
/// ahead gives up (X_e the row's last bed node, here the grid's edge, which is warned of). The
/// corner flow with a_x = A e^{−X/L} in place of its own: the integral is ρ A L (e^{−X_b/L} −
/// e^{−X_e/L}), met by the trapezoidal rule at second order in h.
#[test]
fn the_inertial_boundary_adds_the_bed_s_momentum_flux_at_second_order() {
    let (amp, len, rho) = (3.0, 5.0, 1.0);
    let error = |h: f64| -> f64 {
        let case = Case { h, ..Case::new() };
        let g = grid(h, case.alpha, 10.0, 24.0);
        let corner = plough_flow(case.alpha, case.vc);
        let kin = kinematics(g, case.alpha, |x, y| Point {
            a: [amp * (-x / len).exp(), corner(x, y).a[1]],
            ..corner(x, y)
        });
        let paper = case.run(&kin).unwrap();
        let mut s = scene(case.alpha, case.phi, case.beta, Some(rho));
        s.espm.options = vec![MethodOption::InertialBoundary];
        let res = run_flat(&kin, &s, 10.0).unwrap();
        assert!(warned(&res, "grid's edge"), "{:?}", res.warnings);
        let (ends, _) = run_ends(&res);
        assert!(ends.len() >= 5, "{} runs of two nodes or more", ends.len());
        let x_e = g.x(g.nx - 1);
        ends.iter()
            .map(|&k| {
                let x_b = g.x(g.coords(k).0);
                let flux = rho * amp * len * ((-x_b / len).exp() - (-x_e / len).exp());
                rel(res.pressure[k] - paper.pressure[k], flux)
            })
            .fold(0.0, f64::max)
    };
    let (coarse, fine) = (error(0.5), error(0.25));
    eprintln!("inertial boundary: relative error {coarse:.3e} at h = 0.5, {fine:.3e} at 0.25");
    assert!(coarse < 2e-3, "{coarse}");
    assert!(fine < coarse / 3.0, "{fine} vs {coarse}: not second order");
}
