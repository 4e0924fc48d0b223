//! The one integration-test binary (one link instead of one per file).

mod affect;
mod batch;
mod cli;
mod common;
mod crowd;
mod ecs;
mod faults;
mod files;
mod golden;
mod gpu;
mod house;
mod large_gwr;
mod mccnn;
mod media;
mod negotiation;
mod nico;
mod options;
mod perception;
mod properties;
mod recording;
mod respondents;
mod sensitivity;
mod shaders;
mod stats;
mod study;
