//! The systems of affcore and the phase sets that order them.
//!
//! One place, [`schedule`], owns all ordering: each tick's phases are one
//! chained set enum, with ambiguity detection set to error, so two systems
//! that touch the same data can never run in an unspecified order. Systems
//! are generic over the precision (`f32` for sessions, `f64` for golden
//! runs); parallelism comes from iterating many networks at once, never from
//! splitting one network over threads, so results do not depend on the
//! thread count.

/// Runs the closure `$body` on every item of `$query`, in parallel on the
/// current rayon pool when the query is large and the pool has more than
/// one thread (so `--threads`, and a benchmark's pool, decide). The items
/// are collected first and handed to rayon, whose work stealing evens out
/// networks and sessions of different sizes. The closure is expanded once
/// per branch so that each expansion takes its item type from its
/// iterator.
macro_rules! for_each_network {
    ($query:ident, $body:expr) => {{
        if $query.iter().len() < $crate::gwr::PARALLEL_MIN_NETWORKS
            || rayon::current_num_threads() < 2
        {
            $query.iter_mut().for_each($body);
        } else {
            use rayon::prelude::*;
            let items: Vec<_> = $query.iter_mut().collect();
            items.into_par_iter().for_each($body);
        }
    }};
}

pub mod affect;
pub mod gwr;
pub mod negotiation;
pub mod nico;
pub mod schedule;

pub use schedule::{
    GwrStepSchedule, GwrSystems, NicoSchedule, SessionSchedule, SessionSystems, add_gwr_systems,
    gwr_step_schedule, install_session_schedules, nico_schedule, session_schedule,
};
