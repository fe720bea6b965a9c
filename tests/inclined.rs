//! The inclined-plane check of the paper's Appendix B on real built-in DEM runs of the small
//! incline (`dem::small_incline_scene`: x periodic over 10 large diameters, about 10 thick, a
//! rough base): ESPM's P(z) and τ(z) against the DEM's own layered stresses, with φ fixed
//! independently of θ, and the DEM's stresses of a layer at rest against its weight.

use espm::dem::{RunOptions, run_incline, small_incline_scene};
use espm::dump::DumpSeries;
use espm::inclined::bulk;
use espm::inclined::check::{dump_profile, espm_stresses, run_theta};
use espm::inclined::compare::compare;
use espm::inclined::layers::LayerAccumulator;

/// One flowing run at θ = 22°, ESPM applied with three values of φ: φ = θ + 10° (32°) must be
/// reported as a mismatch in τ; the φ whose k/√2 is tan θ (18.26°) must agree; P must agree
/// whatever φ. The DEM's own stresses must carry the layer's weight (P = W cos θ, τ = W sin θ).
#[test]
fn espm_against_the_dem_s_stresses_on_a_steady_inclined_flow() {
    let mut scene = small_incline_scene();
    scene.espm.phi_deg = 32.0;
    let dir = tempfile::tempdir().unwrap();
    let r = run_theta(&scene, 22.0, dir.path(), &RunOptions::default()).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    assert!(r.steadiness.steady, "{:?}", r.steadiness);
    assert!(r.steadiness.kinetic > 0.1, "{:?}", r.steadiness);
    assert_eq!(r.frames, 201);
    assert_eq!(r.dem.probes, 2001);

    // the dumps are periodic in x and wrapped into [0, l)
    let dumps = dir.path().join("dumps");
    let src = DumpSeries::open(&dumps, None, Default::default()).unwrap();
    let mut last = espm::dump::Frame::default();
    src.read(src.len() - 1, &mut last).unwrap();
    assert!(last.sim_box.periodic(0) && !last.sim_box.periodic(1));
    assert!(last.pos[0].iter().all(|x| (0.0..10.0).contains(x)));

    let wrong = &r.comparison;
    let b = &wrong.bulk;
    eprintln!("h = {:.2}, φ_b = {:.3}\n{wrong}", r.espm.h, r.espm.phi_b);
    assert!(r.espm.h > 7.0 && r.espm.h < 12.0, "h = {}", r.espm.h);
    assert!(
        r.espm.phi_b > 0.7 && r.espm.phi_b < 0.86,
        "{}",
        r.espm.phi_b
    );
    assert!(b.rows >= 12, "{b:?}");
    // the DEM: its own momentum balance, and τ/P = tan θ, to the noise of 142 grains over 10
    // time units (the period's halves differ by up to 18% in P on the bulk's rows; measured
    // there: 4.1% and 2.3% rms, τ/P 5% below tan θ)
    assert!(b.balance_normal < 0.06 && b.balance_shear < 0.06, "{b:?}");
    assert!((b.dem_ratio / b.tan_theta - 1.0).abs() < 0.08, "{b:?}");
    // φ = θ + 10°: τ/P = k/√2 = 0.743 against tan 22° = 0.404, reported as a mismatch
    assert!(!wrong.agrees(), "{wrong}");
    assert!(b.shear_rms > 0.5, "{wrong}");
    assert!(b.normal_rms < 0.10, "{wrong}");

    let mut matched = scene.clone();
    matched.dem.incline_deg = 22.0;
    matched.espm.phi_deg = 18.2612;
    let espm = espm_stresses(&dumps, &matched).unwrap();
    let right = compare(&espm, &r.dem, 22.0).unwrap();
    eprintln!("{right}");
    assert!(right.agrees(), "{right}");
    // the flow is sheared: faster at the top than near the base
    let u_at = |z: f64| {
        let k = espm.z.iter().position(|v| *v >= z).unwrap();
        espm.u[k]
    };
    assert!(
        u_at(0.8 * espm.h) > 1.5 * u_at(0.2 * espm.h),
        "u {:?}",
        espm.u
    );
}

/// A layer at rest on a 5° slope (μ = 0.5 holds it): the DEM's P(z) from the contacts is
/// ρ_p φ_b g cos θ (h − z) and τ(z) is ρ_p φ_b g sin θ (h − z), φ_b and h from the dumps'
/// solid-fraction profile, each within 5% of its value at the base over 0.1 h ≤ z ≤ 0.9 h.
#[test]
fn the_dem_s_stresses_of_a_layer_at_rest_are_hydrostatic() {
    let mut scene = small_incline_scene();
    scene.dem.incline_deg = 5.0;
    scene.dem.settle_time = 10.0;
    scene.dem.sample_time = 2.0;
    let dir = tempfile::tempdir().unwrap();
    let mut acc = LayerAccumulator::new(scene.dem.bed_length, scene.espm.grid);
    let report = run_incline(&scene, dir.path(), &RunOptions::default(), |s| acc.add(s)).unwrap();
    assert!(report.steadiness.kinetic < 1e-3, "{:?}", report.steadiness);
    let dem = acc.finish(scene.gravity);
    let (phi_b, h) = bulk(&dump_profile(dir.path(), &scene).unwrap());
    eprintln!("φ_b = {phi_b:.3}, h = {h:.2}");
    assert!(phi_b > 0.7 && phi_b < 0.9 && h > 7.0 && h < 12.0);
    let theta = 5f64.to_radians();
    let weight = |z: f64| scene.grains.density * phi_b * scene.gravity * (h - z);
    let base = weight(0.0) * theta.cos();
    let mut rows = 0;
    for (j, &z) in dem.z.iter().enumerate() {
        if z < 0.1 * h || z > 0.9 * h {
            continue;
        }
        rows += 1;
        let p = weight(z) * theta.cos();
        assert!(
            (dem.normal[j] - p).abs() < 0.05 * base,
            "z = {z}: P {} against {p} (base {base})",
            dem.normal[j]
        );
        let t = weight(z) * theta.sin();
        assert!(
            (dem.shear[j] - t).abs() < 0.05 * base * theta.tan(),
            "z = {z}: τ {} against {t}",
            dem.shear[j]
        );
        assert!(dem.normal_kinetic[j].abs() < 1e-3 * base);
    }
    assert!(rows >= 12, "{rows}");
}
