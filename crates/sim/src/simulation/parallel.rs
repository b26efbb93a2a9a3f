//! The parallel helpers: the thread pool, the blocks of robots a parallel phase is
//! cut into, and the hand-over of a run of steps to the pool's threads. Without the
//! `parallel` feature everything runs on the calling thread.

/// Fewest robots a thread takes at once in a parallel phase.
#[cfg(feature = "parallel")]
const MIN_BLOCK: usize = 4;

/// A part's own thread takes `1 / GUIDE` of what is left of its part at once (at
/// least [`MIN_BLOCK`]); the others take [`MIN_BLOCK`] robots at a time from its end.
/// So a thread takes few blocks, and a phase ends at most a few robots after its
/// first thread runs out of work (robots near walls and each other cost more, so
/// equal shares would not end together).
#[cfg(feature = "parallel")]
const GUIDE: usize = 8;

/// The simulation's thread pool, if it runs on more than one thread.
#[cfg(feature = "parallel")]
pub(super) type PoolRef = Option<std::sync::Arc<rayon::ThreadPool>>;
/// The simulation's thread pool: none without the `parallel` feature.
#[cfg(not(feature = "parallel"))]
pub(super) type PoolRef = Option<()>;

/// A pool of `threads` threads, or none for one thread (or without the `parallel`
/// feature).
pub(super) fn pool_of(threads: usize) -> PoolRef {
    #[cfg(feature = "parallel")]
    if threads > 1 {
        return rayon::ThreadPoolBuilder::new().num_threads(threads).build().ok().map(std::sync::Arc::new);
    }
    let _ = threads;
    None
}

/// Most parts a parallel phase's robots are split into (one per thread; with more
/// threads, threads share parts).
#[cfg(feature = "parallel")]
const MAX_PARTS: usize = 8;

/// Items `first..` of three slices, not taken yet.
#[cfg(feature = "parallel")]
struct Rest<'s, A, B, C> {
    first: usize,
    a: &'s mut [A],
    b: &'s mut [B],
    c: &'s mut [C],
}

#[cfg(feature = "parallel")]
impl<'s, A, B, C> Rest<'s, A, B, C> {
    /// Splits off the first `k` items (at most all).
    fn split_front(&mut self, k: usize) -> Rest<'s, A, B, C> {
        let k = k.min(self.a.len());
        let (a, ta) = std::mem::take(&mut self.a).split_at_mut(k);
        let (b, tb) = std::mem::take(&mut self.b).split_at_mut(k);
        let (c, tc) = std::mem::take(&mut self.c).split_at_mut(k);
        let first = self.first;
        *self = Rest { first: first + k, a: ta, b: tb, c: tc };
        Rest { first, a, b, c }
    }

    /// Splits off the last `k` items (at most all).
    fn split_back(&mut self, k: usize) -> Rest<'s, A, B, C> {
        let front = self.split_front(self.a.len() - k.min(self.a.len()));
        std::mem::replace(self, front)
    }
}

/// One thread's part of a phase's robots: those not taken yet. Aligned to a cache
/// line so the threads' locks do not share one.
#[cfg(feature = "parallel")]
#[repr(align(128))]
struct Part<T>(std::sync::Mutex<T>);

/// Runs `f(i, &mut a[i], &mut b[i], &mut c[i])` for every index, on the pool's
/// threads in contiguous blocks if there is a pool (the order of calls does not
/// matter: each call reads shared state only and writes its own items).
///
/// Each thread owns a contiguous part of the robots (the same every step, so their
/// data stays in that core's cache) and takes its blocks from the front; a thread
/// whose part is done takes blocks from the end of another's. Taken from one
/// shared cursor, a robot's block changed threads from step to step, and its
/// agent, state and move moved between the cores' caches, which cost 2 threads a
/// measurable part of their speed-up (paired runs of `wallfollow bench swarm`;
/// docs/performance.md has the current figures).
pub(super) fn par_zip3<A: Send, B: Send, C: Send>(
    pool: &PoolRef,
    threads: usize,
    a: &mut [A],
    b: &mut [B],
    c: &mut [C],
    f: &(dyn Fn(usize, &mut A, &mut B, &mut C) + Sync),
) {
    #[cfg(feature = "parallel")]
    if let Some(pool) = pool {
        let threads = threads.max(1);
        let n = a.len().min(b.len()).min(c.len());
        let parts = threads.min(MAX_PARTS);
        let mut rest = Rest { first: 0, a: &mut a[..n], b: &mut b[..n], c: &mut c[..n] };
        let split: [Part<Rest<'_, A, B, C>>; MAX_PARTS] = std::array::from_fn(|p| {
            let end = if p < parts { (p + 1) * n / parts } else { n };
            Part(std::sync::Mutex::new(rest.split_front(end - rest.first)))
        });
        let run = |blk: Rest<'_, A, B, C>| {
            for (k, ((x, y), z)) in blk.a.iter_mut().zip(blk.b.iter_mut()).zip(blk.c.iter_mut()).enumerate() {
                f(blk.first + k, x, y, z);
            }
        };
        let work = || {
            let me = rayon::current_thread_index().unwrap_or(0) % parts;
            let lock = |p: usize| split[p].0.lock().unwrap_or_else(|e| e.into_inner());
            loop {
                let blk = {
                    let mut part = lock(me);
                    let k = (part.a.len() / GUIDE).max(MIN_BLOCK);
                    part.split_front(k)
                };
                if blk.a.is_empty() {
                    break;
                }
                run(blk);
            }
            for q in (1..parts).map(|d| (me + d) % parts) {
                loop {
                    let blk = lock(q).split_back(MIN_BLOCK);
                    if blk.a.is_empty() {
                        break;
                    }
                    run(blk);
                }
            }
        };
        pool.scope(|scope| {
            for _ in 1..threads {
                scope.spawn(|_| work());
            }
            work();
        });
        return;
    }
    let _ = (pool, threads);
    for (i, ((x, y), z)) in a.iter_mut().zip(b.iter_mut()).zip(c.iter_mut()).enumerate() {
        f(i, x, y, z);
    }
}

/// Runs `work(state)` once, on the pool's first worker while the other workers stay
/// awake, taking the blocks of each parallel phase `work` pushes as soon as they are
/// pushed; without a pool, on this thread. Left to sleep between phases, a worker
/// was woken too late to take part in most phases (measured: see
/// docs/performance.md).
pub(super) fn with_workers_awake<T: Send>(pool: &PoolRef, state: &mut T, work: &(dyn Fn(&mut T) + Sync)) {
    #[cfg(feature = "parallel")]
    if let Some(pool) = pool {
        use std::sync::Mutex;
        use std::sync::atomic::{AtomicBool, Ordering};
        /// Tells the helpers the work is over, even if it panics.
        struct Done<'a>(&'a AtomicBool);
        impl Drop for Done<'_> {
            fn drop(&mut self) {
                self.0.store(true, Ordering::Release);
            }
        }
        let done = AtomicBool::new(false);
        let this = Mutex::new(state);
        pool.broadcast(|ctx| {
            if ctx.index() == 0 {
                let _done = Done(&done);
                let mut state = this.lock().unwrap_or_else(|e| e.into_inner());
                work(&mut state);
            } else {
                // nothing to take: let the system run another thread, if any
                // wants this core (more threads than cores), else come straight back
                while !done.load(Ordering::Acquire) {
                    if !matches!(rayon::yield_now(), Some(rayon::Yield::Executed)) {
                        std::thread::yield_now();
                    }
                }
            }
        });
        return;
    }
    let _ = pool;
    work(state);
}
