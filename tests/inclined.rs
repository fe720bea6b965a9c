//! The inclined-plane check of the paper's Appendix B on a real built-in DEM run: a small
//! steady flow (θ = 22°, x periodic over 10 large diameters, about 10 diameters thick, a rough
//! base), binned in the lab frame, ESPM's P(z) and τ(z) against (B 1).

use espm::cli::inclined::check_dumps;
use espm::dem::{RunOptions, run_incline};
use espm::dump::DumpSeries;
use espm::inclined::agreement;
use espm::scene::Scene;

/// The embedded scene made small and soft (k_n = 5e4, so that Δt = 5e-4 resolves contacts).
fn small_incline() -> Scene {
    let text = espm::dem::incline::INCLINE_SCENE
        .replace("dt = 2.0e-4", "dt = 5.0e-4")
        .replace("kn = 2.0e5", "kn = 5.0e4")
        .replace("kt = 5.714285714285714e4", "kt = 1.4285714285714286e4")
        .replace("bed_length = 20.0", "bed_length = 10.0")
        .replace("bed_height = 20.0", "bed_height = 10.0")
        .replace("settle_time = 60.0", "settle_time = 40.0")
        .replace("sample_time = 20.0", "sample_time = 10.0")
        .replace("dump_every = 250", "dump_every = 100");
    let scene = Scene::parse(&text, "small incline").unwrap();
    assert_eq!(scene.dem.bed_length, 10.0);
    assert_eq!(scene.grains.kn, 5.0e4);
    scene
}

#[test]
fn espm_recovers_the_lithostatic_stresses_of_a_steady_inclined_flow() {
    let scene = small_incline();
    let dir = tempfile::tempdir().unwrap();
    let dumps = dir.path().join("dumps");
    let report = run_incline(&scene, &dumps, &RunOptions::default()).unwrap();
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert!(report.steadiness.steady, "{:?}", report.steadiness);
    // a flowing layer, not a heap at rest
    assert!(report.steadiness.kinetic > 0.1, "{:?}", report.steadiness);
    assert_eq!(report.frames, 201);

    // the dumps are periodic in x and wrapped into [0, l)
    let src = DumpSeries::open(&dumps, None, Default::default()).unwrap();
    let mut last = espm::dump::Frame::default();
    src.read(src.len() - 1, &mut last).unwrap();
    assert!(last.sim_box.periodic(0) && !last.sim_box.periodic(1));
    assert!(last.pos[0].iter().all(|x| (0.0..10.0).contains(x)));

    let st = check_dumps(&dumps, &scene).unwrap();
    let a = agreement(&st, 22.0);
    eprintln!(
        "h = {:.2}, φ_b = {:.3}, ρ = {:.3}\n{a}",
        st.h, st.phi_b, st.rho
    );
    assert!(st.h > 7.0 && st.h < 12.0, "h = {}", st.h);
    assert!(st.phi_b > 0.7 && st.phi_b < 0.86, "φ_b = {}", st.phi_b);
    assert!(a.rows >= 12, "{a:?}");
    assert!(a.normal_error < 0.10, "{a}");
    assert!(a.shear_error < 0.10, "{a}");
    assert!(a.ratio_error < 0.05, "{a}");
    // the flow is sheared: faster at the top than near the base
    let u_at = |z: f64| {
        let k = st.z.iter().position(|v| *v >= z).unwrap();
        st.u[k]
    };
    assert!(u_at(0.8 * st.h) > 1.5 * u_at(0.2 * st.h), "u {:?}", st.u);
}
