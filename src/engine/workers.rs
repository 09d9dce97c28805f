//! Helper threads for the engine's element loops.
//!
//! A time step of the spleen makes two energy-and-gradient passes of about
//! 0.6 ms each, separated by a triangular solve. Splitting a pass across
//! cores pays only if the other core starts at once: a pool whose workers
//! sleep between passes (rayon's, after a few microseconds of spinning)
//! wakes them through the kernel, which on the 2-core test machine (a VM)
//! costs a good part of the pass, so rayon gained about 10 % where 40 % was
//! there to take (`examples/engine_figures`). These helpers instead *spin*
//! for 20 ms (`SPIN`) after each job — across the solve and from one step to the
//! next — and only then park. The price is a core kept busy while the
//! engine runs, so it is opt-in: [`set_threads`] (default 1, all loops on
//! the calling thread).
//!
//! Work is handed out in chunks claimed through an atomic counter; each
//! chunk's results go to its own slot, and callers sum slots in chunk order,
//! so results are bit-for-bit the same for any thread count.

use std::cell::UnsafeCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicUsize, Ordering::SeqCst};
use std::sync::{Condvar, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// How long an idle helper spins before parking.
const SPIN: Duration = Duration::from_millis(20);

/// Most helper threads (beyond the caller).
const MAX_HELPERS: usize = 15;

/// Threads an element loop may use, the caller included.
static THREADS: AtomicUsize = AtomicUsize::new(1);

/// Lets element loops use `n` threads (the calling thread and `n − 1`
/// spinning helpers, started on first use); `1` runs everything on the
/// calling thread. Clamped to `1..=16`.
pub fn set_threads(n: usize) {
    THREADS.store(n.clamp(1, MAX_HELPERS + 1), SeqCst);
}

/// Threads element loops use now.
pub fn threads() -> usize {
    THREADS.load(SeqCst)
}

/// One published loop: chunk `k` is `run(k)`, for `k < n`.
struct Job<'a> {
    run: &'a (dyn Fn(usize) + Sync),
    n: usize,
    next: AtomicUsize,
    /// Chunks not finished yet.
    pending: AtomicUsize,
    panicked: AtomicBool,
}

impl Job<'_> {
    /// Claims and runs chunks until none are left.
    fn work(&self) {
        loop {
            let k = self.next.fetch_add(1, SeqCst);
            if k >= self.n {
                return;
            }
            if catch_unwind(AssertUnwindSafe(|| (self.run)(k))).is_err() {
                self.panicked.store(true, SeqCst);
            }
            self.pending.fetch_sub(1, SeqCst);
        }
    }
}

struct Pool {
    /// The job being run (null when none). Points into the caller's stack;
    /// see [`for_each_chunk`] for why helpers never touch a finished one.
    current: AtomicPtr<Job<'static>>,
    /// Helpers that may be touching `current`.
    busy: AtomicUsize,
    started: Mutex<usize>,
    parked: Mutex<usize>,
    wake: Condvar,
    /// Serialises callers: one loop at a time uses the helpers.
    caller: Mutex<()>,
}

fn pool() -> &'static Pool {
    static POOL: OnceLock<Pool> = OnceLock::new();
    POOL.get_or_init(|| Pool {
        current: AtomicPtr::new(std::ptr::null_mut()),
        busy: AtomicUsize::new(0),
        started: Mutex::new(0),
        parked: Mutex::new(0),
        wake: Condvar::new(),
        caller: Mutex::new(()),
    })
}

fn helper_loop(pool: &'static Pool) {
    let mut idle_since = Instant::now();
    loop {
        let job = pool.current.load(SeqCst);
        if !job.is_null() {
            // Announce, then re-check: if the caller retracted the job
            // meanwhile, it either saw `busy` (and waits for us) or we see
            // the retraction here (and do not touch the job).
            pool.busy.fetch_add(1, SeqCst);
            if pool.current.load(SeqCst) == job {
                // SAFETY: the job is published and its caller waits for
                // `busy` to drop to zero before its stack frame ends.
                unsafe { &*job }.work();
            }
            pool.busy.fetch_sub(1, SeqCst);
            idle_since = Instant::now();
            continue;
        }
        if idle_since.elapsed() < SPIN {
            std::hint::spin_loop();
            continue;
        }
        let mut parked = pool.parked.lock().unwrap_or_else(|e| e.into_inner());
        *parked += 1;
        while pool.current.load(SeqCst).is_null() {
            parked = pool.wake.wait(parked).unwrap_or_else(|e| e.into_inner());
        }
        *parked -= 1;
        drop(parked);
        idle_since = Instant::now();
    }
}

/// Makes sure `n` helpers run.
fn ensure_helpers(pool: &'static Pool, n: usize) {
    let mut started = pool.started.lock().unwrap_or_else(|e| e.into_inner());
    while *started < n {
        let spawned = std::thread::Builder::new()
            .name(format!("keyhole-engine-{}", *started + 1))
            .spawn(move || helper_loop(pool));
        if spawned.is_err() {
            // No more threads: run with those there are.
            break;
        }
        *started += 1;
    }
}

/// Runs `run(k)` for every `k < n`, spread over [`threads`] threads;
/// returns when all have finished. Each `k` runs exactly once.
///
/// The job lives on this stack frame and is published to the helpers
/// through a pointer. Before returning, the pointer is retracted and the
/// helpers' `busy` count is awaited: a helper increments `busy` and then
/// re-reads the pointer, so (all operations sequentially consistent) it
/// either sees the retraction and leaves the job alone, or the caller sees
/// it busy and waits for it to finish.
pub fn for_each_chunk(n: usize, run: &(dyn Fn(usize) + Sync)) {
    let threads = threads();
    if threads <= 1 || n <= 1 {
        (0..n).for_each(run);
        return;
    }
    let pool = pool();
    // Another thread is using the helpers (e.g. two systems stepped from
    // two threads): run this loop alone rather than wait.
    let Ok(_guard) = pool.caller.try_lock() else {
        (0..n).for_each(run);
        return;
    };
    ensure_helpers(pool, threads - 1);
    let job = Job { run, n, next: AtomicUsize::new(0), pending: AtomicUsize::new(n), panicked: AtomicBool::new(false) };
    // SAFETY (lifetime erasure): the pointer is retracted, and no helper
    // holds it, before `job` goes out of scope (see above).
    let ptr = &job as *const Job<'_> as *mut Job<'static>;
    pool.current.store(ptr, SeqCst);
    if *pool.parked.lock().unwrap_or_else(|e| e.into_inner()) > 0 {
        pool.wake.notify_all();
    }
    job.work();
    while job.pending.load(SeqCst) > 0 {
        std::hint::spin_loop();
    }
    pool.current.store(std::ptr::null_mut(), SeqCst);
    while pool.busy.load(SeqCst) > 0 {
        std::hint::spin_loop();
    }
    if job.panicked.load(SeqCst) {
        panic!("an engine element loop panicked on a helper thread");
    }
}

/// A slice that chunk-parallel code writes disjointly: chunk `k` of
/// [`for_each_chunk`] may take `range(k)` and no one else does.
pub struct Disjoint<'a, T> {
    cells: &'a [UnsafeCell<T>],
}

// SAFETY: threads only ever get disjoint sub-slices (see `slice`).
unsafe impl<T: Send> Sync for Disjoint<'_, T> {}

impl<'a, T> Disjoint<'a, T> {
    pub fn new(slice: &'a mut [T]) -> Self {
        // SAFETY: `UnsafeCell<T>` has the layout of `T`, and the exclusive
        // borrow is held for `'a`.
        let cells = unsafe { &*(slice as *mut [T] as *const [UnsafeCell<T>]) };
        Self { cells }
    }

    /// The sub-slice `range`.
    ///
    /// # Safety
    /// No two live sub-slices may overlap (each chunk index of
    /// [`for_each_chunk`] runs once, so ranges computed from it are
    /// disjoint when the chunks are).
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn slice(&self, range: std::ops::Range<usize>) -> &mut [T] {
        let cells = &self.cells[range];
        // SAFETY: the caller guarantees exclusivity of `range`.
        unsafe { std::slice::from_raw_parts_mut(cells.as_ptr() as *mut T, cells.len()) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_chunk_runs_once_on_any_thread_count() {
        for threads in [1, 2, 3] {
            set_threads(threads);
            for round in 0..200 {
                let n = 1 + round % 17;
                let mut hits = vec![0usize; n];
                let slots = Disjoint::new(&mut hits);
                for_each_chunk(n, &|k| unsafe { slots.slice(k..k + 1) }[0] += 1);
                assert!(hits.iter().all(|&h| h == 1), "threads {threads}, n {n}: {hits:?}");
            }
        }
        set_threads(1);
    }
}
