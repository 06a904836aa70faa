//! The batch's thread pool: persistent workers that spin briefly between steps, and a calling
//! thread that does its own share.
//!
//! Why not rayon's pool: an RL loop steps a batch every few hundred microseconds with a short
//! gap for the policy in between. Rayon's idle workers park and the calling thread blocks on
//! a latch, so every step paid two kernel wake-ups; on the 2-core development VM that was
//! 50–70 µs per step and the two threads together used 0.94 cores (measured with `perf stat`
//! on `benches/examples/profile_step.rs`). Here the workers spin for up to
//! [`SPIN_BEFORE_PARKING`] after each job (so back-to-back steps never sleep) and then park, so
//! an idle batch burns no core; the caller never hands its share off. Dispatching a job
//! allocates nothing.

use std::cell::UnsafeCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long an idle worker spins before parking.
pub const SPIN_BEFORE_PARKING: Duration = Duration::from_micros(500);

/// Most threads a batch may use.
pub const MAX_THREADS: usize = 64;

type Job = dyn Fn(usize) + Sync;

struct Shared {
    /// Bumped by the caller to start a job.
    epoch: AtomicU64,
    /// Workers still running the current job.
    remaining: AtomicUsize,
    /// The current job, written before `epoch` is bumped and read after it is seen.
    job: UnsafeCell<Option<*const Job>>,
    stop: AtomicBool,
    /// A job is running; a second caller meanwhile runs its whole job itself.
    busy: AtomicBool,
    panicked: AtomicBool,
    parked: AtomicUsize,
    lock: Mutex<()>,
    wake: Condvar,
    /// How long an idle worker spins before parking.
    spin: Duration,
}

// SAFETY: `job` is written only by the caller of `run` while no worker reads it (every worker
// finished the previous epoch), and published to the workers by the SeqCst bump of `epoch`.
unsafe impl Sync for Shared {}
unsafe impl Send for Shared {}

/// `threads − 1` workers plus the calling thread.
pub struct SpinPool {
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
}

impl SpinPool {
    /// A pool for `threads` threads in all (so `threads − 1` workers), 2 ≤ threads ≤ MAX_THREADS.
    pub fn new(threads: usize) -> std::io::Result<Self> {
        Self::with_spin(threads, SPIN_BEFORE_PARKING)
    }

    /// A pool whose idle workers spin for `spin` before parking: shorter where the pool
    /// shares its cores with other busy processes (the env server beside its trainers).
    pub fn with_spin(threads: usize, spin: Duration) -> std::io::Result<Self> {
        assert!((2..=MAX_THREADS).contains(&threads));
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            remaining: AtomicUsize::new(0),
            job: UnsafeCell::new(None),
            stop: AtomicBool::new(false),
            busy: AtomicBool::new(false),
            panicked: AtomicBool::new(false),
            parked: AtomicUsize::new(0),
            lock: Mutex::new(()),
            wake: Condvar::new(),
            spin,
        });
        let mut workers = Vec::with_capacity(threads - 1);
        for part in 1..threads {
            let sh = shared.clone();
            workers.push(
                std::thread::Builder::new().name(format!("wheelgym-batch-{part}")).spawn(move || worker(&sh, part))?,
            );
        }
        Ok(SpinPool { shared, workers })
    }

    /// Threads in all, the caller's included.
    pub fn threads(&self) -> usize {
        self.workers.len() + 1
    }

    /// Runs `job(part)` for every `part` in `0..threads()`: part 0 in the calling thread, the
    /// others on the workers; returns when all are done. A panic in a worker's part is
    /// re-raised here.
    ///
    /// A pool can be shared (`Arc<SpinPool>`) by several batches stepped from different threads,
    /// as the env server's sessions do: while one caller's job runs, another caller runs all
    /// parts of its own job in its own thread, so both progress and neither waits.
    pub fn run(&self, job: &(dyn Fn(usize) + Sync)) {
        let sh = &*self.shared;
        if sh.busy.swap(true, Ordering::Acquire) {
            for part in 0..self.threads() {
                job(part);
            }
            return;
        }
        struct Release<'a>(&'a AtomicBool);
        impl Drop for Release<'_> {
            fn drop(&mut self) {
                self.0.store(false, Ordering::Release);
            }
        }
        let _release = Release(&sh.busy);
        sh.remaining.store(self.workers.len(), Ordering::SeqCst);
        // SAFETY: every worker finished the previous epoch (`remaining` reached 0), so none reads
        // `job`; the lifetime is erased only until this function returns, after every worker
        // is done with it.
        unsafe {
            let erased: *const Job = std::mem::transmute::<*const (dyn Fn(usize) + Sync + '_), *const Job>(job);
            *sh.job.get() = Some(erased);
        }
        sh.epoch.fetch_add(1, Ordering::SeqCst);
        if sh.parked.load(Ordering::SeqCst) > 0 {
            let _guard = sh.lock.lock().unwrap_or_else(|e| e.into_inner());
            sh.wake.notify_all();
        }
        let own = catch_unwind(AssertUnwindSafe(|| job(0)));
        let mut spins = 0u32;
        while sh.remaining.load(Ordering::Acquire) != 0 {
            spins = spins.wrapping_add(1);
            if spins < 1 << 16 { std::hint::spin_loop() } else { std::thread::yield_now() }
        }
        // SAFETY: all workers are done with the job.
        unsafe { *sh.job.get() = None };
        if let Err(p) = own {
            std::panic::resume_unwind(p);
        }
        if sh.panicked.swap(false, Ordering::SeqCst) {
            panic!("a wheelgym batch worker panicked while stepping");
        }
    }
}

impl SpinPool {
    /// Splits `data` (covering `envs` envs) into contiguous chunks with `split(data, k) ->
    /// (first k envs, rest)`, and runs `f(first_env, chunk)` for every chunk in parallel, the
    /// caller's thread included. Allocation-free.
    ///
    /// Each thread owns an equal share of the envs, cut into chunks that halve in size
    /// (`Plan`), and steps them in order; a thread done with its own takes the chunks not
    /// yet taken of the others', smallest last. So a thread that runs slower (its caches cold
    /// after the trainer's own work between steps, or its core shared with another process)
    /// does fewer chunks instead of holding the others up, and the last chunk anyone waits for
    /// is a small one. Each env is stepped on its own, so which thread steps which chunk, and
    /// where the chunks are cut, changes no result.
    pub fn run_split<X: Send>(
        &self,
        data: X,
        envs: usize,
        split: impl Fn(X, usize) -> (X, X),
        f: impl Fn(usize, X) + Sync,
    ) {
        let threads = self.threads();
        let plan = Plan::new(envs, threads);
        let mut parts = Parts::new();
        let mut rest = Some(data);
        for i in 0..plan.count {
            let d = rest.take().expect("one part left per chunk");
            if i + 1 == plan.count {
                parts.set(i, d);
            } else {
                let (head, tail) = split(d, plan.starts[i + 1] - plan.starts[i]);
                parts.set(i, head);
                rest = Some(tail);
            }
        }
        if plan.count == 0 {
            // No envs: the job still runs once, on an empty part, as every caller expects.
            parts.set(0, rest.take().expect("the data"));
        }
        let count = plan.count.max(1);
        // Thread `t` owns the chunks `home[t]..home[t + 1]` and takes them in order (so each
        // thread steps the same envs step after step, warm in its caches); a thread done with
        // its own takes what is left of the others'.
        let home = |t: usize| if plan.count == 0 { usize::from(t >= threads) * count } else { plan.home[t] };
        let cursors: [AtomicUsize; MAX_THREADS] = std::array::from_fn(|t| AtomicUsize::new(home(t.min(threads))));
        self.run(&|thread| {
            for r in (0..threads).map(|j| (thread + j) % threads) {
                let end = home(r + 1);
                loop {
                    let i = cursors[r].fetch_add(1, Ordering::Relaxed);
                    if i >= end {
                        break;
                    }
                    // SAFETY: chunk `i` is taken exactly once, by the thread that drew `i`.
                    if let Some(p) = unsafe { parts.take(i) } {
                        f(plan.starts[i], p)
                    }
                }
            }
        });
    }
}

/// Most chunks one thread's share is cut into.
const CHUNKS_PER_THREAD: usize = 6;
/// Fewest envs in a chunk, but for the last one of a share (a smaller share is one chunk).
const MIN_CHUNK_ENVS: usize = 128;

/// How a split job is cut: thread `t`'s share is the chunks `home[t]..home[t + 1]`, chunk `i`
/// the envs `starts[i]..starts[i + 1]`.
///
/// Each thread gets an equal share of whole step groups ([`crate::tasks::STEP_GROUP`] envs;
/// only the batch's last chunk can end in a partial group). A share is cut into chunks of
/// half of what is left, down to [`MIN_CHUNK_ENVS`]: with 4096 envs on 2 threads each share
/// is 1024, 512, 256, 128 and 128 envs. The big chunks keep the per-chunk costs few; the small
/// ones last make the wait at the end short, since a thread only ever waits for the chunk
/// another thread is in.
#[derive(Debug)]
struct Plan {
    starts: [usize; MAX_THREADS + 1],
    home: [usize; MAX_THREADS + 1],
    count: usize,
}

impl Plan {
    fn new(envs: usize, threads: usize) -> Self {
        let g = crate::tasks::STEP_GROUP;
        let groups = envs.div_ceil(g);
        let min = MIN_CHUNK_ENVS.div_ceil(g).max(1);
        let most = (MAX_THREADS / threads).clamp(1, CHUNKS_PER_THREAD);
        let mut plan = Plan { starts: [0; MAX_THREADS + 1], home: [0; MAX_THREADS + 1], count: 0 };
        let mut k = 0;
        for t in 0..threads {
            plan.home[t] = k;
            let (mut at, hi) = (t * groups / threads, (t + 1) * groups / threads);
            let mut cut = 0;
            while at < hi {
                let left = hi - at;
                cut += 1;
                let take = if cut == most || left < 2 * min { left } else { left / 2 };
                at += take;
                k += 1;
                plan.starts[k] = (at * g).min(envs);
            }
        }
        plan.home[threads] = k;
        plan.count = k;
        plan
    }
}

fn worker(sh: &Shared, part: usize) {
    let mut seen = 0u64;
    loop {
        let start = Instant::now();
        let mut spins = 0u32;
        let epoch = loop {
            let e = sh.epoch.load(Ordering::SeqCst);
            if e != seen {
                break e;
            }
            if sh.stop.load(Ordering::SeqCst) {
                return;
            }
            spins = spins.wrapping_add(1);
            if !spins.is_multiple_of(256) || start.elapsed() < sh.spin {
                std::hint::spin_loop();
                continue;
            }
            let mut guard = sh.lock.lock().unwrap_or_else(|e| e.into_inner());
            sh.parked.fetch_add(1, Ordering::SeqCst);
            while sh.epoch.load(Ordering::SeqCst) == seen && !sh.stop.load(Ordering::SeqCst) {
                guard = sh.wake.wait(guard).unwrap_or_else(|e| e.into_inner());
            }
            sh.parked.fetch_sub(1, Ordering::SeqCst);
        };
        seen = epoch;
        // SAFETY: the caller published the job before bumping the epoch and keeps it alive
        // until `remaining` reaches 0.
        let job = unsafe { (*sh.job.get()).expect("a job is set for every epoch") };
        if catch_unwind(AssertUnwindSafe(|| unsafe { (*job)(part) })).is_err() {
            sh.panicked.store(true, Ordering::SeqCst);
        }
        sh.remaining.fetch_sub(1, Ordering::AcqRel);
    }
}

impl Drop for SpinPool {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        {
            let _guard = self.shared.lock.lock().unwrap_or_else(|e| e.into_inner());
            self.shared.wake.notify_all();
        }
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}

/// One part's data for each of up to [`MAX_THREADS`] parts, taken by the thread that runs it.
struct Parts<T>([UnsafeCell<Option<T>>; MAX_THREADS]);

// SAFETY: part `i` is taken by one thread only, once per run (the thread that drew `i`).
unsafe impl<T: Send> Sync for Parts<T> {}

impl<T> Default for Parts<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T> Parts<T> {
    /// Empty parts.
    pub fn new() -> Self {
        Parts(std::array::from_fn(|_| UnsafeCell::new(None)))
    }

    /// Sets part `i` (before the run).
    pub fn set(&mut self, i: usize, value: T) {
        *self.0[i].get_mut() = Some(value);
    }

    /// Takes part `i`.
    ///
    /// # Safety
    /// Only one thread may take part `i`, once per run.
    pub unsafe fn take(&self, i: usize) -> Option<T> {
        // SAFETY: see above: no other thread touches cell `i`.
        unsafe { (*self.0[i].get()).take() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_part_runs_once_per_job_and_idle_workers_park() {
        let pool = SpinPool::new(3).unwrap();
        let counts: Vec<AtomicUsize> = (0..3).map(|_| AtomicUsize::new(0)).collect();
        for round in 0..200 {
            pool.run(&|p| {
                counts[p].fetch_add(1, Ordering::Relaxed);
            });
            if round == 100 {
                std::thread::sleep(SPIN_BEFORE_PARKING * 4);
                assert_eq!(pool.shared.parked.load(Ordering::SeqCst), 2, "idle workers park");
            }
        }
        assert!(counts.iter().all(|c| c.load(Ordering::Relaxed) == 200));
    }

    #[test]
    fn a_plan_cuts_every_env_once_in_halving_chunks_of_whole_groups() {
        let g = crate::tasks::STEP_GROUP;
        let sizes = |p: &Plan| (0..p.count).map(|i| p.starts[i + 1] - p.starts[i]).collect::<Vec<_>>();
        let p = Plan::new(4096, 2);
        assert_eq!(sizes(&p), [1024, 512, 256, 128, 128, 1024, 512, 256, 128, 128]);
        assert_eq!(&p.home[..3], &[0, 5, 10]);
        assert_eq!(sizes(&Plan::new(256, 2)), [128, 128]);
        for threads in [2, 3, 5, 16, 64] {
            for envs in [1, 7, 8, 9, 100, 255, 1000, 1023, 4096, 4099, 100_000] {
                let p = Plan::new(envs, threads);
                let s = sizes(&p);
                assert_eq!(p.starts[0], 0);
                assert_eq!(s.iter().sum::<usize>(), envs, "{envs} envs on {threads} threads: {s:?}");
                assert!(p.count <= MAX_THREADS && s.iter().all(|&k| k > 0));
                assert!(s[..s.len() - 1].iter().all(|&k| k % g == 0), "{s:?}");
                assert_eq!((p.home[0], p.home[threads]), (0, p.count));
                assert!(p.home[..=threads].windows(2).all(|w| w[0] <= w[1]));
                // The shares differ by at most one group, and within a share no chunk is
                // bigger than the one before it but for a last chunk of leftovers.
                let share = |t: usize| p.starts[p.home[t + 1]] - p.starts[p.home[t]];
                let (lo, hi) = ((0..threads).map(share).min().unwrap(), (0..threads).map(share).max().unwrap());
                assert!(hi - lo <= g, "{envs} envs on {threads} threads: shares {lo}..{hi}");
                for t in 0..threads {
                    let own = &s[p.home[t]..p.home[t + 1]];
                    assert!(own.windows(2).all(|w| w[1] <= w[0] + g), "{own:?}");
                }
            }
        }
    }

    #[test]
    fn run_split_gives_every_env_to_one_chunk_at_its_own_index() {
        let pool = SpinPool::new(2).unwrap();
        for envs in [0, 1, 13, 4096, 5000] {
            let mut seen = vec![0u32; envs];
            pool.run_split(
                &mut seen[..],
                envs,
                |s, k| s.split_at_mut(k),
                |first, part| {
                    for (k, v) in part.iter_mut().enumerate() {
                        *v += (first + k) as u32 + 1;
                    }
                },
            );
            assert!(seen.iter().enumerate().all(|(i, &v)| v == i as u32 + 1), "{envs} envs");
        }
    }

    #[test]
    #[should_panic(expected = "worker panicked")]
    fn a_panicking_part_is_reported() {
        let pool = SpinPool::new(2).unwrap();
        pool.run(&|p| assert!(p == 0, "boom"));
    }
}
