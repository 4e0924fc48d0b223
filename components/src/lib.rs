//! Data and pure math of affcore.
//!
//! Everything here works on slices and plain structs, without a World, so
//! that the math can be tested and benchmarked on its own and reused by any
//! back-end (the ECS systems, the CLI, a GPU search that reads the same
//! contiguous neuron storage). The `ecs` feature adds the component types
//! that the systems crate schedules; this crate does no I/O.

pub mod affect;
pub mod affective_core;
pub mod clips;
pub mod decay;
#[cfg(feature = "ecs")]
pub mod ecs;
#[cfg(feature = "ecs")]
pub mod fault;
pub mod gwr;
pub mod joints;
pub mod media;
pub mod media_synth;
pub mod memory;
pub mod mood;
pub mod negotiation;
pub mod nico;
pub mod perception;
pub mod real;
pub mod respondents;
#[cfg(feature = "ecs")]
pub mod session;
pub mod stats;
pub mod synth;

pub use real::Real;
