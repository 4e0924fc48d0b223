//! The experiments a scenario runs on its trained networks, one module
//! each, in the order of the paper.
//!
//! - [`media`]: recorded clips through the MCCNN (the `[media]` section).
//! - [`mood`]: the robot's mood under each affective core (Section 4).
//! - [`pretrain`]: offline pre-training of the negotiation policy.
//! - [`study`]: the user study with simulated participants (Section 6).
//! - [`crowd`]: thousands of concurrent sessions, sharded across machines.
//! - [`large_gwr`]: a GWR grown to 100,000 neurons with the batched search.
//! - [`sensitivity`]: the experiments again under other readings of the
//!   paper's open choices.

pub mod crowd;
pub mod large_gwr;
pub mod media;
pub mod mood;
pub mod pretrain;
pub mod sensitivity;
pub mod study;
