//! `--plots --sensitivity` on the LIGGGHTS fixture: the maps and the tornado are written, with
//! what a referee checks first (the plot modules' own tests check the geometry: 1:1 aspect,
//! the contour on |D| = |D|_c, the colour range, the mask colour, legends outside the data).

mod util;
use util::{espm_post, repo, text};

#[test]
fn the_maps_and_the_tornado_say_what_they_show() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let fixture = repo("fixtures/liggghts/plough_small");
    let o = espm_post(&[
        fixture.to_str().unwrap(),
        "--plots",
        "--sensitivity",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let svg = |name: &str| std::fs::read_to_string(out.join(name)).unwrap();
    // the pressure is a stress, not a force per unit width, and masked above the surface
    let p = svg("plots/pressure.svg");
    assert!(
        p.contains("p, a stress (LJ stress units)"),
        "pressure label"
    );
    assert!(!p.contains("per unit width"));
    assert!(p.contains("the bed below the free surface"));
    // the yield boundary is the contour at the kinetics' threshold, in the legend
    let d = svg("plots/Dnorm.svg");
    assert!(d.contains("yield boundary |D| = |D|_c = β|D|_max, β = 0.05"));
    // the tornado: one panel per force component, each knob's settings labelled
    let t = svg("sensitivity_tornado.svg");
    for label in [
        "F_x",
        "F_y",
        "change of F_x",
        "change of F_y",
        "0.02: ",
        "0.1: ",
        "0.5: ",
        "0.7: ",
        "0.25: ",
    ] {
        assert!(t.contains(label), "tornado lacks {label:?}");
    }
    // issue 15's robustness knobs are among the moves, and none repeats the base (spar 0.6)
    let forces: serde_json::Value = serde_json::from_str(&svg("forces.json")).unwrap();
    let moves: Vec<String> = forces["sensitivity"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| {
            format!(
                "{} {}",
                v["knob"].as_str().unwrap(),
                v["setting"].as_str().unwrap()
            )
        })
        .collect();
    for m in ["beta 0.1", "spar 0.5", "spar 0.7", "grid 0.25", "grid 1.0"] {
        assert!(moves.iter().any(|x| x == m), "{m} not in {moves:?}");
    }
    assert!(!moves.iter().any(|x| x == "spar 0.6"), "{moves:?}");
}
