//! The direct DEM force on the plough split by side of the blade (docs/METHOD.md §4,
//! comparisons; DESIGN §3 for the face's axes).
//!
//! Inputs: the plough's contact lists (`crate::dump::contacts`: both atoms' positions and ids,
//! the force on atom 1), the ids of the plough's atoms, the scene's plane and the face's
//! normal n̂ = (sin α, cos α) into the grains ahead. Output per timestep: [`Sides`], the force
//! of the grains on the plough from the contacts on each side.
//!
//! A contact is on the front (the face side, the side the plough moves toward) when the
//! grain's centre lies ahead of the blade line through the disc it touches,
//! n̂·(x_grain − x_disc) > 0, and behind the blade otherwise. The discs' centres lie on one
//! line through the tip, so this is the side of that line. A grain below the blade's end
//! touches the tip disc and is classified by the same line extended below the tip: a grain
//! under the tip whose centre is ahead of that extension pushes on the front, one behind it
//! on the back. Contacts between two plough atoms, or between two grains, are left out.
//!
//! Given the tip's height (the centre of the lowest plough atom), the front is also summed
//! over the grains whose centre is at or above it: the part of the face that ESPM's integral
//! over 0 ≤ Y ≤ Y_top covers (docs/METHOD.md §4.9). The grains below it press on the tip's
//! underside, which ESPM does not model.

use crate::dump::contacts::{self, Contact, ContactFrame};
use crate::scene::Plane;
use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

/// The force of the grains on the plough from the contacts on each side of the blade (lab
/// x and vertical components).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sides {
    pub front: [f64; 2],
    pub back: [f64; 2],
    /// The front's contacts with grains at or above the tip's centre, when the tip's height
    /// was given.
    pub front_above_tip: Option<[f64; 2]>,
}

impl Sides {
    /// No force yet; the front's part above the tip kept when `tip_height` is given.
    fn new(tip_height: Option<f64>) -> Sides {
        Sides {
            front_above_tip: tip_height.map(|_| [0.0; 2]),
            ..Sides::default()
        }
    }

    /// Adds `other`'s forces (another rank's piece of the same timestep).
    fn add(&mut self, other: &Sides) {
        let sum = |a: &mut [f64; 2], b: [f64; 2]| {
            a[0] += b[0];
            a[1] += b[1];
        };
        sum(&mut self.front, other.front);
        sum(&mut self.back, other.back);
        if let (Some(a), Some(b)) = (self.front_above_tip.as_mut(), other.front_above_tip) {
            sum(a, b);
        }
    }
}

/// [`Sides`] of one timestep's contacts; `tip_height`, the vertical coordinate of the tip's
/// centre, splits the front by height.
pub fn side_forces(
    contacts: &[Contact],
    plough: &HashSet<u64>,
    plane: Plane,
    normal: [f64; 2],
    tip_height: Option<f64>,
) -> Sides {
    let v = plane.vertical_axis();
    let mut s = Sides::new(tip_height);
    for c in contacts {
        let (first, second) = (plough.contains(&c.id[0]), plough.contains(&c.id[1]));
        if first == second {
            continue;
        }
        let (disc, grain, sign) = match first {
            true => (c.pos[0], c.pos[1], 1.0),
            false => (c.pos[1], c.pos[0], -1.0),
        };
        let add = |a: &mut [f64; 2]| {
            a[0] += sign * c.force[0];
            a[1] += sign * c.force[v];
        };
        let ahead = normal[0] * (grain[0] - disc[0]) + normal[1] * (grain[v] - disc[v]);
        if ahead <= 0.0 {
            add(&mut s.back);
            continue;
        }
        add(&mut s.front);
        if let (Some(above), Some(tip)) = (s.front_above_tip.as_mut(), tip_height)
            && grain[v] >= tip
        {
            add(above);
        }
    }
    s
}

/// The sides of every timestep of the contact lists in `dir` (per-rank pieces of a timestep
/// summed); empty when `dir` holds none.
pub fn read_sides(
    dir: &Path,
    plough: &HashSet<u64>,
    plane: Plane,
    normal: [f64; 2],
) -> Result<BTreeMap<u64, Sides>, contacts::ContactError> {
    Ok(sides_by_step(
        &contacts::read_dir(dir)?,
        plough,
        plane,
        normal,
        &BTreeMap::new(),
    ))
}

/// The sides of every timestep of contact lists already read (as [`contacts::read_dir`]
/// returns them; per-rank pieces of a timestep summed); the front split at the tip's height
/// in the timesteps `tips` names (timestep → the tip centre's vertical coordinate).
pub fn sides_by_step(
    lists: &[(PathBuf, Vec<ContactFrame>)],
    plough: &HashSet<u64>,
    plane: Plane,
    normal: [f64; 2],
    tips: &BTreeMap<u64, f64>,
) -> BTreeMap<u64, Sides> {
    let mut out: BTreeMap<u64, Sides> = BTreeMap::new();
    for (_, frames) in lists {
        for f in frames {
            let tip = tips.get(&f.timestep).copied();
            let s = side_forces(&f.contacts, plough, plane, normal, tip);
            out.entry(f.timestep).or_insert(Sides::new(tip)).add(&s);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contact(disc: [f64; 2], grain: [f64; 2], ids: [u64; 2], f: [f64; 2]) -> Contact {
        let (a, b) = match ids[0] {
            1 => (disc, grain),
            _ => (grain, disc),
        };
        Contact {
            pos: [[a[0], a[1], 0.0], [b[0], b[1], 0.0]],
            id: ids,
            force: [f[0], f[1], 0.0],
        }
    }

    #[test]
    fn contacts_split_by_the_blade_line_through_the_disc() {
        let a = 50f64.to_radians();
        let n = [a.sin(), a.cos()];
        let plough: HashSet<u64> = [1].into();
        let tip = [10.0, 2.0];
        let list = [
            // ahead of the face: force on the disc (atom 1) as written
            contact(tip, [10.3, 2.2], [1, 5], [-2.0, 0.5]),
            // behind the blade, the disc as atom 2: the force on it is the negative
            contact(tip, [9.7, 2.1], [6, 1], [0.25, 1.0]),
            // under the tip, ahead of the line extended below it
            contact(tip, [10.4, 1.7], [1, 7], [0.0, 3.0]),
            // straight under the tip: behind the extension
            contact(tip, [10.0, 1.6], [1, 8], [0.0, 4.0]),
            // grain-grain: left out
            contact([3.0, 3.0], [3.5, 3.0], [9, 10], [100.0, 100.0]),
        ];
        let s = side_forces(&list, &plough, Plane::Xy, n, None);
        assert_eq!(s.front, [-2.0, 3.5]);
        assert_eq!(s.back, [-0.25, 3.0]);
        assert_eq!(s.front_above_tip, None);
        // Split at the tip's centre: the grain under the tip (ahead) is the front's only part
        // below it.
        let split = side_forces(&list, &plough, Plane::Xy, n, Some(tip[1]));
        assert_eq!(split.front_above_tip, Some([-2.0, 0.5]));
        assert_eq!((split.front, split.back), (s.front, s.back));
    }

    #[test]
    fn a_slab_takes_z_as_vertical() {
        let plough: HashSet<u64> = [1].into();
        let c = Contact {
            pos: [[0.0, 0.4, 0.0], [0.2, -0.3, 0.1]],
            id: [1, 2],
            force: [-1.0, 9.0, 2.0],
        };
        let s = side_forces(&[c], &plough, Plane::Xz, [0.766, 0.643], None);
        assert_eq!((s.front, s.back), ([-1.0, 2.0], [0.0, 0.0]));
    }
}
