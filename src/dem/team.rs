//! A persistent team of threads for the DEM's steps: spawned once per call of
//! [`System::run`](super::System::run), each member owning a contiguous range of bodies in
//! each phase, members meeting at a spin-then-sleep [`Barrier`] between the phases of a step.
//!
//! Why not a rayon pass per phase: a step of the demo scene (~4000 grains) is ~150 µs of work
//! on one core, so each phase is tens of µs, and waking and joining pool workers for every
//! phase of every step cost a large share of what the second core brought. Here a phase ends
//! at a barrier that costs well under a µs when both cores are free.
//!
//! Inputs: the team size (1: the caller alone, no thread spawned) and a member function.
//! Outputs: the leader's (rank 0's) result. Shared arrays are handed to members as [`Raw`]
//! slices, written in disjoint ranges between barriers.

use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// How long a waiting member spins before it sleeps: longer than the imbalance of a phase
/// (a few µs of tens), far shorter than a scheduler's time slice.
const SPIN_TIME: Duration = Duration::from_micros(50);

/// A reusable barrier for a fixed team: spins (the waits between phases of a µs-scale step
/// are far shorter than a futex sleep and wake-up), then sleeps on a condition variable.
/// Sleeping matters on a loaded machine: a member whose partner was preempted frees its core,
/// where the scheduler can then run the partner, instead of spinning (or yielding, which
/// hands the core only to tasks queued on that same core) until the partner's core is given
/// back. A member that panics poisons it: every waiting or later member panics too, so that
/// the team's scope ends instead of hanging.
#[derive(Debug)]
pub struct Barrier {
    size: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
    poisoned: AtomicBool,
    /// Members asleep or about to sleep (changed under `lock`).
    sleepers: AtomicUsize,
    lock: Mutex<()>,
    wake: Condvar,
}

impl Barrier {
    pub fn new(size: usize) -> Barrier {
        Barrier {
            size,
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
            poisoned: AtomicBool::new(false),
            sleepers: AtomicUsize::new(0),
            lock: Mutex::new(()),
            wake: Condvar::new(),
        }
    }

    /// Returns once all `size` members have called it (at once with a team of one).
    pub fn wait(&self) {
        if self.size == 1 {
            return;
        }
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.size {
            self.arrived.store(0, Ordering::Relaxed);
            // SeqCst with the sleepers' count below: either a sleeper sees the new
            // generation before it sleeps, or this sees the sleeper and wakes it
            self.generation.fetch_add(1, Ordering::SeqCst);
            if self.sleepers.load(Ordering::SeqCst) > 0 {
                self.wake_all();
            }
            return;
        }
        let start = Instant::now();
        let mut rounds = 0u32;
        while self.generation.load(Ordering::Acquire) == generation {
            self.check_poison();
            rounds = rounds.wrapping_add(1);
            if rounds.is_multiple_of(64) && start.elapsed() >= SPIN_TIME {
                self.sleep(generation);
                return;
            }
            std::hint::spin_loop();
        }
    }

    /// Sleeps until the generation moves past `generation` (or the barrier is poisoned).
    fn sleep(&self, generation: usize) {
        let guard = self.lock.lock().unwrap_or_else(PoisonError::into_inner);
        self.sleepers.fetch_add(1, Ordering::SeqCst);
        let waiting = |_: &mut ()| {
            self.generation.load(Ordering::SeqCst) == generation
                && !self.poisoned.load(Ordering::SeqCst)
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

/// Sets the barrier's poison flag when its member unwinds.
struct PoisonOnPanic<'a>(&'a Barrier);

impl Drop for PoisonOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.poisoned.store(true, Ordering::SeqCst);
            self.0.wake_all();
        }
    }
}

/// One member's place in the team.
#[derive(Debug, Clone, Copy)]
pub struct Member<'a> {
    pub rank: usize,
    pub size: usize,
    pub barrier: &'a Barrier,
}

impl Member<'_> {
    pub fn is_leader(&self) -> bool {
        self.rank == 0
    }
}

/// Runs `work` on `size` members, the caller being rank 0 and `size − 1` scoped threads the
/// others; returns rank 0's result once every member has returned.
pub fn run<R>(size: usize, work: impl Fn(Member) -> R + Sync) -> R {
    let barrier = Barrier::new(size.max(1));
    let member = |rank| {
        let _guard = PoisonOnPanic(&barrier);
        work(Member {
            rank,
            size: barrier.size,
            barrier: &barrier,
        })
    };
    if barrier.size == 1 {
        return member(0);
    }
    std::thread::scope(|s| {
        for rank in 1..barrier.size {
            let member = &member;
            s.spawn(move || {
                member(rank);
            });
        }
        member(0)
    })
}

/// A slice shared by the team: a base pointer and a length, taken from an exclusive borrow
/// while no member holds any part of it. Between two barriers each element is either read by
/// any members or written by one, never both; callers of the `unsafe` accessors keep that.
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
    /// No other member reads or writes element `i` until the next barrier, and the slice it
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

/// A value of the leader's: written by the leader alone while every other member waits at a
/// barrier, read by any member otherwise.
#[derive(Debug)]
pub struct LeaderCell<T>(*mut T);

// SAFETY: members reach the value only through the `unsafe` accessors, under the rule above.
unsafe impl<T: Send + Sync> Sync for LeaderCell<T> {}

impl<T> LeaderCell<T> {
    pub fn new(value: &mut T) -> LeaderCell<T> {
        LeaderCell(value)
    }

    /// # Safety
    /// No member writes the value until the reference is dropped.
    pub unsafe fn get(&self) -> &T {
        // SAFETY: the pointer comes from a live exclusive borrow; nobody writes meanwhile.
        unsafe { &*self.0 }
    }

    /// # Safety
    /// Only the leader, while every other member waits at a barrier holding no reference.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get_mut(&self) -> &mut T {
        // SAFETY: per the contract, this is the only reference while it lives.
        unsafe { &mut *self.0 }
    }
}

/// Splits 0..n into `size` contiguous ranges of about equal `weight` (cumulative: `weight(b)`
/// is the weight of 0..b, non-decreasing, `weight(0) = 0`); range `rank`.
pub fn split(n: usize, size: usize, rank: usize, weight: impl Fn(usize) -> f64) -> Range<usize> {
    let total = weight(n);
    let cut = |k: usize| {
        if k >= size {
            return n;
        }
        let target = total * k as f64 / size as f64;
        // the first b with weight(b) ≥ target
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
    cut(rank)..cut(rank + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn members_meet_at_the_barrier_every_round() {
        let size = 3;
        let counter = AtomicUsize::new(0);
        let rounds = 200;
        let leader_sum = run(size, |m| {
            let mut seen = 0;
            for round in 0..rounds {
                counter.fetch_add(1, Ordering::Relaxed);
                m.barrier.wait();
                // everyone has added this round's count and no one the next one's
                seen += counter.load(Ordering::Relaxed);
                assert_eq!(counter.load(Ordering::Relaxed), size * (round + 1));
                m.barrier.wait();
            }
            seen
        });
        assert_eq!(leader_sum, size * rounds * (rounds + 1) / 2);
    }

    #[test]
    fn members_asleep_at_the_barrier_wake_for_a_late_one() {
        let size = 3;
        let counter = AtomicUsize::new(0);
        let rounds = 20;
        run(size, |m| {
            for round in 0..rounds {
                if m.rank == round % size {
                    // far longer than the spin: the others go to sleep
                    std::thread::sleep(Duration::from_millis(2));
                }
                counter.fetch_add(1, Ordering::Relaxed);
                m.barrier.wait();
                assert_eq!(counter.load(Ordering::Relaxed), size * (round + 1));
                m.barrier.wait();
            }
        });
    }

    #[test]
    fn a_team_of_one_runs_on_the_caller() {
        let caller = std::thread::current().id();
        let rank = run(1, |m| {
            m.barrier.wait();
            assert_eq!(std::thread::current().id(), caller);
            m.rank
        });
        assert_eq!(rank, 0);
    }

    #[test]
    fn a_panicking_member_ends_the_team_instead_of_hanging() {
        let r = std::panic::catch_unwind(|| {
            run(2, |m| {
                if m.rank == 1 {
                    panic!("member 1 fails");
                }
                m.barrier.wait();
            })
        });
        assert!(r.is_err());
    }

    #[test]
    fn ranges_split_by_weight_cover_everything_once() {
        let w = |b: usize| (b * b) as f64; // later items weigh more
        let parts: Vec<_> = (0..3).map(|k| split(100, 3, k, w)).collect();
        assert_eq!(parts[0].start, 0);
        assert_eq!(parts[2].end, 100);
        assert!(parts.windows(2).all(|p| p[0].end == p[1].start));
        assert!(parts[0].len() > parts[2].len());
        assert_eq!(split(0, 2, 1, |_| 0.0), 0..0);
    }
}
