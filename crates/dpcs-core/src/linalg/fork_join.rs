//! A second thread for one step: a persistent worker and [`Helper::join`], which runs one
//! closure on the worker and another on the caller and returns when both have finished (the
//! shape of `rayon::join`).
//!
//! **A late worker costs nothing.** The worker claims a job (a compare-and-swap on a counter)
//! before it touches it. A caller that finishes its own half while the job is still unclaimed
//! claims it itself and runs the worker's half too, so a worker whose core is busy elsewhere
//! (another process, a virtual CPU descheduled by its host) degrades the step to one thread
//! instead of stalling it; only a worker preempted in the middle of a half is waited for. Which
//! thread runs a half does not change its result.
//!
//! **Why not a thread pool.** The two-thread step forks and joins four times per step, and each
//! half lasts 5–25 µs; the fork must reach the other core in well under a microsecond. The worker
//! therefore waits by spinning on an atomic counter (a fork and its join cost one cache-line
//! round trip each way, ≈ 120 ns measured on the development machine), and only parks after
//! [`SPINS_BEFORE_PARK`] idle spins, so an idle workspace does not hold a core. A general pool's
//! job queue and sleep protocol cost more than the halves it would run.
//!
//! **Soundness.** The job is a type-erased pointer to a closure on the caller's stack. `join`
//! does not return, and does not unwind, before the job is either claimed back by the caller
//! (the worker then never reads it) or reported done by the worker (a guard does this in its
//! `Drop`), so every borrow the closure holds outlives its use, as in a scoped thread. A panic on
//! the worker is caught there and resumed on the caller.

use std::any::Any;
use std::cell::UnsafeCell;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

/// Waiting spins (each a `pause`) before a waiting thread starts yielding its core between
/// looks (tens of microseconds: longer than the serial stretches between forks).
const SPINS_BEFORE_YIELD: u32 = 1 << 14;

/// Idle looks of the worker (the spins, then about a millisecond of yields) before it parks.
const SPINS_BEFORE_PARK: u32 = SPINS_BEFORE_YIELD + 1024;

/// One look of a waiting loop: `pause` while `spins` is small, then give the core away, so that
/// more waiting threads than cores (several two-thread workspaces at once, a process limited to
/// one core) still make progress.
#[inline]
fn back_off(spins: u32) {
    if spins < SPINS_BEFORE_YIELD {
        std::hint::spin_loop();
    } else {
        std::thread::yield_now();
    }
}

/// A type-erased job: `run(data)`.
#[derive(Clone, Copy)]
struct Job {
    run: unsafe fn(*mut ()),
    data: *mut (),
}

/// State shared by the caller and the worker.
struct Shared {
    /// Jobs posted so far.
    posted: AtomicU64,
    /// Jobs claimed so far, by the worker (to run them) or by the caller (to run them itself);
    /// `posted ≤ claimed + 1`.
    claimed: AtomicU64,
    /// The last job the worker finished.
    done: AtomicU64,
    /// The job for the worker; written by the caller only while no job is open
    /// (`claimed == posted`), read by the worker only after it has claimed the job.
    job: UnsafeCell<Job>,
    /// A panic of the last job, taken by the caller after the join.
    panic: UnsafeCell<Option<Box<dyn Any + Send>>>,
    /// The worker is parked or about to park.
    parked: AtomicBool,
    /// The worker's thread is running: its start-up (which allocates the thread's name for the
    /// OS) is over.
    started: AtomicBool,
    quit: AtomicBool,
}

// SAFETY: `job` and `panic` are accessed by one thread at a time, handed over through the
// release/acquire pairs on `posted` (caller → worker) and `done` (worker → caller).
unsafe impl Sync for Shared {}
// SAFETY: as above; the raw pointer in `job` is only dereferenced during a `join`.
unsafe impl Send for Shared {}

/// One worker thread that [`Helper::join`] hands half of a step to.
pub(crate) struct Helper {
    shared: Arc<Shared>,
    worker: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for Helper {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Helper")
            .field("jobs", &self.shared.posted.load(Ordering::Relaxed))
            .finish()
    }
}

impl Helper {
    /// Starts the worker thread and returns once it runs; `None` if this process may run on
    /// fewer than two cores (the step would only take turns on one) or the system refuses a
    /// new thread.
    ///
    /// Waiting for the start keeps the thread's start-up out of the steps: the new thread
    /// allocates (the C string of its name, for the OS) before it runs any code of ours, and
    /// would otherwise do so whenever the scheduler first runs it, inside a step.
    pub fn new() -> Option<Self> {
        if std::thread::available_parallelism().map_or(true, |n| n.get() < 2) {
            return None;
        }
        Self::spawn()
    }

    /// Starts the worker whatever the number of cores (`None` if the system refuses a thread):
    /// on one core the two halves take turns, which the tests use to exercise the claim-back.
    fn spawn() -> Option<Self> {
        let shared = Arc::new(Shared {
            posted: AtomicU64::new(0),
            claimed: AtomicU64::new(0),
            done: AtomicU64::new(0),
            job: UnsafeCell::new(Job {
                run: noop,
                data: std::ptr::null_mut(),
            }),
            panic: UnsafeCell::new(None),
            parked: AtomicBool::new(false),
            started: AtomicBool::new(false),
            quit: AtomicBool::new(false),
        });
        let theirs = Arc::clone(&shared);
        let worker = std::thread::Builder::new()
            .name("dpcs-step".into())
            .spawn(move || work(&theirs))
            .ok()?;
        while !shared.started.load(Ordering::Acquire) {
            std::thread::yield_now();
        }
        Some(Self {
            shared,
            worker: Some(worker),
        })
    }

    /// Runs `b` on the worker and `a` here (and `b` here too if the worker has not started it
    /// by the time `a` is done); returns both results once both have finished. A panic in
    /// either is resumed here after both have finished.
    pub fn join<A, B, RA, RB>(&mut self, a: A, b: B) -> (RA, RB)
    where
        A: FnOnce() -> RA,
        B: FnOnce() -> RB + Send,
        RB: Send,
    {
        let mut slot: (Option<B>, Option<RB>) = (Some(b), None);
        let sh = &*self.shared;
        let seq = sh.posted.load(Ordering::Relaxed) + 1;
        // A panic left by a job whose join unwound from the caller's own half is stale.
        // SAFETY: no job is open, so the worker does not touch `panic`.
        drop(unsafe { (*sh.panic.get()).take() });
        // SAFETY: no job is open (every earlier join claimed its job back or waited for it to be
        // done), so nobody reads `job`; `slot` outlives the job because `Wait` below claims it
        // back or blocks until it is done.
        unsafe {
            *sh.job.get() = Job {
                run: trampoline::<B, RB>,
                data: (&mut slot as *mut (Option<B>, Option<RB>)).cast(),
            };
        }
        sh.posted.store(seq, Ordering::SeqCst);
        if sh.parked.load(Ordering::SeqCst) {
            if let Some(w) = &self.worker {
                w.thread().unpark();
            }
        }
        let (ra, ran_here) = {
            let mut wait = Wait {
                shared: sh,
                seq,
                claimed_back: false,
            };
            let ra = a();
            wait.settle();
            (ra, wait.claimed_back)
        };
        if ran_here {
            // The worker never saw the job: run its half here.
            // SAFETY: `slot` is the live `(Option<B>, Option<RB>)` of this call, and the worker
            // will not touch it (the job was claimed back).
            unsafe { trampoline::<B, RB>((&mut slot as *mut (Option<B>, Option<RB>)).cast()) };
        } else {
            // SAFETY: the worker has finished the job (`Wait` saw `done == seq`, acquire) and
            // touches `panic` only inside a job.
            if let Some(p) = unsafe { (*sh.panic.get()).take() } {
                resume_unwind(p);
            }
        }
        match slot.1.take() {
            Some(rb) => (ra, rb),
            None => unreachable!("the job finished without a result or a panic"),
        }
    }
}

impl Drop for Helper {
    fn drop(&mut self) {
        self.shared.quit.store(true, Ordering::SeqCst);
        if let Some(w) = self.worker.take() {
            w.thread().unpark();
            // The worker never panics outside a job (jobs are caught); nothing to report.
            let _ = w.join();
        }
    }
}

/// Settles job `seq`: claims it back if the worker has not claimed it, else waits until the
/// worker has finished it; in `Drop` too, so also while unwinding.
struct Wait<'a> {
    shared: &'a Shared,
    seq: u64,
    /// The caller claimed the job back (set by [`Wait::settle`]).
    claimed_back: bool,
}

impl Wait<'_> {
    fn settle(&mut self) {
        let sh = self.shared;
        if sh.done.load(Ordering::Acquire) >= self.seq || self.claimed_back {
            return;
        }
        self.claimed_back = sh
            .claimed
            .compare_exchange(self.seq - 1, self.seq, Ordering::AcqRel, Ordering::Acquire)
            .is_ok();
        if self.claimed_back {
            return;
        }
        let mut spins = 0u32;
        while sh.done.load(Ordering::Acquire) < self.seq {
            back_off(spins);
            spins = spins.saturating_add(1);
        }
    }
}

impl Drop for Wait<'_> {
    fn drop(&mut self) {
        self.settle();
    }
}

unsafe fn noop(_: *mut ()) {}

/// Runs the closure in the `(Option<B>, Option<RB>)` at `data` and stores its result there.
///
/// # Safety
/// `data` points to a live `(Option<B>, Option<RB>)` that no other thread touches meanwhile.
unsafe fn trampoline<B: FnOnce() -> RB, RB>(data: *mut ()) {
    // SAFETY: guaranteed by the caller (`Helper::join`).
    let slot = unsafe { &mut *data.cast::<(Option<B>, Option<RB>)>() };
    if let Some(b) = slot.0.take() {
        slot.1 = Some(b());
    }
}

/// The worker's loop: wait for a job (spin, then park), claim it, run it, report it done.
fn work(sh: &Shared) {
    sh.started.store(true, Ordering::Release);
    loop {
        let mut spins = 0u32;
        let mut seen = sh.claimed.load(Ordering::Acquire);
        while sh.posted.load(Ordering::Acquire) == seen {
            if sh.quit.load(Ordering::Acquire) {
                return;
            }
            if spins < SPINS_BEFORE_PARK {
                back_off(spins);
                spins += 1;
                continue;
            }
            // Announce the park, then look again: the caller stores `posted` before it reads
            // `parked` (both sequentially consistent), so one of us sees the other.
            sh.parked.store(true, Ordering::SeqCst);
            if sh.posted.load(Ordering::SeqCst) == seen && !sh.quit.load(Ordering::SeqCst) {
                std::thread::park();
            }
            sh.parked.store(false, Ordering::SeqCst);
            spins = 0;
            seen = sh.claimed.load(Ordering::Acquire);
        }
        let seq = seen + 1;
        if sh
            .claimed
            .compare_exchange(seen, seq, Ordering::AcqRel, Ordering::Acquire)
            .is_err()
        {
            // The caller claimed it back and runs it itself.
            continue;
        }
        // SAFETY: the caller wrote the job before storing `posted = seq` (acquired above) and
        // does not touch it until `done = seq`, since the worker holds the claim.
        let job = unsafe { *sh.job.get() };
        // SAFETY: `Helper::join` keeps the job's data alive until `done = seq`.
        if let Err(p) = catch_unwind(AssertUnwindSafe(|| unsafe { (job.run)(job.data) })) {
            // SAFETY: the caller reads `panic` only after `done = seq`.
            unsafe { *sh.panic.get() = Some(p) };
        }
        sh.done.store(seq, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn join_runs_both_halves_on_disjoint_borrows() {
        let mut h = Helper::spawn().unwrap();
        let mut x = vec![0u64; 1000];
        for round in 0..2000u64 {
            let (lo, hi) = x.split_at_mut(500);
            let (sa, sb) = h.join(
                || {
                    lo.iter_mut().for_each(|v| *v += round);
                    lo.iter().sum::<u64>()
                },
                || {
                    hi.iter_mut().for_each(|v| *v += 2 * round);
                    hi.iter().sum::<u64>()
                },
            );
            let tri = round * (round + 1) / 2;
            assert_eq!((sa, sb), (500 * tri, 1000 * tri));
        }
        assert!(x[..500].iter().all(|&v| v == 1999 * 2000 / 2));
        assert!(x[500..].iter().all(|&v| v == 1999 * 2000));
    }

    /// A worker that has parked (idle past its spins) wakes up for the next job and runs it.
    /// The caller's half waits for the worker's half to start, so only a woken worker lets this
    /// join return (a lost wake-up hangs the test instead of passing it).
    #[test]
    fn join_after_the_worker_parked_still_runs() {
        let mut h = Helper::spawn().unwrap();
        while !h.shared.parked.load(Ordering::SeqCst) {
            std::thread::yield_now();
        }
        let started = AtomicBool::new(false);
        let ((), name) = h.join(
            || {
                while !started.load(Ordering::SeqCst) {
                    std::hint::spin_loop();
                }
            },
            || {
                started.store(true, Ordering::SeqCst);
                std::thread::current().name().map(str::to_owned)
            },
        );
        assert_eq!(name.as_deref(), Some("dpcs-step"));
    }

    /// A helper is returned only once the worker thread runs, so its start-up (the OS name's
    /// allocation) cannot fall inside a later step.
    #[test]
    fn new_returns_once_the_worker_runs() {
        let h = Helper::spawn().unwrap();
        assert!(h.shared.started.load(Ordering::SeqCst));
    }

    /// Whoever runs the worker's half (the worker, or the caller that claimed it back because
    /// the worker had not started), each result is right and each half runs exactly once.
    #[test]
    fn every_half_runs_once_wherever_it_runs() {
        let mut h = Helper::spawn().unwrap();
        let runs = AtomicU64::new(0);
        let mut on_worker = 0;
        for round in 0..20_000u64 {
            let (a, (b, name)) = h.join(
                || round,
                || {
                    runs.fetch_add(1, Ordering::SeqCst);
                    (
                        round * 3,
                        std::thread::current().name() == Some("dpcs-step"),
                    )
                },
            );
            assert_eq!((a, b), (round, 3 * round));
            on_worker += usize::from(name);
        }
        assert_eq!(runs.load(Ordering::SeqCst), 20_000);
        println!("worker ran {on_worker} of 20000 halves, the caller the rest");
    }

    #[test]
    fn a_worker_panic_reaches_the_caller_after_both_halves_finished() {
        let mut h = Helper::spawn().unwrap();
        let finished = AtomicBool::new(false);
        let entered = AtomicBool::new(false);
        // The caller's half waits until the worker has entered its half, so the panic is the
        // worker's (the caller would run that half itself only after its own).
        let r = catch_unwind(AssertUnwindSafe(|| {
            h.join(
                || {
                    while !entered.load(Ordering::SeqCst) {
                        std::hint::spin_loop();
                    }
                    finished.store(true, Ordering::SeqCst);
                },
                || {
                    entered.store(true, Ordering::SeqCst);
                    panic!("worker half failed")
                },
            )
        }));
        let msg = r.unwrap_err();
        assert_eq!(msg.downcast_ref::<&str>(), Some(&"worker half failed"));
        assert!(finished.load(Ordering::SeqCst));
        // The helper still works afterwards.
        assert_eq!(h.join(|| 2, || 3), (2, 3));
    }

    /// Three callers with a helper each (six busy threads on two cores, or on one): the waiters
    /// yield, so every join completes and every sum is right.
    #[test]
    fn more_waiting_threads_than_cores_still_progress() {
        std::thread::scope(|s| {
            for caller in 0..3u64 {
                s.spawn(move || {
                    let mut h = Helper::spawn().unwrap();
                    for round in 0..300u64 {
                        let (a, b) = h.join(|| round + caller, || 2 * round);
                        assert_eq!(a + b, 3 * round + caller);
                    }
                });
            }
        });
    }
}
