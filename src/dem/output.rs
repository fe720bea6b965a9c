//! Dump output of the built-in DEM, through the same writer as every other dump
//! (`crate::dump::write`, LAMMPS style): one `dump.<step>.txt` per output step with the columns
//! `id type x y vx vy fx fy radius pressure` (the pressure of eq. 5.7, Σ_j F_n,ij / 2πr_i), and
//! `plough_force.txt` (`step time fx fy`, the force of the grains on the plough: the sum of fx,
//! fy over the driven discs), and `contacts.<step>.txt`: the contacts of the driven discs with
//! grains, in the layout of LIGGGHTS' `compute pair/gran/local pos id force`
//! (`crate::dump::contacts`; atom 1 the disc, the force that on the disc), from which the
//! pipeline splits the plough's force by side of the blade.
//!
//! During a run the files go through a [`Writer`]: a thread of its own writes each (atomically,
//! synced to disk), so that the DEM steps on while the disk syncs.
//!
//! Values are rounded before writing so that files stay small: positions to 1e-6 (absolute),
//! velocities, forces and pressures to 7 significant digits; radii exactly. The box is
//! [0, bed_length] × [min(0, lowest bottom), top] × [−0.5, 0.5] with boundary flags `ff fm pp`,
//! or `pp fm pp` when x is periodic (positions then wrapped into [0, bed_length), so that the
//! reader unwraps displacements across the boundary).

use super::DemError;
use super::system::System;
use crate::dump::contacts::{Contact, render};
use crate::dump::write::{Style, WriteError, box_flags, write_frame_part};
use crate::dump::{Boundary, Frame, SimBox};
use crate::util::fs::write_atomic;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{SyncSender, sync_channel};
use std::thread::JoinHandle;

/// The columns of every frame.
pub const COLUMNS: [&str; 10] = [
    "id", "type", "x", "y", "vx", "vy", "fx", "fy", "radius", "pressure",
];

/// `v` rounded to `digits` significant digits.
fn round_sig(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let scale = 10f64.powi(digits - 1 - v.abs().log10().floor() as i32);
    if !scale.is_finite() || scale == 0.0 {
        return v;
    }
    (v * scale).round() / scale
}

/// `v` rounded to a multiple of 1e-6.
fn round_fixed(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

/// The system's step `timestep` as a dump frame.
pub fn frame(sys: &System, timestep: u64, length: f64) -> Frame {
    let n = sys.len();
    let top = (0..n)
        .map(|i| sys.pos(i)[1] + sys.radius(i))
        .fold(0.0, f64::max);
    let bottom = (0..n)
        .map(|i| sys.pos(i)[1] - sys.radius(i))
        .fold(0.0, f64::min);
    let x_bound = match sys.config().period {
        Some(_) => (Boundary::Periodic, Boundary::Periodic),
        None => (Boundary::Fixed, Boundary::Fixed),
    };
    // wrapped positions rounded up to the period itself belong at 0
    let x_of = |i: usize| {
        let x = round_fixed(sys.pos(i)[0]);
        if sys.config().period == Some(x) {
            0.0
        } else {
            x
        }
    };
    let col = |f: &dyn Fn(usize) -> f64| (0..n).map(f).collect::<Vec<f64>>();
    Frame {
        timestep,
        sim_box: SimBox {
            lo: [0.0, bottom, -0.5],
            hi: [length, top, 0.5],
            tilt: None,
            boundary: [
                x_bound,
                (Boundary::Fixed, Boundary::ShrinkMin),
                (Boundary::Periodic, Boundary::Periodic),
            ],
        },
        columns: COLUMNS.iter().map(|c| c.to_string()).collect(),
        id: (0..n).map(|i| sys.id(i)).collect(),
        kind: (0..n).map(|i| sys.kind(i)).collect(),
        pos: [
            col(&x_of),
            col(&|i| round_fixed(sys.pos(i)[1])),
            vec![0.0; n],
        ],
        vel: Some([
            col(&|i| round_sig(sys.vel(i)[0], 7)),
            col(&|i| round_sig(sys.vel(i)[1], 7)),
            vec![0.0; n],
        ]),
        force: Some([
            col(&|i| round_sig(sys.force(i)[0], 7)),
            col(&|i| round_sig(sys.force(i)[1], 7)),
            vec![0.0; n],
        ]),
        radius: Some(col(&|i| sys.radius(i))),
        extra: vec![(
            "pressure".to_string(),
            col(&|i| round_sig(sys.pressure(i), 7)),
        )],
    }
}

/// The contacts of the driven discs with grains at the system's current step, positions and
/// forces rounded as in [`frame`].
pub fn contacts(sys: &System) -> Vec<Contact> {
    let at = |i: usize| {
        let p = sys.pos(i);
        [round_fixed(p[0]), round_fixed(p[1]), 0.0]
    };
    sys.driven_contacts()
        .into_iter()
        .map(|(disc, grain, f)| Contact {
            pos: [at(disc), at(grain)],
            id: [sys.id(disc), sys.id(grain)],
            force: [round_sig(f[0], 7), round_sig(f[1], 7), 0.0],
        })
        .collect()
}

/// The file of the plough's contacts at `frame`'s step, `dir/contacts.<timestep>.txt` with
/// `frame`'s box, and its text.
pub fn contacts_file(dir: &Path, sys: &System, frame: &Frame) -> (PathBuf, Vec<u8>) {
    let path = dir.join(format!("contacts.{}.txt", frame.timestep));
    let b = &frame.sim_box;
    let text = render(frame.timestep, b.lo, b.hi, &box_flags(b), &contacts(sys));
    (path, text.into_bytes())
}

/// Writes `frame` to `dir/dump.<timestep>.txt` (temporary name, then renamed).
pub fn write_dump(dir: &Path, frame: &Frame) -> Result<PathBuf, DemError> {
    let (path, bytes) = dump_file(dir, frame)?;
    write_atomic(&path, &bytes)?;
    Ok(path)
}

/// The file of `frame`, `dir/dump.<timestep>.txt`, and its text, its rows formatted in one
/// part per thread of the current rayon pool (the text does not depend on the parts).
pub fn dump_file(dir: &Path, frame: &Frame) -> Result<(PathBuf, Vec<u8>), DemError> {
    let path = dir.join(format!("dump.{}.txt", frame.timestep));
    let (n, parts) = (frame.len(), rayon::current_num_threads().max(1));
    let pieces: Vec<Result<Vec<u8>, WriteError>> = (0..parts)
        .into_par_iter()
        .map(|k| {
            let atoms = n * k / parts..n * (k + 1) / parts;
            let mut bytes = Vec::with_capacity(atoms.len() * 96 + 512);
            write_frame_part(&mut bytes, frame, Style::Lammps, atoms)?;
            Ok(bytes)
        })
        .collect();
    let mut bytes = Vec::with_capacity(n * 96 + 512);
    for piece in pieces {
        bytes.extend_from_slice(&piece.map_err(|e| DemError::Io {
            path: path.display().to_string(),
            source: std::io::Error::other(e.to_string()),
        })?);
    }
    Ok((path, bytes))
}

/// Files waiting for the [`Writer`]'s thread at most: a few frames' worth of memory.
const QUEUE: usize = 8;

/// A thread that writes the files handed to it, in order, each atomically and synced
/// (`write_atomic`: two fsyncs, about 5 ms a file on the benchmark machine's disk, 20% of a
/// paper-scene ploughing run's wall time when the DEM waited for them). After its first
/// error it writes nothing more; [`Writer::write`] or [`Writer::finish`] returns that error.
pub struct Writer {
    queue: Option<SyncSender<(PathBuf, Vec<u8>)>>,
    thread: Option<JoinHandle<Result<(), DemError>>>,
}

impl Writer {
    pub fn new() -> Writer {
        let (queue, files) = sync_channel::<(PathBuf, Vec<u8>)>(QUEUE);
        let thread = std::thread::spawn(move || {
            // ends at the first error, which closes the queue
            for (path, bytes) in files {
                write_atomic(&path, &bytes)?;
            }
            Ok(())
        });
        Writer {
            queue: Some(queue),
            thread: Some(thread),
        }
    }

    /// Queues `bytes` for `path` (waits while the queue is full); the writer's error once it
    /// has failed.
    pub fn write(&mut self, path: PathBuf, bytes: Vec<u8>) -> Result<(), DemError> {
        let sent = self.queue.as_ref().map(|q| q.send((path, bytes)));
        match sent {
            Some(Ok(())) => Ok(()),
            _ => self.join(),
        }
    }

    /// Waits until every queued file is written; the first error.
    pub fn finish(mut self) -> Result<(), DemError> {
        self.join()
    }

    fn join(&mut self) -> Result<(), DemError> {
        self.queue = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(panic)) => std::panic::resume_unwind(panic),
            None => Ok(()),
        }
    }
}

impl Default for Writer {
    fn default() -> Self {
        Writer::new()
    }
}

impl Drop for Writer {
    /// Waits for the queued files (an error of theirs is lost: call [`Writer::finish`]).
    fn drop(&mut self) {
        self.queue = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The plough's force history, `step time fx fy` per output step.
#[derive(Debug, Default)]
pub struct ForceLog {
    text: String,
    rows: usize,
}

impl ForceLog {
    pub fn new() -> ForceLog {
        ForceLog {
            text: "# force of the grains on the plough (sum over its discs), per unit width\n# step time fx fy\n"
                .to_string(),
            rows: 0,
        }
    }

    /// Adds one row; a non-finite force is an error.
    pub fn push(&mut self, step: u64, time: f64, f: [f64; 2]) -> Result<(), DemError> {
        if let Some(&v) = f.iter().find(|v| !v.is_finite()) {
            return Err(DemError::NonFinite {
                what: format!("plough force at step {step}"),
                value: v,
            });
        }
        self.text
            .push_str(&format!("{step} {time} {} {}\n", f[0], f[1]));
        self.rows += 1;
        Ok(())
    }

    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The file `dir/plough_force.txt` and its text.
    pub fn file(&self, dir: &Path) -> (PathBuf, Vec<u8>) {
        (dir.join("plough_force.txt"), self.text.clone().into_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_keeps_the_requested_digits() {
        assert_eq!(round_sig(1234.56789, 7), 1234.568);
        assert_eq!(round_sig(-0.000123456789, 3), -0.000123);
        assert_eq!(round_sig(0.0, 7), 0.0);
        assert_eq!(round_fixed(51.23456789), 51.234568);
    }

    #[test]
    fn the_writer_writes_in_order_and_returns_its_error() {
        let dir = tempfile::tempdir().unwrap();
        let mut w = Writer::new();
        for k in 0..20 {
            let path = dir.path().join(format!("f{k}"));
            w.write(path, format!("{k}\n").into_bytes()).unwrap();
        }
        w.finish().unwrap();
        for k in 0..20 {
            let text = std::fs::read_to_string(dir.path().join(format!("f{k}"))).unwrap();
            assert_eq!(text, format!("{k}\n"));
        }
        // a file where a directory should be: the write fails, and the failure comes back
        std::fs::write(dir.path().join("plain"), "x").unwrap();
        let mut w = Writer::new();
        let bad = dir.path().join("plain").join("f");
        let first = w.write(bad, b"y".to_vec());
        let later = (0..3 * QUEUE)
            .try_for_each(|k| w.write(dir.path().join(format!("g{k}")), b"z".to_vec()));
        assert!(first.is_err() || later.is_err() || w.finish().is_err());
    }

    #[test]
    fn a_non_finite_force_is_refused() {
        let mut log = ForceLog::new();
        assert!(log.push(0, 0.0, [1.0, f64::NAN]).is_err());
        assert_eq!(log.rows(), 0);
    }
}
