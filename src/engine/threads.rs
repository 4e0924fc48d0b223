//! Thread pools: bevy's compute pool (parallel queries) and rayon's global
//! pool (data-parallel kernels), both sized once per process.

use bevy_tasks::{ComputeTaskPool, TaskPoolBuilder};

/// The most worker threads a run may ask for: more than the cores of most
/// machines, well short of where the system refuses new threads (a
/// 100,000-thread pool could not start: its spawn failed and aborted).
pub const MAX_THREADS: usize = 1024;

/// Refuses a thread count of 0 or past [`MAX_THREADS`]: the message says
/// the range (for `--threads` and Python's `threads=`).
pub fn check_threads(threads: usize) -> Result<usize, String> {
    if (1..=MAX_THREADS).contains(&threads) {
        Ok(threads)
    } else {
        Err(format!("must be 1 to {MAX_THREADS}"))
    }
}

/// Sizes both pools to `threads` (default: the available cores) and returns
/// the number in use. Only the first call in a process takes effect.
pub fn init_threads(threads: Option<usize>) -> usize {
    let n = threads
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    ComputeTaskPool::get_or_init(|| TaskPoolBuilder::new().num_threads(n).build());
    // Already initialised (a second call) is fine: the first size stays.
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global();
    ComputeTaskPool::get().thread_num()
}
