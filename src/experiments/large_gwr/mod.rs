//! The large-scale GWR experiment: a plain GWR grown on 200-d synthetic
//! affect features to about a hundred thousand neurons with the batched
//! search, then a million fresh features labelled with their
//! best-matching units, on every back-end the machine has.
//!
//! The chosen back-end trains the network and labels every query; each
//! other usable back-end labels the first `compare` queries, so that its
//! throughput and its agreement with the CPU are measured on the same
//! network. Throughput counts 2 x dim floating-point operations per
//! query-neuron pair (the dot-product form's multiply-adds), so that the
//! figures compare with published batched nearest-neighbour kernels.

mod experiment;
mod report;
mod run;
mod spec;

pub use crate::backends::bench::cpu_name;
pub use experiment::LargeGwr;
pub use report::*;
use run::*;
pub use spec::*;
