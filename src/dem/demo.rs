//! The embedded demo scene (`demo_scene.toml`): the paper's Table 1 parameters (d = 0.67 /
//! 0.47, μ = 0.3, e_n = 0.5, k_n = k_t = 1e6, α = 50°, H = 10, v_c = 10, Δt = 1e-4) in a
//! container of length 100 instead of 200, ploughed over 40 units.

use crate::scene::Scene;

/// The demo scene's TOML text.
pub const DEMO_SCENE: &str = include_str!("demo_scene.toml");

/// The demo scene.
pub fn demo_scene() -> Scene {
    Scene::parse(DEMO_SCENE, "demo_scene.toml").expect("the embedded demo scene is valid")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_demo_scene_parses_and_fits_its_container() {
        let s = demo_scene();
        assert_eq!(s.dem.bed_length, 100.0);
        assert_eq!(s.grains.diameters, vec![0.67, 0.47]);
        let blade = crate::dem::plough::blade(&s, s.dem.bed_height).unwrap();
        assert!(blade.tip[0] + s.dem.travel < s.dem.bed_length - 30.0);
        // dump interval: v_c Δt_dump below the small diameter
        assert!(s.plough.speed * s.dt * s.dem.dump_every as f64 <= 0.47);
        assert!(crate::dem::run::check_scene(&s).is_empty());
    }
}
