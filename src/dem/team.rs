//! A persistent team of threads for the DEM's steps, spawned once per call of
//! [`System::run`](super::System::run). A run is a sequence of phases; each phase's bodies
//! are cut into chunks, and any member may compute any chunk. Each member owns a segment of
//! every phase's chunks: it takes its own from the front (largest first), and when its
//! segment is empty it takes the others' from the back (smallest first). The member that
//! completes a phase's last chunk does the serial work between phases (a list build's
//! serial parts, the rebuild test) and opens the next phase.
//!
//! No member waits for another to *arrive*, only for the chunks of the open phase to be
//! done. On a machine shared with other jobs a member the scheduler preempts holds the team
//! up only for the one chunk it holds (and a waiting member sleeps after a short spin, so its
//! core can run that member); the rest of its segment is taken by the others, and a member
//! left without a core meanwhile lets the others run the whole step, phase after phase, as
//! one thread would. (The lock-step team this replaces met at a barrier two or three times a
//! step, so that a preempted member stopped its partner every step: two threads ran at
//! 0.52–0.56× one thread beside one other CPU-bound job.)
//!
//! Why not a rayon pass per phase: a step of the demo scene is ~150 µs of work on one core,
//! so each phase is tens of µs, and waking and joining pool workers for every phase of every
//! step cost a large share of what the second core brought.
//!
//! Inputs: the team size (1: the caller alone, no thread spawned), a chunk function and an
//! advance function. Results do not depend on who computes a chunk: a chunk writes only its
//! own bodies' state, and every sum over bodies is taken in a fixed order by the advance.

use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// How long a member with nothing to take spins before it sleeps: longer than the tail of a
/// phase (a few µs of tens), far shorter than a scheduler's time slice.
const SPIN_TIME: Duration = Duration::from_micros(50);

/// The cuts of a member's share of a phase into chunks, as fractions of the share: halves,
/// so the owner takes large chunks first and a member done early takes small ones from the
/// back (the phase's tail is at most 1/16 of a share).
const CUTS: [f64; 5] = [0.0, 0.5, 0.75, 0.875, 0.9375];

/// Chunks per member and phase.
pub const CHUNKS_PER_MEMBER: usize = CUTS.len();

/// The epoch once the run is over.
const FINISHED: u64 = u64::MAX;

/// One member's segment of the open phase's chunks, packed in a word: the phase's epoch
/// (its low 32 bits: a member would have to sleep through 2³² phases to take a chunk of the
/// wrong one), and the chunks not yet taken, `front..back` (16 bits each).
#[derive(Debug, Default)]
#[repr(align(128))]
struct Segment(AtomicU64);

fn pack(tag: u32, front: usize, back: usize) -> u64 {
    (u64::from(tag) << 32) | ((front as u64) << 16) | back as u64
}

fn unpack(word: u64) -> (u32, usize, usize) {
    (
        (word >> 32) as u32,
        ((word >> 16) & 0xffff) as usize,
        (word & 0xffff) as usize,
    )
}

/// The team's shared schedule: the open phase (its epoch), the members' segments of its
/// chunks, how many remain to be completed, and the sleeping of members with nothing to take.
/// A member that panics poisons it: every waiting or later member panics too, so that the
/// team's scope ends instead of hanging.
#[derive(Debug)]
struct Schedule {
    epoch: AtomicU64,
    segments: Vec<Segment>,
    /// Chunks of the open phase not yet completed.
    remaining: AtomicUsize,
    poisoned: AtomicBool,
    /// Members asleep or about to sleep (changed under `lock`).
    sleepers: AtomicUsize,
    lock: Mutex<()>,
    wake: Condvar,
}

impl Schedule {
    fn new(size: usize) -> Schedule {
        Schedule {
            epoch: AtomicU64::new(0),
            segments: (0..size).map(|_| Segment::default()).collect(),
            remaining: AtomicUsize::new(0),
            poisoned: AtomicBool::new(false),
            sleepers: AtomicUsize::new(0),
            lock: Mutex::new(()),
            wake: Condvar::new(),
        }
    }

    /// Opens epoch `epoch` with `chunks` chunks, member k's segment the k-th of `size` equal
    /// runs (or ends the run: `None`). Only while no chunk is held: before the members start,
    /// or by the member that completed the previous phase's last chunk.
    fn open(&self, epoch: u64, chunks: Option<usize>) {
        let next = match chunks {
            Some(c) => {
                let size = self.segments.len();
                assert!(c > 0 && c < 1 << 16, "{c} chunks in a phase; 1 to 65535");
                self.remaining.store(c, Ordering::Relaxed);
                for (k, s) in self.segments.iter().enumerate() {
                    let word = pack(epoch as u32, k * c / size, (k + 1) * c / size);
                    // Release: a member taking a chunk sees the serial work done before
                    s.0.store(word, Ordering::Release);
                }
                epoch
            }
            None => FINISHED,
        };
        // SeqCst with the sleepers' count: either a sleeper sees the new epoch before it
        // sleeps, or this sees the sleeper and wakes it
        self.epoch.store(next, Ordering::SeqCst);
        if self.sleepers.load(Ordering::SeqCst) > 0 {
            self.wake_all();
        }
    }

    /// A chunk of epoch `epoch` for member `rank`: its own segment's front, else another's
    /// back; `None` when every chunk is taken (or the epoch is past).
    fn take(&self, rank: usize, epoch: u64) -> Option<usize> {
        let size = self.segments.len();
        for s in 0..size {
            let (seg, own) = (&self.segments[(rank + s) % size].0, s == 0);
            let mut word = seg.load(Ordering::Acquire);
            loop {
                let (tag, front, back) = unpack(word);
                if tag != epoch as u32 || front >= back {
                    break;
                }
                let (next, chunk) = match own {
                    true => (pack(tag, front + 1, back), front),
                    false => (pack(tag, front, back - 1), back - 1),
                };
                match seg.compare_exchange_weak(word, next, Ordering::AcqRel, Ordering::Acquire) {
                    Ok(_) => return Some(chunk),
                    Err(w) => word = w,
                }
            }
        }
        None
    }

    /// Member `rank`'s loop until the run is over: takes chunks of the open phase and runs
    /// `chunk` on each; the member completing a phase's last one (the last to count its
    /// chunks done) runs `advance` and opens the phase it returns.
    fn serve(&self, rank: usize, chunk: &impl Fn(usize), advance: &impl Fn() -> Option<usize>) {
        loop {
            let epoch = self.epoch.load(Ordering::Acquire);
            if epoch == FINISHED {
                return;
            }
            let mut done = 0;
            while let Some(c) = self.take(rank, epoch) {
                chunk(c);
                done += 1;
            }
            // counted once the member finds nothing left to take (a member preempted with
            // completed chunks uncounted holds the phase up as long as one holding a chunk
            // would); AcqRel: the last to count sees every chunk's writes
            if done > 0 && self.remaining.fetch_sub(done, Ordering::AcqRel) == done {
                self.open(epoch + 1, advance());
            }
            self.wait_past(epoch);
        }
    }

    /// Returns once the epoch has moved past `epoch`: spins, then sleeps.
    fn wait_past(&self, epoch: u64) {
        let start = Instant::now();
        let mut rounds = 0u32;
        while self.epoch.load(Ordering::Acquire) == epoch {
            self.check_poison();
            rounds = rounds.wrapping_add(1);
            if rounds.is_multiple_of(64) && start.elapsed() >= SPIN_TIME {
                self.sleep(epoch);
                return;
            }
            std::hint::spin_loop();
        }
    }

    /// Sleeps until the epoch moves past `epoch` (or the schedule is poisoned).
    fn sleep(&self, epoch: u64) {
        let guard = self.lock.lock().unwrap_or_else(PoisonError::into_inner);
        self.sleepers.fetch_add(1, Ordering::SeqCst);
        let waiting = |_: &mut ()| {
            self.epoch.load(Ordering::SeqCst) == epoch && !self.poisoned.load(Ordering::SeqCst)
        };
        let guard = self
            .wake
            .wait_while(guard, waiting)
            .unwrap_or_else(PoisonError::into_inner);
        self.sleepers.fetch_sub(1, Ordering::SeqCst);
        drop(guard);
        self.check_poison();
    }

    fn wake_all(&self) {
        let _guard = self.lock.lock().unwrap_or_else(PoisonError::into_inner);
        self.wake.notify_all();
    }

    fn check_poison(&self) {
        assert!(
            !self.poisoned.load(Ordering::Relaxed),
            "another member of the DEM team panicked"
        );
    }
}

/// Sets the schedule's poison flag when its member unwinds.
struct PoisonOnPanic<'a>(&'a Schedule);

impl Drop for PoisonOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.poisoned.store(true, Ordering::SeqCst);
            self.0.wake_all();
        }
    }
}

/// Runs a sequence of phases on `size` members, the caller being rank 0 and `size − 1`
/// scoped threads the others. `advance` is called first by the caller alone, then by the
/// member completing each phase's last chunk, never while a chunk runs: it does the serial
/// work and returns the next phase's chunk count (`None`: the run is over). `chunk(c)` runs
/// chunk c of the open phase, on any member, concurrently with the phase's other chunks.
/// Returns once every member has returned.
pub fn run(size: usize, chunk: impl Fn(usize) + Sync, advance: impl Fn() -> Option<usize> + Sync) {
    let schedule = Schedule::new(size.max(1));
    let first = advance();
    if first.is_none() {
        return;
    }
    schedule.open(0, first);
    let member = |rank| {
        let _guard = PoisonOnPanic(&schedule);
        schedule.serve(rank, &chunk, &advance);
    };
    if size <= 1 {
        return member(0);
    }
    std::thread::scope(|s| {
        for rank in 1..size {
            let member = &member;
            s.spawn(move || member(rank));
        }
        member(0)
    })
}

/// A slice shared by the team: a base pointer and a length, taken from an exclusive borrow
/// while no member holds any part of it. In a phase each element is either read by any
/// chunks or written by one, never both; callers of the `unsafe` accessors keep that.
#[derive(Debug)]
pub struct Raw<E> {
    ptr: *mut E,
    len: usize,
}

impl<E> Clone for Raw<E> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<E> Copy for Raw<E> {}

// SAFETY: a Raw is a pointer to elements that members access under the discipline above;
// sending it to another thread is as safe as sending `&mut [E]` pieces of the slice.
unsafe impl<E: Send + Sync> Send for Raw<E> {}
unsafe impl<E: Send + Sync> Sync for Raw<E> {}

impl<E> Raw<E> {
    pub fn of(v: &mut [E]) -> Raw<E> {
        Raw {
            ptr: v.as_mut_ptr(),
            len: v.len(),
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The whole slice.
    ///
    /// # Safety
    /// No member writes any element of it until the reference is dropped, and the slice it
    /// was taken from is alive and not reallocated.
    pub unsafe fn all<'a>(self) -> &'a [E] {
        // SAFETY: per the contract, ptr..ptr+len is a live slice nobody writes meanwhile.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }

    /// Writes element `i`.
    ///
    /// # Safety
    /// No other member reads or writes element `i` in this phase, and the slice it
    /// was taken from is alive and not reallocated.
    #[inline(always)]
    pub unsafe fn set(self, i: usize, value: E) {
        assert!(i < self.len, "element {i} of {}", self.len);
        // SAFETY: in bounds (checked), and per the contract no one else touches it meanwhile.
        unsafe { self.ptr.add(i).write(value) }
    }

    /// Elements `r`, to write.
    ///
    /// # Safety
    /// No other member reads or writes any element of `r` until the reference is dropped, and
    /// the slice it was taken from is alive and not reallocated.
    pub unsafe fn part<'a>(self, r: Range<usize>) -> &'a mut [E] {
        assert!(
            r.start <= r.end && r.end <= self.len,
            "range {r:?} of {}",
            self.len
        );
        // SAFETY: in bounds (checked), and per the contract no one else touches r meanwhile.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.end - r.start) }
    }
}

/// A value of the serial work's: written only by an `advance` of [`run`] (when no chunk
/// runs), read by chunks.
#[derive(Debug)]
pub struct SerialCell<T>(*mut T);

// SAFETY: members reach the value only through the `unsafe` accessors, under the rule above.
unsafe impl<T: Send + Sync> Sync for SerialCell<T> {}

impl<T> SerialCell<T> {
    pub fn new(value: &mut T) -> SerialCell<T> {
        SerialCell(value)
    }

    /// # Safety
    /// No member writes the value until the reference is dropped.
    pub unsafe fn get(&self) -> &T {
        // SAFETY: the pointer comes from a live exclusive borrow; nobody writes meanwhile.
        unsafe { &*self.0 }
    }

    /// # Safety
    /// Only in `advance` (no chunk runs, so no other reference lives).
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get_mut(&self) -> &mut T {
        // SAFETY: per the contract, this is the only reference while it lives.
        unsafe { &mut *self.0 }
    }
}

/// The bounds of a phase's `size · CHUNKS_PER_MEMBER` chunks over bodies 0..n (chunk c is
/// `b[c]..b[c + 1]`): the members' shares of about equal `weight` (cumulative: `weight(b)` is
/// the weight of 0..b, non-decreasing, `weight(0) = 0`), each cut at `CUTS`.
pub fn chunk_bounds(n: usize, size: usize, weight: impl Fn(usize) -> f64) -> Vec<usize> {
    let total = weight(n);
    // the first b with weight(b) ≥ target
    let cut = |target: f64| {
        let (mut lo, mut hi) = (0, n);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if weight(mid) < target {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    };
    let shares = (0..size).flat_map(|k| CUTS.map(|f| (k as f64 + f) / size as f64));
    let mut bounds: Vec<usize> = shares.map(|f| cut(total * f)).collect();
    bounds.push(n);
    bounds
}

/// Chunk c's bodies, from [`chunk_bounds`].
pub fn chunk(bounds: &[usize], c: usize) -> Range<usize> {
    bounds[c]..bounds[c + 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts per phase what its chunks did, and checks that phases never overlap.
    struct Log {
        phases: usize,
        chunks: usize,
        phase: AtomicUsize,
        ran: Vec<AtomicUsize>,
        advancing: AtomicBool,
    }

    impl Log {
        fn new(phases: usize, chunks: usize) -> Log {
            Log {
                phases,
                chunks,
                phase: AtomicUsize::new(usize::MAX),
                ran: (0..phases * chunks).map(|_| AtomicUsize::new(0)).collect(),
                advancing: AtomicBool::new(false),
            }
        }

        fn chunk(&self, c: usize) {
            assert!(
                !self.advancing.load(Ordering::SeqCst),
                "a chunk ran in an advance"
            );
            let p = self.phase.load(Ordering::Relaxed);
            self.ran[p * self.chunks + c].fetch_add(1, Ordering::Relaxed);
        }

        /// The next phase, after checking that every chunk of this one ran once.
        fn advance(&self) -> Option<usize> {
            self.advancing.store(true, Ordering::SeqCst);
            let p = self.phase.load(Ordering::Relaxed).wrapping_add(1);
            if p > 0 {
                let done = &self.ran[(p - 1) * self.chunks..p * self.chunks];
                assert!(done.iter().all(|n| n.load(Ordering::Relaxed) == 1));
            }
            self.phase.store(p, Ordering::Relaxed);
            self.advancing.store(false, Ordering::SeqCst);
            (p < self.phases).then_some(self.chunks)
        }
    }

    #[test]
    fn every_chunk_of_every_phase_runs_once_and_phases_never_overlap() {
        let log = Log::new(500, 3 * CHUNKS_PER_MEMBER);
        run(3, |c| log.chunk(c), || log.advance());
        assert_eq!(log.phase.load(Ordering::Relaxed), 500);
        assert!(log.ran.iter().all(|n| n.load(Ordering::Relaxed) == 1));
    }

    /// A member that never gets a core (here: never started) leaves its segments to the
    /// others, which run every phase without it (a lock-step team would wait for it forever).
    #[test]
    fn a_member_absent_for_the_whole_run_leaves_its_chunks_to_the_others() {
        let log = Log::new(50, 2 * CHUNKS_PER_MEMBER);
        let schedule = Schedule::new(2);
        schedule.open(0, log.advance());
        schedule.serve(0, &|c| log.chunk(c), &|| log.advance());
        assert!(log.ran.iter().all(|n| n.load(Ordering::Relaxed) == 1));
        // late, it finds the run over
        schedule.serve(1, &|_| panic!("no chunk is left"), &|| None);
    }

    #[test]
    fn a_member_asleep_in_a_chunk_is_waited_for() {
        let log = Log::new(20, 2 * CHUNKS_PER_MEMBER);
        run(
            2,
            |c| {
                if c == 1 {
                    // far longer than the spin: the other member goes to sleep
                    std::thread::sleep(Duration::from_millis(2));
                }
                log.chunk(c)
            },
            || log.advance(),
        );
        assert!(log.ran.iter().all(|n| n.load(Ordering::Relaxed) == 1));
    }

    #[test]
    fn a_team_of_one_runs_on_the_caller() {
        let caller = std::thread::current().id();
        let log = Log::new(3, CHUNKS_PER_MEMBER);
        let chunk = |c| {
            assert_eq!(std::thread::current().id(), caller);
            log.chunk(c)
        };
        run(1, chunk, || log.advance());
        assert!(log.ran.iter().all(|n| n.load(Ordering::Relaxed) == 1));
    }

    #[test]
    fn a_panicking_chunk_ends_the_team_instead_of_hanging() {
        let log = Log::new(100, 2 * CHUNKS_PER_MEMBER);
        let r = std::panic::catch_unwind(|| {
            let chunk = |c| {
                let fails = log.phase.load(Ordering::Relaxed) == 5 && c == 3;
                assert!(!fails, "chunk 3 of phase 5 fails");
                log.chunk(c)
            };
            run(2, chunk, || log.advance())
        });
        assert!(r.is_err());
    }

    #[test]
    fn chunks_cover_everything_once_halving_each_share() {
        let w = |b: usize| (b * b) as f64; // later items weigh more
        let b = chunk_bounds(1000, 2, w);
        assert_eq!(b.len(), 2 * CHUNKS_PER_MEMBER + 1);
        assert_eq!((b[0], b[b.len() - 1]), (0, 1000));
        assert!(b.windows(2).all(|p| p[0] <= p[1]));
        let share = |k: usize| w(b[(k + 1) * CHUNKS_PER_MEMBER]) - w(b[k * CHUNKS_PER_MEMBER]);
        assert!((share(0) - share(1)).abs() < 0.01 * w(1000));
        let first = w(chunk(&b, 0).end) - w(chunk(&b, 0).start);
        assert!((first / share(0) - 0.5).abs() < 0.01);
        assert_eq!(
            chunk_bounds(0, 2, |_| 0.0),
            vec![0; 2 * CHUNKS_PER_MEMBER + 1]
        );
    }
}
