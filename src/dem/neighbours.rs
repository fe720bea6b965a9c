//! Broad phase: a Verlet neighbour list with a skin, built from a cell list.
//!
//! Inputs: positions, radii and which bodies are driven (plough discs). Output: a half list:
//! for every body i the bodies k > i within r_i + r_j + skin (each pair once, in the row of
//! its lower index, so that each contact is computed once), with the tangential history of
//! each entry carried over from the previous list; and its transpose: for every body k the
//! entries that name it, in entry order, so that each body gathers the reactions of the pairs
//! it does not own in a fixed order (sums do not depend on thread scheduling).
//! A build is split so that a team can share it: [`Cells::new`] (one thread), then
//! [`NeighbourList::rows`] for consecutive ranges of bodies (one per member, into its own
//! [`Rows`]), then [`NeighbourList::assemble`] (one thread: the rows joined in order, the
//! transpose); the list does not depend on how the bodies were split.
//! Driven–driven pairs are excluded. Cost O(N): cells of side at least 2 r_max + skin, 3×3
//! stencil. With a periodic x axis of period L (positions in [0, L)) the cells tile [0, L)
//! exactly, the stencil wraps around, and distances take the nearest image (L must exceed
//! twice the cut-off, which [`System::new`](super::System::new) checks).

use super::system::nearest;

/// A half neighbour list in compressed rows: body i's neighbours k > i are
/// `nbr[start[i]..start[i + 1]]`, with their constants `pair[...]`; the tangential history
/// of entry e is kept beside the list by its user, entry for entry.
/// The transpose: the entries naming body k, in ascending entry order, are the places
/// `t_start[k]..t_start[k + 1]`, owned by the bodies `t_owner[...]`; entry e is at place
/// `t_pos[e]`. A user keeps each pair's [`Reaction`] at its place, so that a body reads the
/// reactions of the pairs it does not own in a row.
#[derive(Debug, Clone, Default)]
pub struct NeighbourList {
    pub start: Vec<usize>,
    pub nbr: Vec<u32>,
    pub t_start: Vec<usize>,
    pub t_owner: Vec<u32>,
    /// Per entry: its place in the transpose.
    pub t_pos: Vec<u32>,
    /// Per entry: the partner, r_i + r_j and √m_eff, fixed while the pair is listed.
    pub pair: Vec<PairConst>,
    /// Positions at build time (the rebuild criterion is a displacement of skin / 2).
    pub reference: Vec<[f64; 2]>,
}

/// What a pass leaves for the partner of a listed pair, at the pair's place in the
/// transpose: the force on the owner (the partner feels its negative), the normal force F_n
/// and the tangential force f_t (the same along either body's own t̂); zero out of contact.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Reaction {
    pub f: [f64; 2],
    pub normal: f64,
    pub tangential: f64,
}

/// Constants of one listed pair.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairConst {
    /// The partner.
    pub j: u32,
    /// r_i + r_j.
    pub rs: f64,
    /// √(1 / (1/m_i + 1/m_j)).
    pub sqrt_meff: f64,
}

/// The rows of a run of consecutive bodies, found from the cell list, with their carried
/// histories (one buffer per member of a build, reused across builds).
#[derive(Debug, Clone, Default)]
pub struct Rows {
    len: Vec<usize>,
    nbr: Vec<u32>,
    pair: Vec<PairConst>,
    xi: Vec<f64>,
}

/// A uniform grid of cells over the bodies' bounding box, items sorted by cell (stable).
pub struct Cells {
    lo: [f64; 2],
    side: [f64; 2],
    dims: [usize; 2],
    /// x wraps around (the cells tile [0, L)).
    periodic: bool,
    start: Vec<usize>,
    items: Vec<u32>,
}

impl Cells {
    /// The cells of side at least 2 r_max + skin over `input`'s bodies.
    pub fn new(input: &BuildInput) -> Cells {
        let r_max = input.radius.iter().cloned().fold(0.0, f64::max);
        Cells::with_side(input.pos, 2.0 * r_max + input.skin, input.period)
    }

    fn with_side(pos: &[[f64; 2]], side: f64, period: Option<f64>) -> Cells {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in pos {
            for a in 0..2 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let mut dims = [0, 1].map(|a| (((hi[a] - lo[a]) / side) as usize + 1).max(1));
        let mut sides = [side; 2];
        if let Some(l) = period {
            lo[0] = 0.0;
            dims[0] = ((l / side) as usize).max(1);
            sides[0] = l / dims[0] as f64;
        }
        let mut cells = Cells {
            lo,
            side: sides,
            dims,
            periodic: period.is_some(),
            start: vec![0; dims[0] * dims[1] + 1],
            items: vec![0; pos.len()],
        };
        let keys: Vec<usize> = pos.iter().map(|p| cells.key(p)).collect();
        for &k in &keys {
            cells.start[k + 1] += 1;
        }
        for c in 0..cells.dims[0] * cells.dims[1] {
            cells.start[c + 1] += cells.start[c];
        }
        let mut fill = cells.start.clone();
        for (i, &k) in keys.iter().enumerate() {
            cells.items[fill[k]] = i as u32;
            fill[k] += 1;
        }
        cells
    }

    fn coord(&self, p: &[f64; 2]) -> [usize; 2] {
        [0, 1]
            .map(|a| (((p[a] - self.lo[a]) / self.side[a]).max(0.0) as usize).min(self.dims[a] - 1))
    }

    /// The column ranges (inclusive) of the stencil around column `cx`: one contiguous range,
    /// or with wrapping up to three (each column once).
    fn columns(&self, cx: usize) -> [Option<(usize, usize)>; 3] {
        let n = self.dims[0];
        if !self.periodic {
            return [
                Some((cx.saturating_sub(1), (cx + 1).min(n - 1))),
                None,
                None,
            ];
        }
        if n < 3 {
            return [Some((0, n - 1)), None, None];
        }
        let left = (cx + n - 1) % n;
        let right = (cx + 1) % n;
        [Some((left, left)), Some((cx, cx)), Some((right, right))]
    }

    fn key(&self, p: &[f64; 2]) -> usize {
        let c = self.coord(p);
        c[1] * self.dims[0] + c[0]
    }
}

/// Inputs of a build.
pub struct BuildInput<'a> {
    pub pos: &'a [[f64; 2]],
    pub radius: &'a [f64],
    /// 1/m (0 for driven bodies).
    pub inv_mass: &'a [f64],
    pub driven: &'a [bool],
    pub skin: f64,
    /// Keep tangential histories (the law has friction).
    pub history: bool,
    /// Period of a periodic x axis (positions in [0, L)).
    pub period: Option<f64>,
}

impl NeighbourList {
    /// The rows of bodies `range` into `rows` (cleared first), carrying histories over from
    /// this list and its entries' histories `xi` (same body indices).
    pub fn rows(
        &self,
        xi: &[f64],
        range: std::ops::Range<usize>,
        input: &BuildInput,
        cells: &Cells,
        rows: &mut Rows,
    ) {
        rows.len.clear();
        rows.nbr.clear();
        rows.pair.clear();
        rows.xi.clear();
        for i in range {
            self.row(xi, i, input, cells, rows);
        }
    }

    /// The list of `parts` (the rows of consecutive ranges of bodies covering them all, in
    /// order), with the histories `xi` refilled entry for entry (carried over, or 0).
    pub fn assemble(parts: &[Rows], input: &BuildInput, xi: &mut Vec<f64>) -> NeighbourList {
        let n = input.pos.len();
        let total: usize = parts.iter().map(|r| r.nbr.len()).sum();
        let mut list = NeighbourList {
            start: Vec::with_capacity(n + 1),
            nbr: Vec::with_capacity(total),
            pair: Vec::with_capacity(total),
            reference: input.pos.to_vec(),
            ..NeighbourList::default()
        };
        xi.clear();
        list.start.push(0);
        for rows in parts {
            for len in &rows.len {
                list.start
                    .push(list.start.last().copied().unwrap_or(0) + len);
            }
            list.nbr.extend_from_slice(&rows.nbr);
            list.pair.extend_from_slice(&rows.pair);
            if input.history {
                xi.extend_from_slice(&rows.xi);
            }
        }
        xi.resize(total, 0.0);
        list.transpose(n);
        list
    }

    /// Fills the transpose by a counting sort of the entries by partner (stable: ascending
    /// entry order per partner), and each entry's place in it.
    fn transpose(&mut self, n: usize) {
        let mut t_start = vec![0usize; n + 1];
        for &k in &self.nbr {
            t_start[k as usize + 1] += 1;
        }
        for k in 0..n {
            t_start[k + 1] += t_start[k];
        }
        let mut fill = t_start.clone();
        let mut t_pos = vec![0u32; self.nbr.len()];
        let mut t_owner = vec![0u32; self.nbr.len()];
        for i in 0..n {
            let row = self.start[i]..self.start[i + 1];
            for (&k, at) in self.nbr[row.clone()].iter().zip(&mut t_pos[row]) {
                let k = k as usize;
                *at = fill[k] as u32;
                t_owner[fill[k]] = i as u32;
                fill[k] += 1;
            }
        }
        self.t_start = t_start;
        self.t_pos = t_pos;
        self.t_owner = t_owner;
    }

    fn row(&self, xi: &[f64], i: usize, input: &BuildInput, cells: &Cells, rows: &mut Rows) {
        let p = input.pos[i];
        let c = cells.coord(&p);
        let first = rows.nbr.len();
        let y0 = c[1].saturating_sub(1);
        let y1 = (c[1] + 1).min(cells.dims[1] - 1);
        let columns = cells.columns(c[0]);
        for cy in y0..=y1 {
            let base = cy * cells.dims[0];
            for &(x0, x1) in columns.iter().flatten() {
                let items = &cells.items[cells.start[base + x0]..cells.start[base + x1 + 1]];
                for &k in items {
                    Self::consider(i, k as usize, input, rows);
                }
            }
        }
        if input.history {
            for e in first..rows.nbr.len() {
                let h = self.history(xi, i, rows.nbr[e]);
                rows.xi.push(h);
            }
        }
        rows.len.push(rows.nbr.len() - first);
    }

    /// Lists k as a neighbour of i when within the cut-off.
    #[inline(always)]
    fn consider(i: usize, k: usize, input: &BuildInput, rows: &mut Rows) {
        if k <= i || (input.driven[i] && input.driven[k]) {
            return;
        }
        let (p, q) = (input.pos[i], input.pos[k]);
        let (dx, dy) = (nearest(p[0] - q[0], input.period), p[1] - q[1]);
        let cut = input.radius[i] + input.radius[k] + input.skin;
        if dx * dx + dy * dy < cut * cut {
            rows.nbr.push(k as u32);
            rows.pair.push(PairConst {
                j: k as u32,
                rs: input.radius[i] + input.radius[k],
                sqrt_meff: (1.0 / (input.inv_mass[i] + input.inv_mass[k])).sqrt(),
            });
        }
    }

    /// The tangential history of the pair (i, k), 0 when the pair was not listed.
    fn history(&self, xi: &[f64], i: usize, k: u32) -> f64 {
        if i + 1 >= self.start.len() {
            return 0.0;
        }
        let range = self.start[i]..self.start[i + 1];
        self.nbr[range.clone()]
            .iter()
            .position(|&j| j == k)
            .map_or(0.0, |p| xi[range.start + p])
    }

    /// Number of bodies listed.
    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// True when no body is listed.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Bodies for a list: their positions, radii, 1/m (0 for driven bodies) and drive flags.
    struct Bodies {
        pos: Vec<[f64; 2]>,
        radius: Vec<f64>,
        inv_mass: Vec<f64>,
        driven: Vec<bool>,
    }

    impl Bodies {
        /// `n` bodies at random in [0, w) × [0, h) (seeded), of radius `radius(i)`, driven
        /// where `driven(i)`.
        fn random(
            seed: u64,
            n: usize,
            (w, h): (f64, f64),
            radius: impl Fn(usize) -> f64,
            driven: impl Fn(usize) -> bool,
        ) -> Bodies {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let pos = (0..n)
                .map(|_| [rng.random_range(0.0..w), rng.random_range(0.0..h)])
                .collect();
            let driven: Vec<bool> = (0..n).map(driven).collect();
            let inv_mass = driven.iter().map(|&d| if d { 0.0 } else { 1.0 }).collect();
            Bodies {
                pos,
                radius: (0..n).map(radius).collect(),
                inv_mass,
                driven,
            }
        }

        /// The list's input over these bodies, with a skin of 0.1.
        fn input(&self, history: bool, period: Option<f64>) -> BuildInput<'_> {
            BuildInput {
                pos: &self.pos,
                radius: &self.radius,
                inv_mass: &self.inv_mass,
                driven: &self.driven,
                skin: 0.1,
                history,
                period,
            }
        }
    }

    /// The list against a brute-force search, walls or periodic in x.
    fn check_against_brute_force(period: Option<f64>) {
        let n = 500;
        let radius = |i: usize| if i.is_multiple_of(2) { 0.335 } else { 0.235 };
        let bodies = Bodies::random(7, n, (20.0, 10.0), radius, |i| i.is_multiple_of(7));
        let input = bodies.input(false, period);
        let (pos, radius, driven) = (&bodies.pos, &bodies.radius, &bodies.driven);
        let mut rows = Rows::default();
        let none = NeighbourList::default();
        none.rows(&[], 0..n, &input, &Cells::new(&input), &mut rows);
        let list = NeighbourList::assemble(&[rows], &input, &mut Vec::new());
        let mut across = 0;
        for i in 0..n {
            let mut want: Vec<u32> = (i + 1..n)
                .filter(|&k| {
                    let dx = nearest(pos[i][0] - pos[k][0], period);
                    let d = dx.hypot(pos[i][1] - pos[k][1]);
                    !(driven[i] && driven[k]) && d < radius[i] + radius[k] + 0.1
                })
                .map(|k| k as u32)
                .collect();
            across += want
                .iter()
                .filter(|&&k| (pos[i][0] - pos[k as usize][0]).abs() > 10.0)
                .count();
            let mut got = list.nbr[list.start[i]..list.start[i + 1]].to_vec();
            want.sort();
            got.sort();
            assert_eq!(got, want, "body {i}");
            // i's entries have their places in their partners' transposed rows
            for e in list.start[i]..list.start[i + 1] {
                let (k, at) = (list.nbr[e] as usize, list.t_pos[e] as usize);
                assert!((list.t_start[k]..list.t_start[k + 1]).contains(&at));
                assert_eq!(list.t_owner[at] as usize, i);
            }
            // the transpose names i's owners in entry order
            let owners = &list.t_owner[list.t_start[i]..list.t_start[i + 1]];
            assert!(owners.windows(2).all(|w| w[0] < w[1]));
        }
        let mut places = list.t_pos.clone();
        places.sort();
        assert!(places.iter().enumerate().all(|(p, &t)| p == t as usize));
        assert_eq!(across > 0, period.is_some(), "{across} pairs across x = 0");
    }

    #[test]
    fn rows_found_in_parts_assemble_into_the_same_list_and_carry_histories() {
        let n = 300;
        let bodies = Bodies::random(3, n, (12.0, 6.0), |_| 0.3, |_| false);
        let input = bodies.input(true, None);
        let cells = Cells::new(&input);
        let build = |old: &NeighbourList, xi: &[f64], cuts: &[usize]| {
            let parts: Vec<Rows> = cuts
                .windows(2)
                .map(|w| {
                    let mut rows = Rows::default();
                    old.rows(xi, w[0]..w[1], &input, &cells, &mut rows);
                    rows
                })
                .collect();
            let mut new_xi = Vec::new();
            let list = NeighbourList::assemble(&parts, &input, &mut new_xi);
            (list, new_xi)
        };
        let (whole, mut xi) = build(&NeighbourList::default(), &[], &[0, n]);
        for (e, s) in xi.iter_mut().enumerate() {
            *s = e as f64 + 1.0;
        }
        let (split, split_xi) = build(&whole, &xi, &[0, 17, 150, n]);
        assert_eq!(split.start, whole.start);
        assert_eq!(split.nbr, whole.nbr);
        assert_eq!(split.t_pos, whole.t_pos);
        assert_eq!(split_xi, xi, "the same pairs keep their histories");
    }

    #[test]
    fn the_list_holds_exactly_the_pairs_within_the_cutoff() {
        check_against_brute_force(None);
    }

    #[test]
    fn a_periodic_list_holds_the_pairs_across_the_boundary() {
        check_against_brute_force(Some(20.0));
    }
}
