//! Thread control: run work on the global rayon pool (all cores, or `RAYON_NUM_THREADS`) or on
//! a pool of a chosen size, like scipy's `workers=`.

use crate::error::{Result, SphError};

/// Run `f` with `workers` threads: `None` or `Some(0)` uses the global pool, `Some(n)` a pool of
/// `n` threads. Results never depend on the number of threads.
pub fn with_workers<R: Send>(workers: Option<usize>, f: impl FnOnce() -> R + Send) -> Result<R> {
    match workers {
        None | Some(0) => Ok(f()),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| {
                SphError::invalid("workers", format!("cannot start {n} threads: {e}"))
            })?;
            Ok(pool.install(f))
        }
    }
}

/// Run `f` on a thread of the current rayon pool (at once where the caller is one), so that
/// the parallel loops it starts are shared out from there instead of each being handed to the
/// pool by a thread outside it, which then sleeps until the loop ends: a hydro run with
/// individual time steps starts tens of thousands of small loops, and with one thread those
/// hand-overs cost 8 % of the run (kernel time in `perf`).
pub fn on_worker<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    // a scope runs its body on the calling thread where that is a pool thread, else on one
    rayon::scope(|_| f())
}

/// `term(lane, item)` for every item in order, `lane` the item's index modulo `L` in chunks of
/// `L` (the tail from lane 0): per-lane partial sums that vectorise, in an order that depends
/// only on the items' order.
#[inline(always)]
pub fn by_lanes<T: Copy, const L: usize>(items: &[T], mut term: impl FnMut(usize, T)) {
    let chunks = items.chunks_exact(L);
    let tail = chunks.remainder();
    for c in chunks {
        for t in 0..L {
            term(t, c[t]);
        }
    }
    for (t, &e) in tail.iter().enumerate() {
        term(t, e);
    }
}

/// A raw pointer that may be shared between threads, for scatter writes to disjoint rows.
///
/// Each user must guarantee that no two threads write the same element.
#[derive(Clone, Copy)]
pub(crate) struct SharedMut<T>(pub *mut T);
// SAFETY: users write only disjoint elements (see each use).
unsafe impl<T> Send for SharedMut<T> {}
// SAFETY: as above.
unsafe impl<T> Sync for SharedMut<T> {}

impl<T> SharedMut<T> {
    /// The pointer (a method, so that closures capture the whole wrapper, not its field).
    #[inline(always)]
    pub fn get(&self) -> *mut T {
        self.0
    }
}

/// Run `body` compiled for AVX2 as well, where the CPU has it: the same operations in wider
/// registers (no fused multiply-add), so the results are bit for bit those of the plain build.
/// `body` and what it calls must be `#[inline(always)]` to be compiled into the AVX2 copy.
#[inline(always)]
pub fn with_avx2<R>(body: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2.
        return unsafe { avx2(body) };
    }
    body()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn avx2<R>(body: impl FnOnce() -> R) -> R {
    body()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    #[test]
    fn on_worker_runs_on_a_pool_thread_and_returns_the_result() {
        assert_eq!(rayon::current_thread_index(), None);
        let (index, sum) = on_worker(|| {
            let s: u64 = (0..1000u64).into_par_iter().sum();
            (rayon::current_thread_index(), s)
        });
        assert!(index.is_some());
        assert_eq!(sum, 499_500);
        // already on a pool thread: at once, on the same thread
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let (outer, inner) = pool.install(|| {
            let outer = rayon::current_thread_index();
            (outer, on_worker(rayon::current_thread_index))
        });
        assert_eq!(outer, inner);
        assert!(outer.is_some());
    }
}
