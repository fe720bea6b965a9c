//! From dump frames to the binned field (docs/METHOD.md §4.1–4.2): the run is cut into parts of
//! consecutive frames, worked on in parallel; each part reads its frames one after another,
//! turns each consecutive pair into velocity samples (eq. 4.1) while both frames are in the
//! core's cache, and bins them; the parts' binners are merged in order. The plough (tip,
//! blade top, direct DEM force) is tracked frame by frame.
//!
//! Only samples in the plough frame's region of interest are binned: `--region`, else the
//! scene's `espm.region`, else each frame's simulation box seen from the plough's tip
//! (widened by two large diameters). A sample outside it (a stray grain) is counted, the
//! first named in a warning, and dropped, so the grid's extent follows the region, never a
//! far sample; the grid is then the smallest holding the occupied cells, as before.

use crate::dump::{Frame, SimBox};
use crate::grid::BinnedField;
use crate::grid::bin::{BinSettings, Binner, MAX_WINDOWS, Windows, extent};
use crate::kinematics::samples::{
    PloughState, Sample, SampleSettings, Samples, VelocitySource, frame_samples, pair_samples_into,
    plough_state,
};
use crate::scene::Scene;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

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
    /// Where frame `i` comes from, for messages (its file, when it has one).
    fn origin(&self, i: usize) -> String {
        format!("frame {i}")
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
    fn origin(&self, i: usize) -> String {
        let files: Vec<String> = self
            .frame_files(i)
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        files.join(", ")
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
    fn origin(&self, i: usize) -> String {
        self.src.origin(self.start + i)
    }
}

/// How frames are turned into a binned field.
#[derive(Debug, Clone)]
pub struct CollectSettings {
    pub h: f64,
    pub source: VelocitySource,
    /// Developing flow (windows of 15 large diameters of travel) instead of one window.
    pub developing: bool,
    /// The region of interest XMIN, XMAX, YMIN, YMAX in the plough frame (`--region`);
    /// `None`: the scene's `espm.region`, else the simulation box seen from the tip.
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

/// Parts of the run per thread: enough to share the work when a core is slowed, few enough
/// that the frames read twice (the one before each part) cost little.
const PARTS_PER_THREAD: usize = 2;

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
    let windows = window_plan(scene, cs, time(0), time(n - 1))?;
    let region = Region::of(cs, scene)?;
    let settings = BinSettings { h: cs.h, windows };
    let bar = crate::progress::bar(n as u64, "frames");
    let job = Job {
        src,
        ss: &ss,
        settings: &settings,
        region: &region,
        pairs: pairs_needed,
        time: &time,
        bar: &bar,
        failed: AtomicBool::new(false),
    };
    // Frame 0 is read by the part that starts after it (with a single frame, a part of no
    // frames), while the other parts read theirs.
    let mut ranges = split(1..n, PARTS_PER_THREAD * rayon::current_num_threads());
    if ranges.is_empty() {
        ranges.push(1..1);
    }
    let parts = ranges
        .into_par_iter()
        .map(|range| job.run(range))
        .collect::<Vec<_>>();
    let (mut binner, mut first): (Option<Binner>, _) = (None, None);
    let mut plough = Vec::with_capacity(n);
    let mut counts = (0u64, 0usize, 0usize);
    let mut strays = Strays::default();
    // The first part (in time order) that failed names its error; others may have stopped
    // early because of it (`None`).
    for part in parts {
        let Some(part) = part? else {
            continue;
        };
        if let Some(f) = part.first {
            // Frame 0 alone, binned before every pair as it always was.
            binner = f.alone;
            first = Some((f.grains, f.depth));
        }
        // The first binner is the start of the sums, not merged into an empty one: the same
        // sums (0 + x = x), one pass over the cells fewer.
        binner = Some(match binner {
            Some(b) => b.merge(part.binner)?,
            None => part.binner,
        });
        plough.extend(part.plough);
        let c = part.counts;
        counts = (counts.0 + c.0, counts.1 + c.1, counts.2 + c.2);
        strays = strays.then(part.strays);
    }
    let ((grains, depth), binner) = first.zip(binner).expect("the first part reads frame 0");
    bar.finish_and_clear();
    let mut warnings = Vec::new();
    warnings.extend(strays.warning(src, &region, pairs_needed));
    if counts.1 > 0 {
        warnings.push(format!(
            "{} grain displacements between frames exceeded the grain's diameter: the dump interval is too long for eq. 4.1. Dump more often (dem.dump_every, the deck's dump interval), or use the dumps' own vx, vy with --dump-velocities",
            counts.1
        ));
    }
    if counts.2 > 0 {
        warnings.push(format!(
            "{} grains had no partner in the next frame (lost or inserted atoms): their samples are missing from those frame pairs. If the count is large, check the engine's log for lost atoms, or start after the insertion with --from-time",
            counts.2
        ));
    }
    warnings.extend(check_tip(&plough, scene, cs.h));
    Ok(Collected {
        field: binner.finish(depth)?,
        plough,
        grains,
        frames: n,
        samples: counts.0,
        warnings,
    })
}

/// The plough frame's region of interest: given (by a knob, named), or each frame's box
/// seen from the tip.
#[derive(Debug, Clone)]
enum Region {
    Given {
        bounds: [f64; 4],
        knob: &'static str,
    },
    /// The simulation box widened by `margin` on every side.
    Box { margin: f64 },
}

impl Region {
    /// `--region`, else `espm.region`, else the box widened by two large diameters (atoms
    /// stand a little outside a periodic box between re-neighbourings); a given region must
    /// be finite with XMIN < XMAX and YMIN < YMAX.
    fn of(cs: &CollectSettings, scene: &Scene) -> anyhow::Result<Region> {
        let given = match (cs.region, scene.espm.region) {
            (Some(r), _) => Some((r, "--region")),
            (None, Some(r)) => Some((r, "espm.region")),
            (None, None) => None,
        };
        let Some((bounds, knob)) = given else {
            return Ok(Region::Box {
                margin: 2.0 * scene.large_diameter(),
            });
        };
        crate::scene::check_region(&bounds).map_err(|m| anyhow::anyhow!("{knob}: {m}"))?;
        Ok(Region::Given { bounds, knob })
    }

    /// The region, in the plough frame, of a frame pair whose (mean) tip is `tip`.
    fn at(&self, sim_box: &SimBox, tip: [f64; 2], plane: crate::scene::Plane) -> [f64; 4] {
        match *self {
            Region::Given { bounds, .. } => bounds,
            Region::Box { margin } => {
                let (lo, hi) = sim_box.bounding_box();
                let v = plane.vertical_axis();
                [
                    lo[0] - margin - tip[0],
                    hi[0] + margin - tip[0],
                    lo[v] - margin - tip[1],
                    hi[v] + margin - tip[1],
                ]
            }
        }
    }

    fn describe(&self) -> String {
        match self {
            Region::Given { bounds, knob } => format!("{knob} {bounds:?}"),
            Region::Box { margin } => format!(
                "the simulation box seen from the plough's tip, widened by {margin}; set espm.region or --region to choose another"
            ),
        }
    }
}

/// Samples outside the region of interest, dropped: how many, and the first in time order
/// (atom id, frame index, X, Y).
#[derive(Debug, Clone, Copy, Default)]
struct Strays {
    count: u64,
    first: Option<(u64, usize, f64, f64)>,
}

impl Strays {
    /// Drops the samples of frame (pair ending at) `frame` outside `r`, counting them; the
    /// [`extent`] of those kept. One pass over the samples when none strays.
    fn drop_outside(
        &mut self,
        samples: &mut Vec<Sample>,
        r: [f64; 4],
        frame: usize,
    ) -> Option<[f64; 4]> {
        let e = extent(samples)?;
        let [x0, x1, y0, y1] = r;
        if e[0] >= x0 && e[1] <= x1 && e[2] >= y0 && e[3] <= y1 {
            return Some(e);
        }
        let inside = |s: &Sample| s.x >= x0 && s.x <= x1 && s.y >= y0 && s.y <= y1;
        if let Some(s) = samples.iter().find(|s| !inside(s)) {
            self.first.get_or_insert((s.id, frame, s.x, s.y));
        }
        let before = samples.len();
        samples.retain(inside);
        self.count += (before - samples.len()) as u64;
        extent(samples)
    }

    /// These strays followed by a later part's.
    fn then(self, later: Strays) -> Strays {
        Strays {
            count: self.count + later.count,
            first: self.first.or(later.first),
        }
    }

    /// The warning naming the first stray, when there is one.
    fn warning(&self, src: &dyn FrameSource, region: &Region, pairs: bool) -> Option<String> {
        let (id, i, x, y) = self.first?;
        let at = |i: usize| format!("timestep {} ({})", src.timestep(i), src.origin(i));
        let when = match (pairs, i) {
            (true, 1..) => format!("between {} and {}", at(i - 1), at(i)),
            _ => format!("at {}", at(i)),
        };
        Some(format!(
            "{} velocity samples lay outside the region of interest ({}) and were dropped; the first: atom id {id} at X = {x}, Y = {y} (plough frame) {when}. To keep them, widen --region (or espm.region) to hold that point",
            self.count,
            region.describe()
        ))
    }
}

/// `range` cut into at most `parts` consecutive ranges of sizes differing by one at most.
fn split(range: std::ops::Range<usize>, parts: usize) -> Vec<std::ops::Range<usize>> {
    let (len, parts) = (range.len(), parts.clamp(1, range.len().max(1)));
    (0..parts)
        .map(|k| range.start + k * len / parts..range.start + (k + 1) * len / parts)
        .filter(|r| !r.is_empty())
        .collect()
}

/// What every part of a run shares.
struct Job<'a> {
    src: &'a dyn FrameSource,
    ss: &'a SampleSettings,
    settings: &'a BinSettings,
    region: &'a Region,
    /// Whether samples come from pairs of frames (eq. 4.1) or from single frames.
    pairs: bool,
    time: &'a (dyn Fn(usize) -> f64 + Sync),
    bar: &'a indicatif::ProgressBar,
    /// Set when a part fails: the others stop at their next frame.
    failed: AtomicBool,
}

/// The binned samples of part of a run, the plough in each of its frames, the tally
/// (samples, long jumps, unpaired grains) and the samples dropped outside the region.
struct Part {
    binner: Binner,
    plough: Vec<PloughState>,
    counts: (u64, usize, usize),
    strays: Strays,
    /// What the part that starts after frame 0 learnt from it.
    first: Option<First>,
}

/// What frame 0 tells the run: its grains (plough and walls excluded), the out-of-plane depth
/// of its box (1 in 2D) and, for single-frame samples, its own samples binned alone.
struct First {
    grains: usize,
    depth: f64,
    alone: Option<Binner>,
}

impl Job<'_> {
    /// [`Job::part`], `None` when another part failed first; a failure stops the others.
    fn run(&self, range: std::ops::Range<usize>) -> anyhow::Result<Option<Part>> {
        let part = self.part(range);
        if part.is_err() {
            self.failed.store(true, Ordering::Relaxed);
        }
        part
    }

    /// Frames `range` read one after another, each paired with the one before it (read
    /// first) while both are still in this core's cache, sampled and binned in time order by
    /// the part's own binner; `None` when another part failed. The part that starts at frame
    /// 1 also reads frame 0 for what it tells the run ([`First`]). Parts are merged in order:
    /// the field is the same from run to run, even in round-off.
    fn part(&self, range: std::ops::Range<usize>) -> anyhow::Result<Option<Part>> {
        let mut part = Part {
            binner: Binner::new(self.settings.clone()),
            plough: Vec::with_capacity(range.len() + 1),
            counts: (0, 0, 0),
            strays: Strays::default(),
            first: None,
        };
        let before = match range.start {
            1 => Some(self.first(&mut part)?),
            _ if !self.pairs => None,
            i => {
                let f = self.src.read(i - 1)?;
                let p = plough_state(&f, self.ss)?;
                Some((f, p))
            }
        };
        let mut prev = before.filter(|_| self.pairs);
        let (mut frame, mut out) = (Frame::default(), Samples::default());
        for i in range {
            if self.failed.load(Ordering::Relaxed) {
                return Ok(None);
            }
            self.src.read_into(i, &mut frame)?;
            let plough = plough_state(&frame, self.ss)?;
            let plane = self.ss.plane;
            let region = match &mut prev {
                Some((a, pa)) => {
                    pair_samples_into(a, &frame, (pa, &plough), self.ss, &mut out)?;
                    let tip = [
                        0.5 * (pa.tip[0] + plough.tip[0]),
                        0.5 * (pa.tip[1] + plough.tip[1]),
                    ];
                    let region = self.region.at(&a.sim_box, tip, plane);
                    std::mem::swap(a, &mut frame);
                    *pa = plough;
                    region
                }
                None => {
                    out = frame_samples(&frame, &plough, self.ss)?;
                    self.region.at(&frame.sim_box, plough.tip, plane)
                }
            };
            let e = part.strays.drop_outside(&mut out.samples, region, i);
            let t = out.samples.first().map_or((self.time)(i), |x| x.t);
            part.binner.add_pair_within(i as u64, t, &out.samples, e)?;
            part.counts = tally(part.counts, &out);
            part.plough.push(plough);
            self.bar.inc(1);
        }
        Ok(Some(part))
    }
}

impl Job<'_> {
    /// Frame 0 and its plough, read into `part` (which starts at frame 1): [`First`], the
    /// plough's state first in its list, and for single-frame samples frame 0's own samples,
    /// tallied and binned alone.
    fn first(&self, part: &mut Part) -> anyhow::Result<(Frame, PloughState)> {
        let (src, ss) = (self.src, self.ss);
        let first = src.read(0)?;
        let depth = if ss.three_d {
            first.sim_box.length(ss.plane.normal_axis())
        } else {
            1.0
        };
        let grains = (0..first.len())
            .filter(|&k| first.kind[k] != ss.plough_type && !ss.wall_types.contains(&first.kind[k]))
            .count();
        let plough = plough_state(&first, ss)?;
        let alone = if self.pairs {
            None
        } else {
            let mut binner = Binner::new(self.settings.clone());
            let mut s = frame_samples(&first, &plough, ss)?;
            let r = self.region.at(&first.sim_box, plough.tip, ss.plane);
            let e = part.strays.drop_outside(&mut s.samples, r, 0);
            part.counts = tally(part.counts, &s);
            binner.add_pair_within(0, plough.t, &s.samples, e)?;
            Some(binner)
        };
        part.first = Some(First {
            grains,
            depth,
            alone,
        });
        part.plough.push(plough);
        self.bar.inc(1);
        Ok((first, plough))
    }
}

fn tally(c: (u64, usize, usize), s: &Samples) -> (u64, usize, usize) {
    (
        c.0 + s.samples.len() as u64,
        c.1 + s.long_jumps,
        c.2 + s.unpaired,
    )
}

/// One window, or windows of 15 large diameters of plough travel (paper §4.1); an error
/// when that makes more than [`MAX_WINDOWS`].
fn window_plan(scene: &Scene, cs: &CollectSettings, t0: f64, t1: f64) -> anyhow::Result<Windows> {
    let speed = scene.plough.speed;
    if !(cs.developing && speed > 0.0) {
        return Ok(Windows::steady(t0, t1));
    }
    let length = 15.0 * scene.large_diameter() / speed;
    Windows::developing(t0, t1, length).map_err(|count| {
        anyhow::anyhow!(
            "--developing: the run's {} time units in windows of {length} (15 large diameters of travel at plough.speed {speed}) would make {count} windows, more than {MAX_WINDOWS}: leave out frames (--from-time) or check dt and plough.speed",
            t1 - t0
        )
    })
}

/// The tip's mean speed over the run (0 for one frame).
fn mean_speed(plough: &[PloughState]) -> f64 {
    match (plough.first(), plough.last()) {
        (Some(a), Some(b)) if b.t > a.t => (b.tip[0] - a.tip[0]) / (b.t - a.t),
        _ => 0.0,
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
            "the plough's tip strays from x0 + v_c t (v_c = {v}, plough.speed) by {:.4} at timestep {} (more than h/2 = {}); over the run it moved at {:.6} on average. Set plough.speed to the tip's speed (`espm-post scene --from DUMPDIR` measures it), or leave out a start-up at another speed with --from-time",
            worst.0,
            worst.1,
            0.5 * h,
            mean_speed(plough)
        ));
    }
    if ymax - ymin > 0.5 * h {
        w.push(format!(
            "the plough's tip height varies by {:.4} over the run (more than h/2 = {}): the plough frame takes the tip per frame, but the depth of cut changes. Keep the frames at one depth (--from-time), or check that the plough's type (plough.type) holds only the plough's atoms",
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

    /// The default scene with dt = 0.01 and the plough at `speed`.
    fn scene_at(speed: f64) -> Scene {
        let mut scene = Scene {
            dt: 0.01,
            ..Scene::default()
        };
        scene.plough.speed = speed;
        scene
    }

    /// Eq. 4.1 samples in one window on a grid of h = 0.5, every frame kept.
    fn steady_by_displacement() -> CollectSettings {
        CollectSettings {
            h: 0.5,
            source: VelocitySource::Displacement,
            developing: false,
            region: None,
            from_time: None,
        }
    }

    /// A lattice in rigid translation plus simple shear, the plough moving at v_c: every node
    /// holds the imposed velocity averaged over the same samples.
    #[test]
    fn lattice_in_translation_and_shear_bins_to_the_imposed_field() {
        let scene = scene_at(1.0);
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
        let cs = steady_by_displacement();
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
    fn parts_cover_the_range_in_order_with_sizes_within_one() {
        for (len, parts) in [(1, 4), (3, 4), (4, 4), (99, 4), (100, 3), (7, 1), (0, 2)] {
            let ranges = split(1..1 + len, parts);
            assert_eq!(ranges.len(), parts.min(len));
            let mut next = 1;
            for r in &ranges {
                assert_eq!(r.start, next);
                next = r.end;
            }
            assert_eq!(next, 1 + len);
            let sizes: Vec<usize> = ranges.iter().map(|r| r.len()).collect();
            let (lo, hi) = (sizes.iter().min(), sizes.iter().max());
            assert!(hi.zip(lo).is_none_or(|(h, l)| h - l <= 1), "{sizes:?}");
        }
    }

    /// Frames in memory, one of which cannot be read.
    struct Failing(Vec<Frame>, usize);

    impl FrameSource for Failing {
        fn len(&self) -> usize {
            self.0.len()
        }
        fn timestep(&self, i: usize) -> u64 {
            self.0[i].timestep
        }
        fn read(&self, i: usize) -> anyhow::Result<Frame> {
            anyhow::ensure!(i != self.1, "frame {i} is bad");
            Ok(self.0[i].clone())
        }
    }

    #[test]
    fn a_frame_that_cannot_be_read_ends_the_run_with_its_error() {
        let scene = Scene {
            dt: 0.01,
            ..Scene::default()
        };
        let frames: Vec<Frame> = (0..40)
            .map(|n| frame(10 * n, &[[3.0, 3.0]], &[[1.0, 1.0]]))
            .collect();
        let cs = steady_by_displacement();
        for bad in [0, 1, 17, 39] {
            let err = collect(&Failing(frames.clone(), bad), &scene, &cs).unwrap_err();
            assert_eq!(err.to_string(), format!("frame {bad} is bad"));
        }
        assert!(collect(&Failing(frames, 40), &scene, &cs).is_ok());
    }

    #[test]
    fn a_plough_that_strays_from_its_speed_is_reported() {
        let scene = scene_at(5.0);
        let frames: Vec<Frame> = (0..3)
            .map(|n| frame(10 * n, &[[3.0, 3.0]], &[[1.0 + 0.1 * n as f64, 1.0]]))
            .collect();
        let cs = steady_by_displacement();
        let c = collect(&frames, &scene, &cs).unwrap();
        assert!(
            c.warnings.iter().any(|w| w.contains("strays")),
            "{:?}",
            c.warnings
        );
    }
}
