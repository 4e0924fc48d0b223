//! Thread pools: bevy's compute pool (parallel queries) and rayon's global
//! pool (data-parallel kernels), both sized once per process.

use bevy_tasks::{ComputeTaskPool, TaskPoolBuilder};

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
