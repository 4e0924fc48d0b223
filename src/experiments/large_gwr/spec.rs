//! The `[large-gwr]` section: its fields and their defaults, and its
//! checks.

use affcore_gwr::bulk::BatchPlan;
use affcore_gwr::{GwrParams, ParamBase, ParamOverrides};
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use crate::backends::bmu::BackendChoice;
use crate::defaults::{count, number};
use crate::engine::scenario::FeaturesSpec;

/// The `[large-gwr]` section of a scenario.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct LargeGwrSpec {
    /// Training samples (synthetic 200-d features of `persons` people).
    pub samples: usize,
    /// The network's neuron cap (the GWR's `max-nodes`).
    pub neurons: usize,
    /// Queries to label (fresh features of people not seen in training).
    pub queries: usize,
    /// Queries each back-end other than the chosen one labels (the first
    /// ones, at most one block), for its throughput and its agreement with
    /// the CPU.
    #[serde(default = "count::<{ LargeGwrSpec::COMPARE }>")]
    pub compare: usize,
    /// The parameters' base (a paper model or preset).
    #[serde(default = "default_base")]
    pub base: ParamBase,
    /// People expressing the features.
    #[serde(default = "number::<{ FeaturesSpec::PERSONS }>")]
    pub persons: u64,
    /// Training epochs.
    #[serde(default = "count::<{ LargeGwrSpec::EPOCHS }>")]
    pub epochs: usize,
    /// Parameters: the Perception-GWR's, with these overrides (by default an
    /// insertion threshold that makes nearly every habituated winner
    /// insert, so the map grows to its cap).
    #[serde(default = "default_params")]
    pub params: ParamOverrides,
    /// Batch sizing of the training search.
    #[serde(default)]
    pub batch: BatchPlan,
    /// Queries generated and labelled at a time (bounds the memory a
    /// million queries take). Each block is drawn from its own seed, so
    /// another block size draws other queries.
    #[serde(default = "count::<{ LargeGwrSpec::BLOCK }>")]
    pub block: usize,
    /// Which back-end trains and labels (`--backend` overrides it).
    #[serde(default)]
    pub backend: BackendChoice,
    /// Under `auto`, a GPU is chosen when one search of the labelling
    /// (queries per dispatch x neurons x values) reaches this many
    /// multiply-adds.
    #[serde(default = "default_gpu_min_work")]
    pub gpu_min_work: f64,
}

pub(super) fn default_base() -> ParamBase {
    ParamBase::PerceptionGwr
}
impl LargeGwrSpec {
    /// Queries each other back-end labels.
    pub const COMPARE: usize = 1024;
    /// Queries generated and labelled at a time.
    pub const BLOCK: usize = 65_536;
    /// Training epochs.
    pub const EPOCHS: usize = 1;
}
pub(super) fn default_params() -> ParamOverrides {
    ParamOverrides {
        activation_threshold: Some(0.9999),
        ..ParamOverrides::default()
    }
}
pub(super) fn default_gpu_min_work() -> f64 {
    // A dispatch and its read-back cost tens of microseconds; the CPU does
    // 2^24 multiply-adds in about half a millisecond.
    16_777_216.0
}

impl LargeGwrSpec {
    /// Checks the section and returns the network's parameters.
    pub(crate) fn params(&self) -> Result<GwrParams> {
        if self.samples < 2 || self.neurons < 2 || self.queries == 0 || self.block == 0 {
            bail!(
                "fields `samples` ({}), `neurons` ({}), `queries` ({}) and `block` ({}): need at \
                 least 2, 2, 1 and 1",
                self.samples,
                self.neurons,
                self.queries,
                self.block
            );
        }
        // Held at once: the training features (f64 as generated, their f32
        // copy and labels), one block of queries, and the network (its
        // weights with the search's packed and pruned copies).
        use affcore_components::perception::FEATURE_DIM;
        let dim = FEATURE_DIM as u128;
        let per_sample = dim * (8 + 4) + 16;
        crate::resources::check_memory(
            "large-gwr.samples",
            self.samples as u128,
            self.samples as u128,
            per_sample,
        )?;
        crate::resources::check_memory(
            "large-gwr.block",
            self.block as u128,
            self.block.min(self.queries) as u128,
            per_sample,
        )?;
        crate::resources::check_memory(
            "large-gwr.neurons",
            self.neurons as u128,
            self.neurons as u128,
            dim * 4 * 4,
        )?;
        // The time it would take: every query and every training step
        // searches (at most) every neuron.
        use crate::resources::{check_work, product};
        check_work(
            "large-gwr.queries",
            self.queries as u128,
            product(&[self.queries, self.neurons, FEATURE_DIM]),
        )?;
        check_work(
            "large-gwr.samples",
            self.samples as u128,
            product(&[self.samples, self.epochs, self.neurons, FEATURE_DIM]),
        )?;
        let params = GwrParams {
            max_nodes: Some(self.neurons),
            ..self.params.apply(self.base.params())
        };
        params.validate().context("field `params`")?;
        if params.contexts != 0 {
            bail!(
                "field `params.contexts` = {}: the large experiment grows a plain GWR (0)",
                params.contexts
            );
        }
        Ok(params)
    }
}
