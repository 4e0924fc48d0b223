//! The parameters of the GWR specification's golden cases. This crate's
//! golden tests check their figures; the engine's integration tests include
//! this file (`#[path]`) to check that its ECS schedule trains the same
//! maps, so that both read one definition.

use affcore_gwr::{GwrParams, Preset};

/// The GDM reference on the blobs with a_T 0.95 and `contexts` context rows.
pub fn blobs_reference(contexts: usize) -> GwrParams {
    GwrParams {
        contexts,
        activation_threshold: 0.95,
        ..Preset::Reference.params()
    }
}

/// The `paper` preset's case on the blobs: h_T 0.2, a_T 0.95, max age 50, K 0.
pub fn paper_blobs_params() -> GwrParams {
    GwrParams {
        activation_threshold: 0.95,
        habituation_threshold: 0.2,
        max_age: 50,
        options: Preset::Paper.options(),
        ..GwrParams::reference()
    }
}
