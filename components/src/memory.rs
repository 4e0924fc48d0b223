//! The affective memory: one Gamma-GWR per user (K = 10; h_T 0.5, a_T 0.8,
//! max age 5) that learns, online, the two Perception-GWR winners (200-d
//! prototypes) of every chunk in which the user was perceived. It is the
//! robot's expectation of this user: noise and misclassifications in one
//! chunk move it little, a change that lasts moves it. Its read-out is the
//! mean arousal-valence of its neurons, each neuron's weight classified by
//! the MCCNN's output layer (the readout), as the authors' lab code reads an
//! affective memory. A memory belongs to the user, not to a session: it
//! carries over from one interaction to the next.

use crate::perception::Readout;
use affcore_gwr::Network;
use affcore_gwr::Real;

/// The memory's read-out: the mean over its neurons of the readout applied
/// to each neuron's weight (row 0).
pub fn memory_affect<F: Real>(memory: &Network<F>, readout: &Readout) -> [f64; 2] {
    #[cfg(target_arch = "x86_64")]
    if crate::fastmath::avx2() {
        // SAFETY: the running CPU has AVX2 (checked just above).
        return unsafe { memory_affect_avx2(memory, readout) };
    }
    memory_affect_inline(memory, readout)
}

/// [`memory_affect`] compiled for AVX2: the same additions in the same
/// order (Rust fuses none), eight chains in two vectors.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn memory_affect_avx2<F: Real>(memory: &Network<F>, readout: &Readout) -> [f64; 2] {
    memory_affect_inline(memory, readout)
}

#[inline(always)]
fn memory_affect_inline<F: Real>(memory: &Network<F>, readout: &Readout) -> [f64; 2] {
    let n = memory.len() as u32;
    let add = |s: [f64; 2], av: [f64; 2]| [s[0] + av[0], s[1] + av[1]];
    let mut sum = [0.0, 0.0];
    let mut i = 0;
    // Four neurons' readouts at a time, then added in neuron order.
    while i + 4 <= n {
        let w = |j: u32| memory.weight(i + j);
        sum = readout
            .apply_each([w(0), w(1), w(2), w(3)])
            .into_iter()
            .fold(sum, add);
        i += 4;
    }
    sum = (i..n).fold(sum, |s, i| add(s, readout.apply(memory.weight(i))));
    [sum[0] / n as f64, sum[1] / n as f64]
}
