//! The parallel helpers: the thread pool, the blocks of robots a parallel phase is
//! cut into, and the hand-over of a run of steps to the pool's threads. Without the
//! `parallel` feature everything runs on the calling thread.

/// Blocks of robots per thread in a parallel phase. The threads take blocks one at
/// a time as they finish the last (robots near walls and each other cost more, so
/// equal shares would not end together): a phase ends at most one small block
/// after its first thread runs out of work. With 8 blocks per thread handed out
/// as rayon jobs, a thread waited half a block at the end of each phase on
/// average, and more jobs cost more to hand out; taking blocks from a shared
/// cursor costs one uncontended lock per block.
#[cfg(feature = "parallel")]
const CHUNKS_PER_THREAD: usize = 32;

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

/// Runs `f(i, &mut a[i], &mut b[i], &mut c[i])` for every index, on the pool's
/// threads in contiguous blocks if there is a pool (the order of calls does not
/// matter: each call reads shared state only and writes its own items).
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
        let per = a.len().div_ceil(CHUNKS_PER_THREAD * threads.max(1)).max(1);
        // the blocks, taken one at a time by whichever thread is free
        let blocks = std::sync::Mutex::new(
            a.chunks_mut(per).zip(b.chunks_mut(per)).zip(c.chunks_mut(per)).enumerate(),
        );
        let work = || {
            loop {
                let next = blocks.lock().unwrap_or_else(|e| e.into_inner()).next();
                let Some((blk, ((ba, bb), bc))) = next else { break };
                for (k, ((x, y), z)) in ba.iter_mut().zip(bb.iter_mut()).zip(bc.iter_mut()).enumerate() {
                    f(blk * per + k, x, y, z);
                }
            }
        };
        pool.scope(|scope| {
            for _ in 1..threads.max(1) {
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
