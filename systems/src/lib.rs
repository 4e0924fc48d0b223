//! The systems of affcore and the phase sets that order them.
//!
//! One place, [`schedule`], owns all ordering: each tick's phases are one
//! chained set enum, with ambiguity detection set to error, so two systems
//! that touch the same data can never run in an unspecified order. Systems
//! are generic over the precision (`f32` for sessions, `f64` for golden
//! runs); parallelism comes from iterating many networks at once, never from
//! splitting one network over threads, so results do not depend on the
//! thread count.

pub mod gwr;
pub mod schedule;

pub use schedule::{GwrStepSchedule, GwrSystems, add_gwr_systems, gwr_step_schedule};
