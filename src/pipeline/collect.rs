//! From dump frames to the binned field (DESIGN §4.1–4.2): read frames in parallel batches,
//! turn consecutive pairs into velocity samples (eq. 4.1), bin them per thread, merge; track
//! the plough (tip, blade top, direct DEM force) frame by frame.

use crate::dump::Frame;
use crate::grid::BinnedField;
use crate::grid::bin::{BinSettings, Binner, Windows};
use crate::kinematics::samples::{
    PloughState, SampleError, SampleSettings, Samples, VelocitySource, frame_samples,
    pair_samples_into, plough_state,
};
use crate::scene::Scene;
use rayon::prelude::*;

/// Frames in time order with random access (a dump directory, or frames in memory).
pub trait FrameSource: Sync {
    /// Number of frames.
    fn len(&self) -> usize;
    /// True when there is no frame.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Timestep of frame `i` (known without reading the frame).
    fn timestep(&self, i: usize) -> u64;
    /// Reads frame `i`.
    fn read(&self, i: usize) -> anyhow::Result<Frame>;
    /// Reads frame `i` into `frame`, reusing its buffers where the source can.
    fn read_into(&self, i: usize, frame: &mut Frame) -> anyhow::Result<()> {
        *frame = self.read(i)?;
        Ok(())
    }
}

impl FrameSource for Vec<Frame> {
    fn len(&self) -> usize {
        Vec::len(self)
    }
    fn timestep(&self, i: usize) -> u64 {
        self[i].timestep
    }
    fn read(&self, i: usize) -> anyhow::Result<Frame> {
        Ok(self[i].clone())
    }
}

impl FrameSource for crate::dump::DumpSeries {
    fn len(&self) -> usize {
        crate::dump::DumpSeries::len(self)
    }
    fn timestep(&self, i: usize) -> u64 {
        crate::dump::DumpSeries::timestep(self, i)
    }
    fn read(&self, i: usize) -> anyhow::Result<Frame> {
        let mut frame = Frame::default();
        crate::dump::DumpSeries::read(self, i, &mut frame)?;
        Ok(frame)
    }
    fn read_into(&self, i: usize, frame: &mut Frame) -> anyhow::Result<()> {
        Ok(crate::dump::DumpSeries::read(self, i, frame)?)
    }
}

/// The frames of a source from index `start` on.
struct From<'a> {
    src: &'a dyn FrameSource,
    start: usize,
}

impl FrameSource for From<'_> {
    fn len(&self) -> usize {
        self.src.len() - self.start
    }
    fn timestep(&self, i: usize) -> u64 {
        self.src.timestep(self.start + i)
    }
    fn read(&self, i: usize) -> anyhow::Result<Frame> {
        self.src.read(self.start + i)
    }
    fn read_into(&self, i: usize, frame: &mut Frame) -> anyhow::Result<()> {
        self.src.read_into(self.start + i, frame)
    }
}

/// How frames are turned into a binned field.
#[derive(Debug, Clone)]
pub struct CollectSettings {
    pub h: f64,
    pub source: VelocitySource,
    /// Developing flow (windows of 15 large diameters of travel) instead of one window.
    pub developing: bool,
    pub region: Option<[f64; 4]>,
    /// Frames before this time are left out (the start-up of a run: settling, the heap's
    /// growth).
    pub from_time: Option<f64>,
}

/// The binned field and what was learnt about the run on the way.
#[derive(Debug, Clone)]
pub struct Collected {
    pub field: BinnedField,
    /// The plough in every frame.
    pub plough: Vec<PloughState>,
    /// Grains in the first frame (plough and walls excluded).
    pub grains: usize,
    pub frames: usize,
    /// Number of samples binned.
    pub samples: u64,
    pub warnings: Vec<String>,
}

/// Frames read per batch per thread: bounded memory, enough work to share.
const FRAMES_PER_THREAD: usize = 4;

/// Reads every frame of `src` (from `cs.from_time` on), samples and bins them in the plough
/// frame.
pub fn collect(
    src: &dyn FrameSource,
    scene: &Scene,
    cs: &CollectSettings,
) -> anyhow::Result<Collected> {
    collect_with(src, scene, cs, SampleSettings::from_scene(scene, cs.source))
}

/// [`collect`] with given sample settings (e.g. the lab frame of a flow without plough).
pub fn collect_with(
    src: &dyn FrameSource,
    scene: &Scene,
    cs: &CollectSettings,
    ss: SampleSettings,
) -> anyhow::Result<Collected> {
    let start = match cs.from_time {
        Some(t0) => (0..src.len())
            .find(|&i| src.timestep(i) as f64 * scene.dt >= t0)
            .unwrap_or(src.len()),
        None => 0,
    };
    let src = &From { src, start };
    let n = src.len();
    let pairs_needed = matches!(cs.source, VelocitySource::Displacement);
    if n == 0 || (pairs_needed && n < 2) {
        anyhow::bail!(
            "{n} frame(s){}: eq. 4.1 needs at least two frames (or use --dump-velocities with one)",
            cs.from_time.map_or(String::new(), |t| format!(
                " from time {t} on (--from-time)"
            ))
        );
    }
    let time = |i: usize| src.timestep(i) as f64 * scene.dt;
    let windows = window_plan(scene, cs, time(0), time(n - 1));
    let threads = rayon::current_num_threads();
    let cap = FRAMES_PER_THREAD * threads;
    let mut ahead = Ahead::new(cap);
    // The first frame and a short first batch (one frame per other thread) are read together,
    // so that binning starts early and the reads of later batches overlap it.
    let (first, read) = rayon::join(
        || src.read(0),
        || ahead.read(src, &ss, 1, threads.max(2).min(n)),
    );
    let first = first?;
    read?;
    let depth = if ss.three_d {
        first.sim_box.length(scene.plane.normal_axis())
    } else {
        1.0
    };
    let settings = BinSettings {
        h: cs.h,
        windows,
        region: cs.region,
        depth,
    };
    let grains = (0..first.len())
        .filter(|&k| first.kind[k] != ss.plough_type && !ss.wall_types.contains(&first.kind[k]))
        .count();
    let bar = crate::progress::bar(n as u64, "frames");
    let first_plough = plough_state(&first, &ss)?;
    let mut batch = Batch::new(cap, threads, first, first_plough, &settings);
    let mut plough = vec![first_plough];
    let mut counts = (0u64, 0usize, 0usize);
    if !pairs_needed {
        let s = frame_samples(&batch.frames[0], &first_plough, &ss)?;
        counts = tally(counts, &s);
        batch.binners[0].add_pair(0, plough[0].t, &s.samples);
    }
    let mut start = 1;
    while start < n {
        let end = start + ahead.len;
        batch.take_frames(&mut ahead);
        // The next batch is read while this one is sampled and binned.
        let next = (end < n).then(|| (end, (end + cap).min(n)));
        let (binned, read) = rayon::join(
            || batch.sample_and_bin(start, &ss, pairs_needed, &time),
            || next.map_or(Ok(()), |(a, b)| ahead.read(src, &ss, a, b)),
        );
        let c = binned?;
        read?;
        counts = (counts.0 + c.0, counts.1 + c.1, counts.2 + c.2);
        plough.extend(batch.plough[1..=end - start].iter().flatten());
        bar.inc((end - start) as u64);
        start = end;
    }
    bar.finish_and_clear();
    let mut warnings = Vec::new();
    if counts.1 > 0 {
        warnings.push(format!(
            "{} grain displacements between frames exceeded the grain's diameter: the dump interval is too long for eq. 4.1 (consider --dump-velocities)",
            counts.1
        ));
    }
    if counts.2 > 0 {
        warnings.push(format!(
            "{} grains had no partner in the next frame (lost or inserted atoms)",
            counts.2
        ));
    }
    warnings.extend(check_tip(&plough, scene, cs.h));
    Ok(Collected {
        field: batch.finish(),
        plough,
        grains,
        frames: n,
        samples: counts.0,
        warnings,
    })
}

/// The frames of the next batch and their ploughs, read in parallel while the current batch
/// is binned.
struct Ahead {
    frames: Vec<Frame>,
    plough: Vec<Option<PloughState>>,
    len: usize,
}

impl Ahead {
    fn new(capacity: usize) -> Ahead {
        Ahead {
            frames: (0..capacity).map(|_| Frame::default()).collect(),
            plough: vec![None; capacity],
            len: 0,
        }
    }

    /// Reads frames `start..end` of `src`, and finds the plough in each.
    fn read(
        &mut self,
        src: &dyn FrameSource,
        ss: &SampleSettings,
        start: usize,
        end: usize,
    ) -> anyhow::Result<()> {
        self.len = end - start;
        self.frames[..self.len]
            .par_iter_mut()
            .zip(&mut self.plough[..self.len])
            .enumerate()
            .try_for_each(|(k, (f, plough))| {
                src.read_into(start + k, f)?;
                *plough = Some(plough_state(f, ss)?);
                Ok(())
            })
    }
}

/// Frames read together, their ploughs and samples, and the binners, buffers reused from
/// batch to batch: slot 0 holds the frame before the batch, slots 1..=m the batch's frames;
/// pair k joins slots k and k + 1. Frames are read in parallel; pairs are sampled and binned
/// by one task per binner (pair k by binner k mod binners, one binner per thread, so each
/// stays warm in a core's cache), in time order, and the binners are merged in a fixed order
/// at the end: the field is the same from run to run, even in round-off.
struct Batch {
    frames: Vec<Frame>,
    /// Frames of the batch read (slots 1..=len).
    len: usize,
    /// The plough of each frame slot.
    plough: Vec<Option<PloughState>>,
    samples: Vec<Samples>,
    binners: Vec<Binner>,
}

impl Batch {
    fn new(
        capacity: usize,
        binners: usize,
        first: Frame,
        first_plough: PloughState,
        settings: &BinSettings,
    ) -> Batch {
        let mut frames = vec![first];
        frames.resize_with(capacity + 1, Frame::default);
        let mut plough = vec![Some(first_plough)];
        plough.resize(capacity + 1, None);
        Batch {
            frames,
            len: 0,
            plough,
            samples: (0..capacity).map(|_| Samples::default()).collect(),
            binners: vec![Binner::new(settings.clone()); binners.clamp(1, capacity)],
        }
    }

    /// Takes the frames read ahead into slots 1.., keeping the last frame of this batch in
    /// slot 0, to pair with the first of the next; `ahead` gets the old buffers.
    fn take_frames(&mut self, ahead: &mut Ahead) {
        self.frames.swap(0, self.len);
        self.frames[1..].swap_with_slice(&mut ahead.frames);
        self.plough.swap(0, self.len);
        self.plough[1..].swap_with_slice(&mut ahead.plough);
        self.len = ahead.len;
    }

    /// The samples of every pair (or frame) of the batch (frame `start` first), binned at the
    /// pair's time (`time(i)` when it has no sample). Returns the tally (samples, long jumps,
    /// unpaired grains).
    fn sample_and_bin(
        &mut self,
        start: usize,
        ss: &SampleSettings,
        pairs: bool,
        time: &(dyn Fn(usize) -> f64 + Sync),
    ) -> anyhow::Result<(u64, usize, usize)> {
        let (frames, m, stride) = (&self.frames, self.len, self.binners.len());
        let plough = |k: usize| self.plough[k].as_ref().expect("read with its frame");
        let mut work: Vec<Vec<(usize, &mut Samples)>> = (0..stride).map(|_| Vec::new()).collect();
        for (k, out) in self.samples.iter_mut().take(m).enumerate() {
            work[k % stride].push((k, out));
        }
        self.binners
            .par_iter_mut()
            .zip(work)
            .map(|(binner, slots)| {
                let mut c = (0, 0, 0);
                for (k, out) in slots {
                    let f = &frames[k + 1];
                    if pairs {
                        pair_samples_into(&frames[k], f, (plough(k), plough(k + 1)), ss, out)?;
                    } else {
                        *out = frame_samples(f, plough(k + 1), ss)?;
                    }
                    let i = start + k;
                    let t = out.samples.first().map_or(time(i), |x| x.t);
                    binner.add_pair(i as u64, t, &out.samples);
                    c = tally(c, out);
                }
                Ok(c)
            })
            .try_reduce(|| (0, 0, 0), |x, y| Ok((x.0 + y.0, x.1 + y.1, x.2 + y.2)))
            .map_err(|e: SampleError| anyhow::anyhow!(e))
    }

    /// The binned field: the binners merged in slot order.
    fn finish(self) -> BinnedField {
        let mut binners = self.binners.into_iter();
        let first = binners.next().expect("a batch holds a binner");
        binners.fold(first, Binner::merge).finish()
    }
}

fn tally(c: (u64, usize, usize), s: &Samples) -> (u64, usize, usize) {
    (
        c.0 + s.samples.len() as u64,
        c.1 + s.long_jumps,
        c.2 + s.unpaired,
    )
}

/// One window, or windows of 15 large diameters of plough travel (paper §4.1).
fn window_plan(scene: &Scene, cs: &CollectSettings, t0: f64, t1: f64) -> Windows {
    let speed = scene.plough.speed;
    if cs.developing && speed > 0.0 {
        Windows::developing(t0, t1, 15.0 * scene.large_diameter() / speed)
    } else {
        Windows::steady(t0, t1)
    }
}

/// Warnings when the tip strays from x0 + v_c t by more than h/2, or its height varies.
fn check_tip(plough: &[PloughState], scene: &Scene, h: f64) -> Vec<String> {
    let Some(p0) = plough.first() else {
        return vec![];
    };
    let v = scene.plough.speed;
    let mut worst = (0.0f64, p0.timestep);
    let (mut ymin, mut ymax) = (p0.tip[1], p0.tip[1]);
    for p in plough {
        let dev = (p.tip[0] - p0.tip[0] - v * (p.t - p0.t)).abs();
        if dev > worst.0 {
            worst = (dev, p.timestep);
        }
        ymin = ymin.min(p.tip[1]);
        ymax = ymax.max(p.tip[1]);
    }
    let mut w = Vec::new();
    if worst.0 > 0.5 * h {
        w.push(format!(
            "the plough's tip strays from x0 + v_c t (v_c = {v}, plough.speed) by {:.4} at timestep {} (more than h/2 = {})",
            worst.0,
            worst.1,
            0.5 * h
        ));
    }
    if ymax - ymin > 0.5 * h {
        w.push(format!(
            "the plough's tip height varies by {:.4} over the run (more than h/2 = {})",
            ymax - ymin,
            0.5 * h
        ));
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::samples::tests::frame;

    /// A lattice in rigid translation plus simple shear, the plough moving at v_c: every node
    /// holds the imposed velocity averaged over the same samples.
    #[test]
    fn lattice_in_translation_and_shear_bins_to_the_imposed_field() {
        let mut scene = Scene {
            dt: 0.01,
            ..Scene::default()
        };
        scene.plough.speed = 1.0;
        let (u0, shear) = (0.3, 0.2);
        let lattice: Vec<[f64; 2]> = (0..20)
            .flat_map(|i| (0..8).map(move |j| [2.0 + 0.25 * i as f64, 1.0 + 0.25 * j as f64]))
            .collect();
        let frames: Vec<Frame> = (0..6)
            .map(|n| {
                let t = n as f64 * 0.1;
                let pos: Vec<[f64; 2]> = lattice
                    .iter()
                    .map(|p| [p[0] + (u0 + shear * p[1]) * t, p[1]])
                    .collect();
                frame(10 * n, &pos, &[[1.0 + t, 1.0], [0.9 + t, 1.2]])
            })
            .collect();
        let cs = CollectSettings {
            h: 0.5,
            source: VelocitySource::Displacement,
            developing: false,
            region: None,
            from_time: None,
        };
        let c = collect(&frames, &scene, &cs).unwrap();
        assert_eq!((c.frames, c.grains, c.samples), (6, 160, 800));
        assert!(c.warnings.is_empty(), "{:?}", c.warnings);
        let w = &c.field.windows[0];
        assert_eq!(w.samples_in_time, 5);
        let mut checked = 0;
        for k in 0..c.field.grid.len() {
            if w.count[k] == 0 {
                continue;
            }
            // Each lattice row keeps its y, so a node's mean shear velocity is that of the
            // rows in its cell; rows sit at y = 1 + 0.25 j, tip at y = 1.
            let (ix, iy) = c.field.grid.coords(k);
            let yc = c.field.grid.y(iy);
            let rows: Vec<f64> = (0..8)
                .map(|j| 0.25 * j as f64)
                .filter(|y| crate::grid::node_index(*y, 0.5) == crate::grid::node_index(yc, 0.5))
                .collect();
            let expect = u0 + shear * (1.0 + rows.iter().sum::<f64>() / rows.len() as f64) - 1.0;
            assert!(
                (w.vx[k] - expect).abs() < 1e-12,
                "node ({ix},{iy}): {} vs {expect}",
                w.vx[k]
            );
            assert!(w.vy[k].abs() < 1e-12);
            checked += 1;
        }
        assert!(checked > 10);
    }

    #[test]
    fn a_plough_that_strays_from_its_speed_is_reported() {
        let mut scene = Scene {
            dt: 0.01,
            ..Scene::default()
        };
        scene.plough.speed = 5.0;
        let frames: Vec<Frame> = (0..3)
            .map(|n| frame(10 * n, &[[3.0, 3.0]], &[[1.0 + 0.1 * n as f64, 1.0]]))
            .collect();
        let cs = CollectSettings {
            h: 0.5,
            source: VelocitySource::Displacement,
            developing: false,
            region: None,
            from_time: None,
        };
        let c = collect(&frames, &scene, &cs).unwrap();
        assert!(
            c.warnings.iter().any(|w| w.contains("strays")),
            "{:?}",
            c.warnings
        );
    }
}
