//! The plough plate as an ASCII STL, for the mesh model (`fix mesh/surface`).
//!
//! A flat rectangle from the tip (x = `tip_x0`, vertical 0: the deck shifts it to the tip's
//! height with `move`) back along t̂ = (−cos α, sin α) for `blade_length`, spanning the
//! out-of-plane extent of the box (z ∈ [−0.5, 0.5] in true 2D, y ∈ [0, width] in a slab). Two
//! triangles, normals toward the grains ahead, n̂ = (sin α, cos α).

use super::{Derived, Layout, num};
use crate::scene::Scene;
use std::fmt::Write;

/// The STL text of the plate.
pub fn plate(scene: &Scene, layout: &Layout, derived: &Derived) -> String {
    let a = scene.plough.angle_deg.to_radians();
    let (x0, x1) = (layout.tip_x0, layout.tip_x0 - layout.blade_length * a.cos());
    let v1 = layout.blade_length * a.sin();
    let (w0, w1) = if derived.slab {
        (0.0, scene.plough.width)
    } else {
        (-0.5, 0.5)
    };
    // (x, in-plane vertical, out-of-plane) → (x, y, z) of the box.
    let point = |x: f64, v: f64, w: f64| {
        if derived.slab { [x, w, v] } else { [x, v, w] }
    };
    let normal = point(a.sin(), a.cos(), 0.0);
    let corners = [
        point(x0, 0.0, w0),
        point(x0, 0.0, w1),
        point(x1, v1, w1),
        point(x1, v1, w0),
    ];
    let mut out = String::from("solid plough\n");
    for tri in [[0, 1, 2], [0, 2, 3]] {
        let ordered = orient(tri.map(|i| corners[i]), normal);
        let _ = writeln!(out, "  facet normal {}\n    outer loop", vec3(normal));
        for p in ordered {
            let _ = writeln!(out, "      vertex {}", vec3(p));
        }
        let _ = writeln!(out, "    endloop\n  endfacet");
    }
    out.push_str("endsolid plough\n");
    out
}

/// Orders a triangle's vertices counter-clockwise about `normal` (the STL convention).
fn orient(t: [[f64; 3]; 3], normal: [f64; 3]) -> [[f64; 3]; 3] {
    let e1 = sub(t[1], t[0]);
    let e2 = sub(t[2], t[0]);
    let c = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ];
    if c[0] * normal[0] + c[1] * normal[1] + c[2] * normal[2] >= 0.0 {
        t
    } else {
        [t[0], t[2], t[1]]
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn vec3(p: [f64; 3]) -> String {
    format!("{} {} {}", num(p[0]), num(p[1]), num(p[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plate_lies_on_the_face_with_outward_normals() {
        let mut s = Scene::default();
        s.plough.depth = 3.0;
        let l = Layout::for_scene(&s).unwrap();
        let d = Derived::of(&s, &l);
        let text = plate(&s, &l, &d);
        let a = 50f64.to_radians();
        let n = [a.sin(), a.cos()];
        let verts: Vec<[f64; 3]> = text
            .lines()
            .filter_map(|line| line.trim().strip_prefix("vertex "))
            .map(|v| {
                let p: Vec<f64> = v.split(' ').map(|x| x.parse().unwrap()).collect();
                [p[0], p[1], p[2]]
            })
            .collect();
        assert_eq!(verts.len(), 6);
        for p in &verts {
            // On the face line through the tip: n̂·(r − r_tip) = 0.
            let along = n[0] * (p[0] - l.tip_x0) + n[1] * p[1];
            assert!(along.abs() < 1e-9, "{p:?}");
        }
        for tri in verts.chunks(3) {
            let e1 = sub(tri[1], tri[0]);
            let e2 = sub(tri[2], tri[0]);
            let cz = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2]];
            assert!(cz[0] * n[0] + cz[1] * n[1] > 0.0);
        }
    }
}
