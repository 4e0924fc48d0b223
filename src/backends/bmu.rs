//! The batched BMU search's CPU back-end: a batch of queries split across
//! the rayon pool, each part searched by the one-thread kernel of
//! [`affcore_gwr::search::batch`] ([`affcore_systems::gwr::search_batch`],
//! as the sessions' Perception-GWR is searched). Every query's result
//! depends on that query alone, so the results are the same for any thread
//! count.

use affcore_gwr::bulk::BmuSearch;
use affcore_gwr::search::batch::{BatchError, BatchIndex};
use affcore_gwr::{Network, Winners};

/// The winners of each prepared query, searched on the current rayon pool.
pub fn search_parallel(
    index: &BatchIndex,
    queries: &[f32],
) -> Result<Vec<Winners<f32>>, BatchError> {
    let mut out = vec![Winners::default(); queries.len() / index.query_len().max(1)];
    affcore_systems::gwr::search_batch(index, queries, &mut out)?;
    Ok(out)
}

/// Which back-end runs a batched search.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum BackendChoice {
    /// The CPU kernel on the rayon pool.
    Cpu,
    /// The wgpu compute shaders (an error when there is no adapter).
    Wgpu,
    /// The GPU when a real one (not a CPU driver) is found and the search is
    /// large enough to repay a dispatch, else the CPU; no adapter: a warning
    /// and the CPU.
    #[default]
    Auto,
}

impl BackendChoice {
    /// The name in scenario files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            BackendChoice::Cpu => "cpu",
            BackendChoice::Wgpu => "wgpu",
            BackendChoice::Auto => "auto",
        }
    }
}

/// The CPU back-end of [`BmuSearch`]: a [`BatchIndex`] kept in step with the
/// network, searched by [`search_parallel`].
#[derive(Debug, Default)]
pub struct CpuSearch {
    index: Option<BatchIndex>,
}

fn batch_index(net: &Network<f32>) -> Result<BatchIndex, BatchError> {
    BatchIndex::new(
        net.weights(),
        net.dim(),
        net.alphas(),
        net.params().options.distance,
    )
}

/// `changed` in ascending order: rewritten neurons first, then appended
/// ones in index order.
fn ascending(changed: &[u32]) -> Vec<u32> {
    let mut sorted = changed.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    sorted
}

impl BmuSearch for CpuSearch {
    type Error = BatchError;

    fn load(&mut self, net: &Network<f32>) -> Result<(), BatchError> {
        self.index = Some(batch_index(net)?);
        Ok(())
    }

    fn update(&mut self, net: &Network<f32>, changed: &[u32]) -> Result<(), BatchError> {
        let Some(index) = self.index.as_mut() else {
            return self.load(net);
        };
        for i in ascending(changed) {
            let raw = net.neuron_rows(i);
            if (i as usize) < index.len() {
                index.set(i as usize, raw);
            } else {
                index.push(raw);
            }
        }
        Ok(())
    }

    fn search(&mut self, queries: &[f32]) -> Result<Vec<Winners<f32>>, BatchError> {
        let index = self.index.as_ref().ok_or(BatchError::TooFew(0))?;
        let prepared = index.prepare(queries)?;
        search_parallel(index, &prepared)
    }
}

/// The GPU back-end of [`BmuSearch`]: the network resident on the device,
/// updated with the neurons each batch changed.
#[cfg(feature = "wgpu")]
#[derive(Debug)]
pub struct GpuSearch {
    gpu: std::sync::Arc<crate::backends::gpu::Gpu>,
    index: Option<crate::backends::gpu::GpuIndex>,
    /// Neurons the device buffer is first sized for.
    capacity: usize,
}

#[cfg(feature = "wgpu")]
impl GpuSearch {
    /// A search on `gpu` whose buffer starts with room for `capacity`
    /// neurons (it doubles when full).
    pub fn new(gpu: std::sync::Arc<crate::backends::gpu::Gpu>, capacity: usize) -> GpuSearch {
        GpuSearch {
            gpu,
            index: None,
            capacity,
        }
    }

    /// Bytes sent to the device so far by the current index.
    pub fn uploaded_bytes(&self) -> u64 {
        self.index.as_ref().map_or(0, |i| i.uploaded_bytes())
    }
}

#[cfg(feature = "wgpu")]
impl BmuSearch for GpuSearch {
    type Error = crate::backends::gpu::GpuError;

    fn load(&mut self, net: &Network<f32>) -> Result<(), Self::Error> {
        let layout = affcore_gwr::search::batch::Layout::new(
            net.dim(),
            net.alphas(),
            net.params().options.distance,
        )
        .map_err(|e| crate::backends::gpu::GpuError::Shape(e.to_string()))?;
        let capacity = self.capacity.max(2 * net.len());
        self.index = Some(crate::backends::gpu::GpuIndex::new(
            std::sync::Arc::clone(&self.gpu),
            layout,
            net.weights(),
            capacity,
        )?);
        Ok(())
    }

    fn update(&mut self, net: &Network<f32>, changed: &[u32]) -> Result<(), Self::Error> {
        let Some(index) = self.index.as_mut() else {
            return self.load(net);
        };
        for i in ascending(changed) {
            let raw = net.neuron_rows(i);
            if (i as usize) < index.len() {
                index.set(i as usize, raw)?;
            } else {
                index.push(raw)?;
            }
        }
        Ok(())
    }

    fn search(&mut self, queries: &[f32]) -> Result<Vec<Winners<f32>>, Self::Error> {
        match self.index.as_mut() {
            Some(index) => index.search(queries),
            None => Err(crate::backends::gpu::GpuError::Shape(
                "no network loaded".into(),
            )),
        }
    }
}

/// A shared GPU (nothing can be one in a build without the GPU back-end).
#[cfg(feature = "wgpu")]
pub type GpuHandle = std::sync::Arc<crate::backends::gpu::Gpu>;
/// A shared GPU (nothing can be one in a build without the GPU back-end).
#[cfg(not(feature = "wgpu"))]
pub type GpuHandle = std::convert::Infallible;

/// What [`open_gpu`] found.
#[derive(Debug)]
pub enum GpuAvailability {
    /// An adapter and its device.
    #[cfg(feature = "wgpu")]
    Found(std::sync::Arc<crate::backends::gpu::Gpu>),
    /// None, and why (shown in the warning).
    Missing(String),
}

/// Opens the GPU back-end if this build has one and an adapter exists.
pub fn open_gpu() -> GpuAvailability {
    #[cfg(feature = "wgpu")]
    {
        match crate::backends::gpu::Gpu::open() {
            Ok(gpu) => GpuAvailability::Found(std::sync::Arc::new(gpu)),
            Err(e) => GpuAvailability::Missing(e.to_string()),
        }
    }
    #[cfg(not(feature = "wgpu"))]
    {
        GpuAvailability::Missing(
            "this build has no GPU back-end (the `wgpu` feature is off)".into(),
        )
    }
}
