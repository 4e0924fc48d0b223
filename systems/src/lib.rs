//! The systems of affcore and the phase sets that order them.
//!
//! One place, [`schedule`], owns all ordering: each tick's phases are one
//! chained set enum, with ambiguity detection set to error, so two systems
//! that touch the same data can never run in an unspecified order. Systems
//! are generic over the precision (`f32` for sessions, `f64` for golden
//! runs); parallelism comes from iterating many networks at once, never from
//! splitting one network over threads, so results do not depend on the
//! thread count.

/// Runs the closure `$body` on every item of `$query`, in parallel when the
/// query is large. The closure is expanded once per branch so that each
/// expansion takes its item type from its iterator.
macro_rules! for_each_network {
    ($query:ident, $body:expr) => {{
        if $query.iter().len() < $crate::gwr::PARALLEL_MIN_NETWORKS {
            $query.iter_mut().for_each($body);
        } else {
            $query.par_iter_mut().for_each($body);
        }
    }};
}

pub mod affect;
pub mod crowd;
pub mod gwr;
pub mod negotiation;
pub mod nico;
pub mod schedule;

pub use schedule::{
    AffectChunkSchedule, AffectSystems, CrowdSchedule, CrowdSystems, GwrStepSchedule, GwrSystems,
    NegotiationSchedule, NegotiationSystems, NicoSchedule, add_gwr_systems, affect_chunk_schedule,
    crowd_schedule, gwr_step_schedule, install_affect_schedules, negotiation_schedule,
    nico_schedule,
};
