//! What the sensitivity table reads of the pre-training: whether its
//! policies learned as the paper describes, and their slopes.

use serde::{Deserialize, Serialize};

use super::Replication;
use crate::engine::experiment::{Cell, Findings};
use crate::engine::sensitivity::{Spread, Tally, spread_text, tally_cell};

/// The pre-training's findings under one reading, over its policies (the
/// main one and its replications).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PretrainFindings {
    /// Policies that learned as the paper describes (rounds falling, to at
    /// most 11, final offers of 40-60 %).
    pub as_the_paper: Tally,
    /// Final rounds per episode.
    pub final_rounds: Spread,
    /// Final offers (the participant's share).
    pub final_offer: Spread,
    /// Points per unit of mood arousal.
    pub arousal_slope: Spread,
    /// Points per unit of mood valence.
    pub valence_slope: Spread,
}

impl PretrainFindings {
    /// From the policies' records.
    pub fn of(policies: &[Replication]) -> Option<PretrainFindings> {
        Some(PretrainFindings {
            as_the_paper: Tally {
                holds: policies.iter().filter(|p| p.as_the_paper()).count(),
                of: policies.len(),
            },
            final_rounds: Spread::of(policies.iter().map(|p| p.final_.mean_rounds))?,
            final_offer: Spread::of(policies.iter().map(|p| p.final_.mean_offer))?,
            arousal_slope: Spread::of(policies.iter().map(|p| p.sensitivity.arousal))?,
            valence_slope: Spread::of(policies.iter().map(|p| p.sensitivity.valence))?,
        })
    }
}

impl Findings for PretrainFindings {
    const COLUMNS: &'static [&'static str] = &[
        "policies as the paper",
        "final rounds",
        "final offer",
        "arousal slope",
        "valence slope",
    ];

    fn cells(findings: Option<&Self>) -> Vec<String> {
        vec![
            findings.map_or("-".to_owned(), |p| p.as_the_paper.to_string()),
            spread_text(findings.map(|p| p.final_rounds), 1),
            spread_text(findings.map(|p| p.final_offer), 2),
            spread_text(findings.map(|p| p.arousal_slope), 1),
            spread_text(findings.map(|p| p.valence_slope), 1),
        ]
    }

    fn figure_columns() -> Vec<String> {
        vec!["policy as the paper".to_owned()]
    }

    fn figure_cells(&self) -> Vec<Cell> {
        vec![tally_cell(self.as_the_paper)]
    }
}
