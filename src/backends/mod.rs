//! The batched best-matching-unit search's back-ends: the CPU kernel on
//! rayon, the wgpu compute shaders, and `affcore gwr bench-bmu`.

pub mod bench;
pub mod bmu;
#[cfg(feature = "wgpu")]
pub mod gpu;
