//! Best-matching-unit search: the two nearest neurons of a query.
//!
//! [`kernel`] is the sequential search the training steps use: one query
//! against a network's contiguous rows, with a SIMD path on x86-64
//! (`heads` keeps a narrow copy of every row's head for a first pass that
//! rules most rows out; the AVX2 and AVX-512 kernels sit in `wide` and
//! `pruned`). [`batch`] answers many queries at once, as a blocked
//! matrix product ([`packed`] holds the panels) followed by a scan of the
//! few candidates each query keeps; the batched search of the engine's GPU
//! back-end reads the same layout. Every path returns the same winners as
//! [`kernel::winners`] on the same rows, ties broken the same way.

pub mod batch;
pub(crate) mod heads;
pub mod kernel;
pub mod packed;
#[cfg(target_arch = "x86_64")]
mod pruned;
#[cfg(target_arch = "x86_64")]
mod wide;
