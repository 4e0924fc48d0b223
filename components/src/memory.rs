//! The affective memory: one Gamma-GWR per user (K = 10; h_T 0.5, a_T 0.8,
//! max age 5) that learns, online, the two Perception-GWR winners (200-d
//! prototypes) of every chunk in which the user was perceived. It is the
//! robot's expectation of this user: noise and misclassifications in one
//! chunk move it little, a change that lasts moves it. Its read-out is the
//! mean arousal-valence of its neurons, each neuron's weight classified by
//! the MCCNN's output layer (the readout), as the authors' lab code reads an
//! affective memory. A memory belongs to the user, not to a session: it
//! carries over from one interaction to the next.

use std::any::Any;
use std::sync::Arc;

use crate::perception::{PerceptionModel, Readout};
use affcore_gwr::Real;
use affcore_gwr::{Network, Revision};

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

/// A memory's read-out kept from one chunk to the next: each neuron's
/// readout, computed again only for the neurons whose rows changed since
/// (a chunk moves about 4 of a memory's 14), so that a crowd does not read
/// every memory neuron's weight from memory every chunk. The mean is
/// [`memory_affect`]'s to the bit: each neuron's value is the readout's
/// whatever neurons it is computed with, and the values are added in neuron
/// order from zero as there.
#[derive(Clone, Default)]
#[cfg_attr(feature = "ecs", derive(bevy_ecs::component::Component))]
pub struct MemoryReadout {
    /// The model whose readout the values are, held so that a model put in
    /// its place is never taken for it.
    model: Option<Arc<dyn Any + Send + Sync>>,
    revision: Option<Revision>,
    values: Vec<[f64; 2]>,
}

impl std::fmt::Debug for MemoryReadout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MemoryReadout")
            .field("revision", &self.revision)
            .field("neurons", &self.values.len())
            .finish_non_exhaustive()
    }
}

impl MemoryReadout {
    /// The read-out of `memory` through `model`'s readout, as
    /// [`memory_affect`] gives it.
    pub fn affect<F: Real>(
        &mut self,
        memory: &Network<F>,
        model: &Arc<PerceptionModel<F>>,
    ) -> [f64; 2] {
        let readout = &model.readout;
        let same_model = self
            .model
            .as_ref()
            .is_some_and(|m| std::ptr::addr_eq(Arc::as_ptr(m), Arc::as_ptr(model)));
        let changed = self
            .revision
            .filter(|_| same_model)
            .and_then(|r| memory.changed_since(r));
        self.values.resize(memory.len(), [0.0; 2]);
        match changed {
            Some(changed) => update(memory, readout, changed, &mut self.values),
            None => {
                update(memory, readout, 0..memory.len() as u32, &mut self.values);
                self.model = Some(model.clone());
            }
        }
        self.revision = Some(memory.revision());
        let sum = self
            .values
            .iter()
            .fold([0.0, 0.0], |s, av| [s[0] + av[0], s[1] + av[1]]);
        let n = self.values.len() as f64;
        [sum[0] / n, sum[1] / n]
    }
}

/// The readouts of the neurons `changed` (all of them, or those a chunk
/// moved) into their places in `values`, four at a time (a short last group
/// repeats its first neuron).
fn update<F: Real>(
    memory: &Network<F>,
    readout: &Readout,
    changed: impl Iterator<Item = u32>,
    values: &mut [[f64; 2]],
) {
    #[cfg(target_arch = "x86_64")]
    if crate::fastmath::avx2() {
        // SAFETY: the running CPU has AVX2 (checked just above).
        return unsafe { update_avx2(memory, readout, changed, values) };
    }
    update_inline(memory, readout, changed, values)
}

/// [`update`] compiled for AVX2: the same values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn update_avx2<F: Real>(
    memory: &Network<F>,
    readout: &Readout,
    changed: impl Iterator<Item = u32>,
    values: &mut [[f64; 2]],
) {
    update_inline(memory, readout, changed, values)
}

#[inline(always)]
fn update_inline<F: Real>(
    memory: &Network<F>,
    readout: &Readout,
    changed: impl Iterator<Item = u32>,
    values: &mut [[f64; 2]],
) {
    let mut flush = |group: [u32; 4], k: usize| {
        let av = readout.apply_each(group.map(|i| memory.weight(i)));
        for (&i, av) in group.iter().zip(av).take(k) {
            values[i as usize] = av;
        }
    };
    let (mut group, mut k) = ([0u32; 4], 0);
    for i in changed {
        group[k] = i;
        k += 1;
        if k == 4 {
            flush(group, 4);
            k = 0;
        }
    }
    if k > 0 {
        let first = group[0];
        group[k..].fill(first);
        flush(group, k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use affcore_gwr::PaperModel;
    use affcore_gwr::datasets::gaussian_blobs;

    fn model(seed: u64) -> Arc<PerceptionModel<f32>> {
        let weights = gaussian_blobs(1, 2, 200, 0.5, seed);
        let rows: Vec<f32> = weights.iter().map(|&v| v as f32).collect();
        let network = Network::from_seeds(
            PaperModel::PerceptionGwr.params(),
            0,
            &rows[..200],
            &rows[200..],
        )
        .expect("seeds");
        let readout = Readout {
            weights: gaussian_blobs(1, 2, 200, 0.1, seed + 1),
            bias: [0.1, -0.2],
        };
        Arc::new(PerceptionModel { network, readout })
    }

    /// The kept read-out is `memory_affect`'s to the bit after every step of
    /// a memory that grows, moves and loses neurons, and follows a model
    /// put in place of the one it was computed with.
    #[test]
    fn the_kept_readout_is_memory_affects_to_the_bit() {
        let (first, second) = (model(1), model(2));
        let data: Vec<f32> = gaussian_blobs(5, 600, 200, 0.02, 3)
            .iter()
            .map(|&v| v as f32)
            .collect();
        let params = PaperModel::AffectiveMemory.params();
        let mut memory =
            Network::from_seeds(params, 0, &data[..200], &data[200..400]).expect("seeds");
        let (mut kept, mut g, mut removals) = (MemoryReadout::default(), Vec::new(), 0);
        for (step, x) in data.chunks_exact(200).enumerate() {
            removals += memory.step(x, &mut g).expect("steps").removed.len();
            let model = if step < 400 { &first } else { &second };
            let got = kept.affect(&memory, model);
            let want = memory_affect(&memory, &model.readout);
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "step {step}");
        }
        assert!(removals > 0, "the memory lost no neuron");
        // A new memory (another network) is read afresh.
        let fresh = Network::from_seeds(params, 0, &data[400..600], &data[..200]).expect("seeds");
        let got = kept.affect(&fresh, &second);
        assert_eq!(got, memory_affect(&fresh, &second.readout));
    }
}
