//! The paper's model as data and pure math: perception, the affective
//! memory, the affective cores, mood, negotiation, the simulated
//! respondents, statistics, the media front ends and NICO's vocabulary.
//!
//! Everything here works on slices and plain structs, without a World, so
//! that the math can be tested and benchmarked on its own and reused by any
//! back-end (the ECS systems, the CLI, the Python package). The GWR family
//! it is built on is its own crate, `affcore-gwr`. The `ecs` feature adds
//! the component types that the systems crate schedules; this crate does no
//! I/O.

pub mod affect;
pub mod affective_core;
pub mod clips;
pub mod decay;
#[cfg(feature = "ecs")]
pub mod ecs;
pub mod fastmath;
#[cfg(feature = "ecs")]
pub mod fault;

pub mod joints;
pub mod media;
pub mod media_synth;
pub mod memory;
pub mod mood;
pub mod negotiation;
pub mod nico;
pub mod perception;
pub mod respondents;
#[cfg(feature = "ecs")]
pub mod session;
pub mod stats;
pub mod synth;
