//! A dump directory opened, read and binned once (docs/METHOD.md §4.1–4.2), then solved for any number
//! of settings: the one path from dumps to forces of the pipeline, `--sensitivity`, the
//! studies, the Appendix B check and the cross-check.
//!
//! Inputs: a [`DumpInput`] (directory, glob, whether a truncated last frame is skipped), the
//! scene, the [`CollectSettings`] and the sample settings (the plough frame from the scene by
//! default; the lab frame for an inclined plane). The dumps are read with only the columns the
//! samples need, trusting file names for the scan (see [`crate::dump::DumpSeries::pass`]).
//! Outputs: a [`BinnedRun`] (the binned field, the plough in every frame, the direct DEM force
//! per window, the blade's top, the warnings and the cost) and, per solve, a [`Solved`]: the
//! kinematics and kinetics of every window (each window solved once) and its
//! [`ForcesReport`].

use super::collect::{CollectSettings, Collected, collect_with};
use super::cpu::{Cost, measure};
use super::post::{
    Choices, PostInput, PostResult, SurfaceSource, solve_windows_with, write_outputs,
};
use super::report::{ForcesReport, Provenance};
use crate::dump::{DumpSeries, ReadOptions};
use crate::grid::Window;
use crate::kinematics::samples::{PloughState, SampleSettings};
use crate::kinematics::sides::{Sides, sides_by_step};
use crate::kinetics::Face;
use crate::kinetics::force::{DemForce, SideForce};
use crate::scene::Scene;
use crate::util::stats::{mean_var, median};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// Where the dumps are, and how to treat imperfect ones.
#[derive(Debug, Clone, PartialEq)]
pub struct DumpInput {
    pub dir: PathBuf,
    /// Read only the files matching this pattern (`*` and `?` wildcards).
    pub glob: Option<String>,
    /// Skip a truncated last frame (a running simulation) with a warning.
    pub allow_partial: bool,
}

impl DumpInput {
    /// Every dump of `dir`, a truncated frame an error.
    pub fn dir(dir: &Path) -> DumpInput {
        DumpInput {
            dir: dir.to_path_buf(),
            glob: None,
            allow_partial: false,
        }
    }
}

/// A dump directory binned on one grid.
#[derive(Debug)]
pub struct BinnedRun {
    pub input: DumpInput,
    pub series: DumpSeries,
    pub settings: CollectSettings,
    pub samples: SampleSettings,
    pub collected: Collected,
    /// The direct DEM force per window (`None`: no frame of it carries plough forces).
    pub dem: Vec<Option<DemForce>>,
    /// The plough's contact lists read (`crate::dump::contacts`) for the DEM force by side.
    pub contact_files: Vec<PathBuf>,
    /// The median height of the blade's top above the tip over the frames.
    pub blade_top: Option<f64>,
    /// Warnings of the reader, then of the binning.
    pub warnings: Vec<String>,
    /// CPU and wall seconds of opening, reading and binning.
    pub cost: Cost,
}

/// One solve of a binned run.
#[derive(Debug, Clone)]
pub struct Solved {
    pub result: PostResult,
    pub report: ForcesReport,
    /// CPU and wall seconds of smoothing, kinematics and kinetics.
    pub cost: Cost,
}

impl BinnedRun {
    /// Reads and bins the dumps of `input` in the plough frame of `scene`.
    pub fn open(input: &DumpInput, scene: &Scene, cs: &CollectSettings) -> anyhow::Result<Self> {
        Self::open_with(
            input,
            scene,
            cs,
            SampleSettings::from_scene(scene, cs.source),
        )
    }

    /// [`BinnedRun::open`] with given sample settings (e.g. the lab frame of a flow without
    /// plough).
    pub fn open_with(
        input: &DumpInput,
        scene: &Scene,
        cs: &CollectSettings,
        ss: SampleSettings,
    ) -> anyhow::Result<Self> {
        let (out, cost) = measure(|| -> anyhow::Result<_> {
            let opts = ReadOptions {
                allow_partial: input.allow_partial,
                wanted: ss.wanted(),
                trust_names: true,
            };
            // The plough's contact lists are looked for (every file of the directory opened)
            // while the dumps are read, not after.
            let (lists, read) = rayon::join(
                || contact_lists(&input.dir, &ss),
                || -> anyhow::Result<_> {
                    let mut series = DumpSeries::open(&input.dir, input.glob.as_deref(), opts)?;
                    let collected = series.pass(|s| collect_with(s, scene, cs, ss.clone()))?;
                    Ok((series, collected))
                },
            );
            let (series, collected) = read?;
            Ok((series, collected, lists?))
        });
        let (series, collected, lists) = out?;
        let mut warnings = series.warnings().to_vec();
        warnings.extend(collected.warnings.iter().cloned());
        let mut collected = collected;
        let face = Face::new(scene.plough.angle_deg);
        let (contact_files, gap) = attach_sides(&series, lists, &ss, &face, &mut collected.plough)?;
        warnings.extend(gap);
        let dem = collected
            .field
            .windows
            .iter()
            .map(|w| dem_force(&collected.plough, w, &face))
            .collect();
        let blade_top = median(collected.plough.iter().map(|p| p.blade_top).collect());
        Ok(BinnedRun {
            input: input.clone(),
            series,
            settings: cs.clone(),
            samples: ss,
            collected,
            dem,
            contact_files,
            blade_top,
            warnings,
            cost,
        })
    }

    /// The same frames binned again on a grid of spacing `h` (the series is not scanned again).
    pub fn rebin(&self, scene: &Scene, h: f64) -> anyhow::Result<Collected> {
        let cs = CollectSettings {
            h,
            ..self.settings.clone()
        };
        collect_with(&self.series, scene, &cs, self.samples.clone())
    }

    /// The input of the post-binning stages.
    pub fn post_input(&self) -> PostInput<'_> {
        PostInput {
            field: &self.collected.field,
            surface: SurfaceSource::SolidFraction,
            blade_top: self.blade_top,
            dem: self.dem.clone(),
        }
    }

    /// Time of the first and last frame binned.
    pub fn time_span(&self) -> (f64, f64) {
        let p = &self.collected.plough;
        (
            p.first().map_or(0.0, |p| p.t),
            p.last().map_or(0.0, |p| p.t),
        )
    }

    /// Which run this is, for its reports.
    pub fn provenance(&self) -> Provenance {
        Provenance::new(
            &self.input.dir,
            Some(self.time_span()),
            self.collected.frames,
        )
    }

    /// Smoothing, kinematics and kinetics of every window (once each) with `scene`'s
    /// `[espm]` settings and `choices`, and the report of the forces.
    pub fn solve(&self, scene: &Scene, choices: Choices) -> anyhow::Result<Solved> {
        self.solve_with(scene, choices, || ())
    }

    /// [`BinnedRun::solve`], calling `smoothed` as soon as the velocity is smoothed
    /// ([`solve_windows_with`]).
    pub fn solve_with(
        &self,
        scene: &Scene,
        choices: Choices,
        smoothed: impl FnOnce(),
    ) -> anyhow::Result<Solved> {
        let input = self.post_input();
        let (out, cost) = measure(|| -> anyhow::Result<_> {
            let result = solve_windows_with(&input, scene, choices, scene.espm.density, smoothed)?;
            let report =
                ForcesReport::new(&result, &input, scene, &self.warnings, self.provenance())?;
            Ok((result, report))
        });
        let (result, report) = out?;
        Ok(Solved {
            result,
            report,
            cost,
        })
    }
}

impl Solved {
    /// Writes `forces.json`, `fields.h5` and `fields.vti` into `out`, as one set.
    pub fn write(&self, out: &Path, scene: &Scene) -> anyhow::Result<Vec<PathBuf>> {
        let set = crate::util::fs::OutputSet::begin(out)?;
        let written = write_outputs(&set, &self.result, &self.report, scene, None)?;
        set.commit()?;
        Ok(written)
    }
}

/// The direct DEM force on the plough, Σ f over its atoms, averaged over the frames of a
/// window, with the standard error of that mean (frames taken as independent); and its parts
/// from the contacts on either side of the blade (`face`'s axes), over the frames that
/// have them.
pub fn dem_force(plough: &[PloughState], w: &Window, face: &Face) -> Option<DemForce> {
    let frames: Vec<&PloughState> = plough
        .iter()
        .filter(|p| p.t >= w.t_start && p.t <= w.t_end)
        .collect();
    let f: Vec<[f64; 2]> = frames.iter().filter_map(|p| p.force).collect();
    let sides: Vec<Sides> = frames.iter().filter_map(|p| p.sides).collect();
    let side = |of: fn(&Sides) -> Option<[f64; 2]>| {
        SideForce::of_frames(&sides.iter().filter_map(of).collect::<Vec<_>>(), face)
    };
    if f.is_empty() {
        return None;
    }
    let n = f.len() as f64;
    let stat = |c: usize| {
        let (m, var) = mean_var(&f.iter().map(|v| v[c]).collect::<Vec<_>>());
        (m, (var / n).sqrt())
    };
    let ((fx, sx), (fy, sy)) = (stat(0), stat(1));
    Some(DemForce {
        fx,
        fy,
        fx_stderr: sx,
        fy_stderr: sy,
        frames: f.len(),
        front: side(|s| Some(s.front)),
        back: side(|s| Some(s.back)),
        front_above_tip: side(|s| s.front_above_tip),
    })
}

/// The plough's contact lists in `dir` ([`crate::dump::contacts::read_dir`]); none in the lab
/// frame, which has no plough.
fn contact_lists(dir: &Path, ss: &SampleSettings) -> anyhow::Result<ContactLists> {
    if ss.lab_frame {
        return Ok(Vec::new());
    }
    Ok(crate::dump::contacts::read_dir(dir)?)
}

/// Contact lists by file, as [`crate::dump::contacts::read_dir`] reads them.
type ContactLists = Vec<(PathBuf, Vec<crate::dump::contacts::ContactFrame>)>;

/// The sides of the blade of every frame with a contact list in `lists`; the contact lists'
/// files, and a warning when front + back departs from the dumps' total by more than
/// round-off: the mean gap in F_x and in F_y as a fraction of the mean |F|, over the frames
/// that have both.
fn attach_sides(
    series: &DumpSeries,
    lists: ContactLists,
    ss: &SampleSettings,
    face: &Face,
    plough: &mut [PloughState],
) -> anyhow::Result<(Vec<PathBuf>, Option<String>)> {
    if lists.is_empty() {
        // No sides to find: the first frame, read again only for the plough's ids, is not.
        return Ok((Vec::new(), None));
    }
    let mut first = crate::dump::Frame::default();
    series.read(0, &mut first)?;
    let ids: HashSet<u64> = (0..first.len())
        .filter(|&k| first.kind[k] == ss.plough_type)
        .map(|k| first.id[k])
        .collect();
    let tips = plough.iter().map(|p| (p.timestep, p.tip[1])).collect();
    let sides = sides_by_step(&lists, &ids, ss.plane, face.normal(), &tips);
    let files = lists.into_iter().map(|(path, _)| path).collect();
    let (mut gap, mut size, mut n) = ([0.0; 2], 0.0, 0);
    for p in plough.iter_mut() {
        p.sides = sides.get(&p.timestep).copied();
        if let (Some(s), Some(f)) = (p.sides, p.force) {
            for c in 0..2 {
                gap[c] += s.front[c] + s.back[c] - f[c];
            }
            size += f[0].hypot(f[1]);
            n += 1;
        }
    }
    let rel = [gap[0] / size, gap[1] / size];
    let warning = (n > 0 && rel.iter().any(|r| r.abs() > SIDES_TOLERANCE)).then(|| {
        format!(
            "the plough's contact lists give front + back = total {:+.2}% (F_x) and {:+.2}% \
             (F_y) of the mean |F| of the dumps' force on the plough over {n} frames: \
             LIGGGHTS' compute pair/gran/local recomputes each contact force after the step, \
             with the grains' end-of-step velocities (docs/ENGINES.md, \"Contacts\")",
            100.0 * rel[0],
            100.0 * rel[1]
        )
    });
    Ok((files, warning))
}

/// The relative gap between front + back and the total beyond which it is not round-off (the
/// dumps write forces to 7 significant digits or more).
const SIDES_TOLERANCE: f64 = 1e-5;
