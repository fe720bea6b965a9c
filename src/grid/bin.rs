//! Binning of velocity samples on the grid (paper §4.1, Fig. 4; docs/METHOD.md §4.2).
//!
//! Inputs: [`Sample`]s in the plough frame, grouped by frame pair (or frame). Output: a
//! [`BinnedField`]: per node and time window the pooled mean velocity ΣV/Σcount, the sample
//! count, the solid fraction Σ(grain measure)/(pairs · h² · depth) and the mean DEM pressure.
//! The grid grows to cover the samples it is given (the caller keeps those of the region of
//! interest), never beyond [`MAX_NODES`] over all windows; empty cells stay
//! masked. Accumulators are per thread and merged, so binning runs in parallel over frame
//! pairs.

use super::{BinnedField, Grid, GridTooLarge, MAX_NODES, Window, node_index};
use crate::kinematics::samples::Sample;

/// How samples are pooled in time.
#[derive(Debug, Clone, PartialEq)]
pub struct Windows {
    /// Time of the first frame.
    pub t_first: f64,
    /// Window length; every pair's midpoint time maps to `floor((t − t_first)/length)`.
    pub length: f64,
    /// Number of windows.
    pub count: usize,
}

/// The most time windows of a run: each holds a grid of its own (see
/// [`MAX_NODES`]).
pub const MAX_WINDOWS: usize = 1000;

impl Windows {
    /// One window over the whole run (steady flow).
    pub fn steady(t_first: f64, t_last: f64) -> Windows {
        Windows {
            t_first,
            length: (t_last - t_first).max(f64::MIN_POSITIVE),
            count: 1,
        }
    }

    /// Consecutive equal windows, each at least `min_length` long (developing flow: the time
    /// the plough takes to travel 15 large-grain diameters, paper §4.1); at least one. An
    /// error when there would be more than [`MAX_WINDOWS`] (the count that there would be).
    pub fn developing(t_first: f64, t_last: f64, min_length: f64) -> Result<Windows, f64> {
        let span = (t_last - t_first).max(f64::MIN_POSITIVE);
        let count = (span / min_length).floor();
        if count.is_nan() || count > MAX_WINDOWS as f64 {
            return Err(count);
        }
        let count = (count as usize).max(1);
        Ok(Windows {
            t_first,
            length: span / count as f64,
            count,
        })
    }

    /// The window of a sample time.
    pub fn of(&self, t: f64) -> usize {
        (((t - self.t_first) / self.length).floor().max(0.0) as usize).min(self.count - 1)
    }
}

/// Settings of the binning.
#[derive(Debug, Clone, PartialEq)]
pub struct BinSettings {
    /// Cell side h.
    pub h: f64,
    pub windows: Windows,
}

/// The sums of one cell, 32 bytes aligned to 32 so that binning a sample touches one cache
/// line (samples land in random cells: the cells' memory traffic is the cost of binning).
#[derive(Debug, Clone, Copy, Default)]
#[repr(align(32))]
struct Cell {
    count: u64,
    vx: f64,
    vy: f64,
    measure: f64,
}

impl Cell {
    fn add(&mut self, s: &Sample) {
        self.count += 1;
        self.vx += s.vx;
        self.vy += s.vy;
        self.measure += s.measure;
    }
    fn merge(&mut self, o: &Cell) {
        self.count += o.count;
        self.vx += o.vx;
        self.vy += o.vy;
        self.measure += o.measure;
    }
}

/// The DEM pressure samples of one cell (kept apart: most dumps have none).
#[derive(Debug, Clone, Copy, Default)]
struct PressureSum {
    count: u64,
    sum: f64,
}

impl PressureSum {
    fn merge(&mut self, o: &PressureSum) {
        self.count += o.count;
        self.sum += o.sum;
    }
}

/// A growable dense block of cells of one window.
#[derive(Debug, Clone, Default)]
struct Block {
    i0: i64,
    j0: i64,
    nx: usize,
    ny: usize,
    cells: Vec<Cell>,
    /// Per cell, once any sample carried a pressure; empty before.
    pressure: Vec<PressureSum>,
    /// Pairs in which each column held a sample, and the last pair that was counted.
    column_pairs: Vec<u64>,
    column_last: Vec<u64>,
    pairs: u64,
}

/// `old` (nx × ny from (i0, j0)) laid out again on the larger `nx × ny` block from
/// (ni0, nj0), new cells default.
fn relayout<T: Copy + Default>(
    old: &[T],
    (i0, j0, nx, ny): (i64, i64, usize, usize),
    (ni0, nj0, nnx, nny): (i64, i64, usize, usize),
) -> Vec<T> {
    let mut cells = vec![T::default(); nnx * nny];
    for jy in 0..ny {
        let row = (j0 + jy as i64 - nj0) as usize * nnx + (i0 - ni0) as usize;
        cells[row..row + nx].copy_from_slice(&old[jy * nx..(jy + 1) * nx]);
    }
    cells
}

impl Block {
    fn contains(&self, i: i64, j: i64) -> bool {
        i >= self.i0 && j >= self.j0 && i < self.i0 + self.nx as i64 && j < self.j0 + self.ny as i64
    }

    /// The block's node bounds once grown to cover [i0, i1] × [j0, j1] as well, with its
    /// size (wide integers: bounds may come from saturated node indices).
    fn grown(&self, i0: i64, i1: i64, j0: i64, j1: i64) -> (i64, i64, u128, u128) {
        let (ni0, nj0) = if self.cells.is_empty() {
            (i0, j0)
        } else {
            (self.i0.min(i0), self.j0.min(j0))
        };
        let (ni1, nj1) = if self.cells.is_empty() {
            (i1, j1)
        } else {
            (
                (self.i0 + self.nx as i64 - 1).max(i1),
                (self.j0 + self.ny as i64 - 1).max(j1),
            )
        };
        let span = |a: i64, b: i64| (i128::from(b) - i128::from(a) + 1) as u128;
        (ni0, nj0, span(ni0, ni1), span(nj0, nj1))
    }

    /// Re-lays the block out so that it covers [i0, i1] × [j0, j1] as well; an error when it
    /// would then hold more than `max` nodes.
    fn grow(
        &mut self,
        (i0, i1, j0, j1): (i64, i64, i64, i64),
        max: usize,
    ) -> Result<(), (u128, u128)> {
        let (ni0, nj0, nx, ny) = self.grown(i0, i1, j0, j1);
        if nx.saturating_mul(ny) > max as u128 {
            return Err((nx, ny));
        }
        let (nx, ny) = (nx as usize, ny as usize);
        if self.cells.is_empty() {
            // Nothing to carry over: the old block starts where the new one does.
            (self.i0, self.j0, self.nx, self.ny) = (ni0, nj0, 0, 0);
        }
        let (from, to) = ((self.i0, self.j0, self.nx, self.ny), (ni0, nj0, nx, ny));
        let cells = relayout(&self.cells, from, to);
        let pressure = if self.pressure.is_empty() {
            Vec::new()
        } else {
            relayout(&self.pressure, from, to)
        };
        let column_pairs = relayout(&self.column_pairs, (from.0, 0, from.2, 1), (ni0, 0, nx, 1));
        let mut column_last = vec![u64::MAX; nx];
        let c0 = (self.i0 - ni0) as usize;
        column_last[c0..c0 + self.nx].copy_from_slice(&self.column_last);
        *self = Block {
            i0: ni0,
            j0: nj0,
            nx,
            ny,
            cells,
            pressure,
            column_pairs,
            column_last,
            pairs: self.pairs,
        };
        Ok(())
    }

    /// The pressure sums, allocated on first use.
    fn pressure_mut(&mut self) -> &mut [PressureSum] {
        if self.pressure.is_empty() {
            self.pressure = vec![PressureSum::default(); self.cells.len()];
        }
        &mut self.pressure
    }

    /// Grows the block, when needed, to cover [i0, i1] × [j0, j1], with a margin so that a
    /// drifting field re-lays out rarely (without it when the margin would pass `max`
    /// nodes); the size it would need when even that passes `max`.
    fn cover(
        &mut self,
        i0: i64,
        i1: i64,
        j0: i64,
        j1: i64,
        max: usize,
    ) -> Result<(), (u128, u128)> {
        if !self.contains(i0, j0) || !self.contains(i1, j1) {
            let m = 16;
            let wide = (i0.saturating_sub(m), i1.saturating_add(m));
            let tall = (j0.saturating_sub(m), j1.saturating_add(m));
            if self.grow((wide.0, wide.1, tall.0, tall.1), max).is_err() {
                self.grow((i0, i1, j0, j1), max)?;
            }
        }
        Ok(())
    }

    fn add(
        &mut self,
        pair: u64,
        i: i64,
        j: i64,
        s: &Sample,
        max: usize,
    ) -> Result<(), (u128, u128)> {
        if !self.contains(i, j) {
            self.cover(i, i, j, j, max)?;
        }
        let (ix, jy) = ((i - self.i0) as usize, (j - self.j0) as usize);
        let k = jy * self.nx + ix;
        self.cells[k].add(s);
        if s.pressure.is_finite() {
            let p = &mut self.pressure_mut()[k];
            p.count += 1;
            p.sum += s.pressure;
        }
        if self.column_last[ix] != pair {
            self.column_last[ix] = pair;
            self.column_pairs[ix] += 1;
        }
        Ok(())
    }

    fn merge(&mut self, o: &Block, max: usize) -> Result<(), (u128, u128)> {
        self.pairs += o.pairs;
        if o.cells.is_empty() {
            return Ok(());
        }
        let (i1, j1) = (o.i0 + o.nx as i64 - 1, o.j0 + o.ny as i64 - 1);
        self.grow((o.i0, i1, o.j0, j1), max)?;
        let has_pressure = !o.pressure.is_empty();
        if has_pressure {
            self.pressure_mut();
        }
        for jy in 0..o.ny {
            for ix in 0..o.nx {
                let (i, j) = (
                    (o.i0 + ix as i64 - self.i0) as usize,
                    (o.j0 + jy as i64 - self.j0) as usize,
                );
                let (k, ko) = (j * self.nx + i, jy * o.nx + ix);
                self.cells[k].merge(&o.cells[ko]);
                if has_pressure {
                    self.pressure[k].merge(&o.pressure[ko]);
                }
            }
        }
        for ix in 0..o.nx {
            self.column_pairs[(o.i0 + ix as i64 - self.i0) as usize] += o.column_pairs[ix];
        }
        Ok(())
    }

    /// Occupied bounds (i0, i1, j0, j1), if any cell holds a sample.
    fn occupied_bounds(&self) -> Option<(i64, i64, i64, i64)> {
        let mut b: Option<(i64, i64, i64, i64)> = None;
        for (k, c) in self.cells.iter().enumerate() {
            if c.count == 0 {
                continue;
            }
            let (i, j) = (
                self.i0 + (k % self.nx) as i64,
                self.j0 + (k / self.nx) as i64,
            );
            b = Some(match b {
                None => (i, i, j, j),
                Some((a0, a1, b0, b1)) => (a0.min(i), a1.max(i), b0.min(j), b1.max(j)),
            });
        }
        b
    }

    /// The sums of cell (i, j) and its pressure samples.
    fn cell(&self, i: i64, j: i64) -> (Cell, PressureSum) {
        if self.contains(i, j) {
            let k = (j - self.j0) as usize * self.nx + (i - self.i0) as usize;
            (
                self.cells[k],
                self.pressure.get(k).copied().unwrap_or_default(),
            )
        } else {
            Default::default()
        }
    }

    fn column_pairs(&self, i: i64) -> u64 {
        if i >= self.i0 && i < self.i0 + self.nx as i64 {
            self.column_pairs[(i - self.i0) as usize]
        } else {
            0
        }
    }
}

/// [`node_index`] without a call to libm's `floor` (the baseline x86-64 target has no
/// rounding instruction), for the per-sample loop: the same value for every input.
#[inline(always)]
fn node_of(v: f64, h: f64) -> i64 {
    let t = v / h + 0.5;
    let i = t as i64;
    i.saturating_sub(i64::from((i as f64) > t))
}

/// The samples' extent [XMIN, XMAX, YMIN, YMAX], if any; all NaN when a coordinate is NaN, so
/// that no region holds it.
pub fn extent(samples: &[Sample]) -> Option<[f64; 4]> {
    let first = samples.first()?;
    let (mut e, mut nan) = ([first.x, first.x, first.y, first.y], false);
    for s in samples {
        e = [e[0].min(s.x), e[1].max(s.x), e[2].min(s.y), e[3].max(s.y)];
        nan |= s.x.is_nan() | s.y.is_nan();
    }
    Some(if nan { [f64::NAN; 4] } else { e })
}

/// Node bounds (i0, i1, j0, j1) of an extent.
fn node_bounds([x0, x1, y0, y1]: [f64; 4], h: f64) -> (i64, i64, i64, i64) {
    let n = |v| node_index(v, h);
    (n(x0), n(x1), n(y0), n(y1))
}

/// Accumulates samples, pair by pair, into per-window blocks; merge per-thread binners with
/// [`Binner::merge`], then [`Binner::finish`].
#[derive(Debug, Clone)]
pub struct Binner {
    settings: BinSettings,
    blocks: Vec<Block>,
}

impl Binner {
    pub fn new(settings: BinSettings) -> Binner {
        let blocks = vec![Block::default(); settings.windows.count];
        Binner { settings, blocks }
    }

    /// Nodes a window's block may hold: [`MAX_NODES`] shared by the windows.
    fn max_block(&self) -> usize {
        MAX_NODES / self.blocks.len().max(1)
    }

    /// The error of a block that would be `nx × ny`.
    fn too_large(&self, (nx, ny): (u128, u128)) -> GridTooLarge {
        GridTooLarge {
            nx,
            ny,
            h: self.settings.h,
            windows: self.blocks.len(),
        }
    }

    /// Adds the samples of frame pair number `pair` (a unique sequence number), all at time
    /// `t` (the pair's midpoint); an error when the grid would pass [`MAX_NODES`].
    pub fn add_pair(&mut self, pair: u64, t: f64, samples: &[Sample]) -> Result<(), GridTooLarge> {
        self.add_pair_within(pair, t, samples, extent(samples))
    }

    /// [`Binner::add_pair`] for samples whose [`extent`] the caller has measured already.
    pub fn add_pair_within(
        &mut self,
        pair: u64,
        t: f64,
        samples: &[Sample],
        extent: Option<[f64; 4]>,
    ) -> Result<(), GridTooLarge> {
        let h = self.settings.h;
        let max = self.max_block();
        let w = self.settings.windows.of(t);
        let block = &mut self.blocks[w];
        block.pairs += 1;
        let grown = match extent.filter(|e| !e[0].is_nan()) {
            Some(e) => {
                let (i0, i1, j0, j1) = node_bounds(e, h);
                block.cover(i0, i1, j0, j1, max)
            }
            None => Ok(()),
        };
        let added = grown.and_then(|()| {
            samples
                .iter()
                .try_for_each(|s| block.add(pair, node_of(s.x, h), node_of(s.y, h), s, max))
        });
        added.map_err(|size| self.too_large(size))
    }

    /// Pools another binner's samples into this one.
    pub fn merge(mut self, other: Binner) -> Result<Binner, GridTooLarge> {
        let max = self.max_block();
        for (a, b) in self.blocks.iter_mut().zip(&other.blocks) {
            if let Err(size) = a.merge(b, max) {
                return Err(self.too_large(size));
            }
        }
        Ok(self)
    }

    /// The binned field on the smallest grid holding every occupied cell of every window, its
    /// solid fraction divided by the out-of-plane `depth` (1 in 2D, the box's depth in 3D); an
    /// error when it would pass [`MAX_NODES`] over all windows.
    pub fn finish(self, depth: f64) -> Result<BinnedField, GridTooLarge> {
        let h = self.settings.h;
        let bounds = self
            .blocks
            .iter()
            .filter_map(Block::occupied_bounds)
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1), a.2.min(b.2), a.3.max(b.3)));
        let (i0, j0, nx, ny) = match bounds {
            Some((i0, i1, j0, j1)) => (i0, j0, (i1 - i0 + 1) as u128, (j1 - j0 + 1) as u128),
            None => (0, 0, 0, 0),
        };
        GridTooLarge::check(nx, ny, h, self.blocks.len())?;
        let grid = Grid {
            h,
            i0,
            j0,
            nx: nx as usize,
            ny: ny as usize,
        };
        let windows = self
            .blocks
            .iter()
            .enumerate()
            .map(|(w, b)| self.window(&grid, w, b, depth))
            .collect();
        Ok(BinnedField { grid, windows })
    }

    fn window(&self, grid: &Grid, w: usize, b: &Block, depth: f64) -> Window {
        let s = &self.settings;
        let t_start = s.windows.t_first + w as f64 * s.windows.length;
        let pairs = b.pairs.max(1) as f64;
        let area = s.h * s.h * depth;
        let n = grid.len();
        let (mut vx, mut vy) = (vec![f64::NAN; n], vec![f64::NAN; n]);
        let (mut count, mut sf) = (vec![0; n], vec![0.0; n]);
        let mut pressure = vec![f64::NAN; n];
        let mut any_pressure = false;
        for k in 0..n {
            let (ix, iy) = grid.coords(k);
            let (c, p) = b.cell(grid.i0 + ix as i64, grid.j0 + iy as i64);
            count[k] = c.count;
            sf[k] = c.measure / (pairs * area);
            if c.count > 0 {
                vx[k] = c.vx / c.count as f64;
                vy[k] = c.vy / c.count as f64;
            }
            if p.count > 0 {
                any_pressure = true;
                pressure[k] = p.sum / p.count as f64;
            }
        }
        Window {
            t_start,
            t_end: t_start + s.windows.length,
            t_mid: t_start + 0.5 * s.windows.length,
            samples_in_time: b.pairs as usize,
            vx,
            vy,
            count,
            solid_fraction: sf,
            column_presence: (0..grid.nx)
                .map(|ix| b.column_pairs(grid.i0 + ix as i64) as usize)
                .collect(),
            dem_pressure: any_pressure.then_some(pressure),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(x: f64, y: f64, vx: f64, vy: f64) -> Sample {
        Sample {
            id: 1,
            x,
            y,
            vx,
            vy,
            t: 0.0,
            measure: 0.1,
            pressure: f64::NAN,
        }
    }

    #[test]
    fn pooled_mean_over_pairs_and_threads() {
        let settings = BinSettings {
            h: 1.0,
            windows: Windows::steady(0.0, 1.0),
        };
        let mut a = Binner::new(settings.clone());
        let mut b = Binner::new(settings);
        a.add_pair(
            0,
            0.2,
            &[sample(0.1, 0.1, 1.0, 0.0), sample(0.2, -0.2, 2.0, 1.0)],
        )
        .unwrap();
        b.add_pair(
            1,
            0.7,
            &[sample(0.4, 0.4, 6.0, 2.0), sample(40.0, 0.0, 1.0, 1.0)],
        )
        .unwrap();
        let f = a.merge(b).unwrap().finish(1.0).unwrap();
        assert_eq!((f.grid.i0, f.grid.nx, f.grid.j0, f.grid.ny), (0, 41, 0, 1));
        let w = &f.windows[0];
        assert_eq!(w.count[0], 3);
        assert_eq!(w.vx[0], 3.0);
        assert_eq!(w.vy[0], 1.0);
        assert!((w.solid_fraction[0] - 0.3 / 2.0).abs() < 1e-15);
        assert!(w.vx[1].is_nan() && w.count[1] == 0);
        assert_eq!(w.column_presence[0], 2);
        assert_eq!(w.column_presence[40], 1);
    }

    #[test]
    fn pressure_is_pooled_over_the_samples_that_carry_it() {
        let settings = BinSettings {
            h: 1.0,
            windows: Windows::steady(0.0, 1.0),
        };
        let with_p = |x: f64, p: f64| Sample {
            pressure: p,
            ..sample(x, 0.0, 1.0, 0.0)
        };
        let mut a = Binner::new(settings.clone());
        a.add_pair(0, 0.1, &[with_p(0.0, 2.0), with_p(0.1, f64::NAN)])
            .unwrap();
        // Grows (with the pressure sums) far to the left and right.
        a.add_pair(1, 0.2, &[with_p(-30.0, 4.0), with_p(30.0, f64::NAN)])
            .unwrap();
        let mut b = Binner::new(settings.clone());
        b.add_pair(2, 0.3, &[with_p(0.2, 6.0), with_p(50.0, f64::NAN)])
            .unwrap();
        let mut none = Binner::new(settings);
        none.add_pair(3, 0.4, &[sample(0.0, 0.0, 1.0, 0.0)])
            .unwrap();
        let f = a
            .merge(b)
            .unwrap()
            .merge(none)
            .unwrap()
            .finish(1.0)
            .unwrap();
        assert_eq!((f.grid.i0, f.grid.nx), (-30, 81));
        let w = &f.windows[0];
        let p = w.dem_pressure.as_ref().expect("pressure binned");
        let at = |i: i64| (i - f.grid.i0) as usize;
        assert_eq!((w.count[at(0)], p[at(0)]), (4, 4.0));
        assert_eq!(p[at(-30)], 4.0);
        assert!(p[at(30)].is_nan() && w.count[at(30)] == 1);
        assert!(p[at(1)].is_nan() && w.count[at(1)] == 0);
    }

    #[test]
    fn extent_bounds_the_samples_and_no_region_holds_a_nan() {
        let s = [sample(1.0, -2.0, 0.0, 0.0), sample(-3.0, 4.0, 0.0, 0.0)];
        assert_eq!(extent(&s), Some([-3.0, 1.0, -2.0, 4.0]));
        assert_eq!(extent(&[]), None);
        let e = extent(&[s[0], sample(0.0, f64::NAN, 0.0, 0.0)]).unwrap();
        assert!(e.iter().all(|v| v.is_nan()), "{e:?}");
    }

    #[test]
    fn node_of_is_node_index() {
        let mut x = 0x2545_f491_u64;
        let mut values = vec![
            0.0,
            -0.0,
            0.25,
            -0.25,
            0.75,
            -0.75,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            9.3e18,
            -9.3e18,
        ];
        for _ in 0..100_000 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
            values.push(f64::from_bits(x >> 2) * if x & 2 == 0 { 1.0 } else { -1.0 });
            values.push(((x >> 11) % 4001) as f64 * 0.125 - 250.0);
        }
        for v in values {
            for h in [0.5, 0.3, 1.0, 1e-3] {
                assert_eq!(node_of(v, h), node_index(v, h), "{v} / {h}");
            }
        }
    }

    #[test]
    fn developing_windows_are_at_least_the_minimum_length() {
        let w = Windows::developing(0.0, 10.0, 3.0).unwrap();
        assert_eq!(w.count, 3);
        assert!(w.length >= 3.0);
        assert_eq!(w.of(0.0), 0);
        assert_eq!(w.of(9.99), 2);
        assert_eq!(w.of(10.0), 2);
        assert_eq!(Windows::developing(0.0, 1.0, 3.0).unwrap().count, 1);
        assert_eq!(Windows::developing(0.0, 1e6, 1e-3), Err(1e9));
        assert!(Windows::developing(0.0, 1.0, 0.0).is_err());
    }

    /// A sample far from the others, or a tiny cell, would need a grid beyond the bound:
    /// an error, before anything of that size is allocated.
    #[test]
    fn a_grid_beyond_the_bound_is_refused() {
        let settings = |h| BinSettings {
            h,
            windows: Windows::steady(0.0, 1.0),
        };
        let mut a = Binner::new(settings(0.5));
        let far = [sample(0.0, 0.0, 1.0, 0.0), sample(1e6, 3.0, 1.0, 0.0)];
        let e = a.add_pair(0, 0.5, &far).unwrap_err();
        assert_eq!((e.nx, e.ny), (2_000_001, 7));
        for h in [1e-300, 1e-6] {
            let mut a = Binner::new(settings(h));
            let near = [sample(0.0, 0.0, 1.0, 0.0), sample(30.0, 6.0, 1.0, 0.0)];
            assert!(a.add_pair(0, 0.5, &near).is_err(), "{h}");
        }
        // Two parts each within the bound, together beyond it.
        let (mut a, mut b) = (Binner::new(settings(1.0)), Binner::new(settings(1.0)));
        a.add_pair(0, 0.5, &[sample(0.0, 0.0, 1.0, 0.0)]).unwrap();
        b.add_pair(1, 0.5, &[sample(1e4, 1e3, 1.0, 0.0)]).unwrap();
        assert!(a.merge(b).is_err());
    }
}
