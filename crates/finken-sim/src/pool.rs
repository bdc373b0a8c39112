//! A small pool of worker threads that live as long as the simulation, for the stages of a
//! step that split over copters. Starting threads anew for every stage of every step
//! (`std::thread::scope`) cost about 125 us each on this 2-core machine, more than a
//! 1,000-copter stage saved; waking a parked worker costs a few microseconds.
//!
//! [`Pool::run`] hands out task numbers `0..tasks` to the workers and the calling thread
//! and returns once every task has finished, so the job may borrow from the caller's stack.
//! Which thread runs which task varies from run to run; callers make each task write only
//! its own data, so results do not depend on it.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A job as the workers see it: its lifetime erased. [`Pool::run`] keeps the real one
/// alive until every worker has let go of it.
#[derive(Clone, Copy)]
struct Job(*const (dyn Fn(usize) + Sync));

// SAFETY: the pointee is `Sync` (a shared reference to it may be used from any thread),
// and `Pool::run` does not return before the workers are done with it.
unsafe impl Send for Job {}

struct State {
    /// The job of the current round and its number of tasks.
    job: Option<(Job, usize)>,
    /// Counts rounds, so that a worker runs each job once.
    round: u64,
    /// Workers still inside the current round.
    busy: usize,
    /// A task of the round panicked.
    panicked: bool,
    shutdown: bool,
}

struct Shared {
    state: Mutex<State>,
    /// Signals a new round or the shutdown to the workers.
    start: Condvar,
    /// Signals the end of a worker's part of a round to the caller.
    done: Condvar,
    /// The tasks of a round are cut into one block per thread, `[b t, b (t + 1))` with
    /// `b = ceil(tasks / threads)`; `next[t]` is the next task of block `t` to hand out.
    /// Each thread runs its own block first and then helps with the others, so that
    /// with even work a copter is handled by the same thread (and its data stays in that
    /// core's cache) from stage to stage and step to step.
    next: Vec<AtomicUsize>,
    /// Copies of `round` and `busy` that a thread may read without the lock, to wait a
    /// little by looking before it sleeps on a condition variable (the lock and the
    /// variables decide; these only delay the sleep).
    posted: AtomicU64,
    pending: AtomicUsize,
}

/// How long a thread looks for the next round, or for the workers to finish, before it
/// sleeps. Waking a sleeping thread took ~10-20 us here, and a step at 1,000 copters has
/// four parallel stages with short serial parts between them.
const SPIN: Duration = Duration::from_micros(30);

/// Looks at `busy` until it is false or [`SPIN`] has passed.
fn spin_while(busy: impl Fn() -> bool) {
    let start = Instant::now();
    while busy() && start.elapsed() < SPIN {
        std::hint::spin_loop();
    }
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // a panicking task is caught before it could poison the lock; recover anyway
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The block size of a round of `tasks`.
    fn block(&self, tasks: usize) -> usize {
        tasks.div_ceil(self.next.len()).max(1)
    }

    /// Runs tasks of `job` until none are left, those of block `me` first; false if one
    /// panicked.
    fn work(&self, me: usize, job: Job, tasks: usize) -> bool {
        let mut ok = true;
        let (threads, block) = (self.next.len(), self.block(tasks));
        for t in (0..threads).map(|i| (me + i) % threads) {
            let end = (block * (t + 1)).min(tasks);
            loop {
                let k = self.next[t].fetch_add(1, Ordering::Relaxed);
                if k >= end {
                    break;
                }
                // SAFETY: `Pool::run` keeps the job alive until `busy` is back to zero,
                // and this worker counts as busy until it returns from here.
                let f = unsafe { &*job.0 };
                ok &= std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(k))).is_ok();
            }
        }
        ok
    }
}

/// Worker threads for the parallel stages of a step.
pub struct Pool {
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for Pool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Pool({} threads)", self.threads())
    }
}

impl Pool {
    /// A pool of `threads` threads in all: the caller's and `threads - 1` workers. If the
    /// system refuses a thread, the pool has fewer (results are the same, only slower).
    pub fn new(threads: usize) -> Pool {
        let shared = Arc::new(Shared {
            next: (0..threads.max(1)).map(|_| AtomicUsize::new(0)).collect(),
            state: Mutex::new(State {
                job: None,
                round: 0,
                busy: 0,
                panicked: false,
                shutdown: false,
            }),
            start: Condvar::new(),
            done: Condvar::new(),
            posted: AtomicU64::new(0),
            pending: AtomicUsize::new(0),
        });
        let workers = (1..threads.max(1))
            .map_while(|i| {
                let shared = Arc::clone(&shared);
                std::thread::Builder::new()
                    .name(format!("finken-worker-{i}"))
                    .spawn(move || worker(i, &shared))
                    .ok()
            })
            .collect();
        Pool { shared, workers }
    }

    /// Threads that run tasks, the caller's included.
    pub fn threads(&self) -> usize {
        self.workers.len() + 1
    }

    /// Runs `f(k)` for every `k` in `0..tasks`, spread over the pool's threads and this
    /// one, and returns when all have finished. A panic in a task is re-raised here once
    /// every task is done.
    pub fn run(&self, tasks: usize, f: &(dyn Fn(usize) + Sync)) {
        if self.workers.is_empty() || tasks <= 1 {
            (0..tasks).for_each(f);
            return;
        }
        // SAFETY (of the workers' use): the pointer is valid until this function returns,
        // and it returns only after `busy` has come back to zero below.
        let job = Job(unsafe {
            std::mem::transmute::<*const (dyn Fn(usize) + Sync + '_), *const (dyn Fn(usize) + Sync)>(
                f as *const _,
            )
        });
        let sh = &*self.shared;
        let block = sh.block(tasks);
        for (t, next) in sh.next.iter().enumerate() {
            next.store(block * t, Ordering::Relaxed);
        }
        {
            let mut st = sh.lock();
            st.job = Some((job, tasks));
            st.round += 1;
            st.busy = self.workers.len();
            st.panicked = false;
            sh.pending.store(self.workers.len(), Ordering::Release);
            sh.posted.store(st.round, Ordering::Release);
        }
        sh.start.notify_all();
        let ok = sh.work(0, job, tasks);
        spin_while(|| sh.pending.load(Ordering::Acquire) > 0);
        let mut st = sh.lock();
        while st.busy > 0 {
            st = sh.done.wait(st).unwrap_or_else(PoisonError::into_inner);
        }
        st.job = None;
        let panicked = st.panicked || !ok;
        drop(st);
        if panicked {
            panic!("a task of a parallel stage panicked");
        }
    }
}

fn worker(me: usize, sh: &Shared) {
    let mut seen = 0u64;
    loop {
        spin_while(|| sh.posted.load(Ordering::Acquire) == seen);
        let (job, tasks) = {
            let mut st = sh.lock();
            loop {
                if st.shutdown {
                    return;
                }
                if st.round != seen
                    && let Some(j) = st.job
                {
                    seen = st.round;
                    break j;
                }
                st = sh.start.wait(st).unwrap_or_else(PoisonError::into_inner);
            }
        };
        let ok = sh.work(me, job, tasks);
        let mut st = sh.lock();
        st.panicked |= !ok;
        st.busy -= 1;
        sh.pending.fetch_sub(1, Ordering::Release);
        if st.busy == 0 {
            sh.done.notify_all();
        }
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        self.shared.lock().shutdown = true;
        self.shared.start.notify_all();
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_task_runs_once_and_the_job_may_borrow() {
        let pool = Pool::new(3);
        assert_eq!(pool.threads(), 3);
        for round in 0..200 {
            let counts: Vec<AtomicUsize> = (0..37).map(|_| AtomicUsize::new(0)).collect();
            pool.run(counts.len(), &|k| {
                counts[k].fetch_add(k + round, Ordering::Relaxed);
            });
            for (k, c) in counts.iter().enumerate() {
                assert_eq!(c.load(Ordering::Relaxed), k + round);
            }
        }
    }

    #[test]
    fn a_panicking_task_is_reported_and_the_pool_still_works() {
        let pool = Pool::new(2);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.run(8, &|k| {
                if k == 5 {
                    panic!("task 5");
                }
            })
        }));
        assert!(r.is_err());
        let n = AtomicUsize::new(0);
        pool.run(8, &|_| {
            n.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(n.load(Ordering::Relaxed), 8);
    }
}
