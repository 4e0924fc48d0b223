//! The one integration-test binary (one link instead of one per file).

mod affect;
mod batch;
// The GWR's golden cases, defined once beside its own golden tests.
#[path = "../gwr/tests/cases.rs"]
mod cases;
mod cli;
mod common;
mod crowd;
mod ecs;
mod faults;
mod files;
mod golden;
mod gpu;
mod house;
mod imports;
mod large_gwr;
mod live;
#[cfg(feature = "serve")]
mod live_study;
mod mccnn;
mod media;
mod negotiation;
mod nico;
mod recording;
mod registry;
mod sensitivity;
mod shaders;
mod study;
