//! What the sensitivity table reads of the mood experiment: Table III's
//! significance pattern and the paper's findings, over its runs.

use serde::{Deserialize, Serialize};

use super::MoodResults;
use crate::engine::experiment::{Cell, Findings};
use crate::engine::sensitivity::{Spread, Tally, spread_text, tally_cell};

/// Table III's findings under one reading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MoodFindings {
    /// Cells matching the paper's significance pattern (of 16), over the
    /// runs (the main one and its replications).
    pub pattern_matches: Spread,
    /// Runs with at least 14 of 16 cells.
    pub pattern_14: Tally,
    /// The paper's findings that hold in at least three runs of four (the
    /// issue's bar: 15 of 20), of all of them.
    pub findings_held: Tally,
    /// The paper's findings: in how many runs each holds.
    pub findings: Vec<(String, Tally)>,
}

impl MoodFindings {
    /// From a mood experiment's results.
    pub fn of(results: &MoodResults) -> MoodFindings {
        let (matches, findings): (Vec<usize>, Vec<(String, Tally)>) = match &results.replications {
            Some(r) => (
                r.pattern_matches.clone(),
                r.findings
                    .iter()
                    .map(|f| {
                        (
                            f.claim.clone(),
                            Tally {
                                holds: f.holds,
                                of: r.count,
                            },
                        )
                    })
                    .collect(),
            ),
            None => (
                vec![results.pattern_matches],
                results
                    .findings
                    .iter()
                    .map(|f| {
                        (
                            f.claim.clone(),
                            Tally {
                                holds: usize::from(f.holds),
                                of: 1,
                            },
                        )
                    })
                    .collect(),
            ),
        };
        MoodFindings {
            pattern_matches: Spread::of(matches.iter().map(|&m| m as f64)).unwrap_or(Spread {
                min: 0.0,
                median: 0.0,
                max: 0.0,
            }),
            pattern_14: Tally {
                holds: matches.iter().filter(|&&m| m >= 14).count(),
                of: matches.len(),
            },
            findings_held: Tally {
                holds: findings
                    .iter()
                    .filter(|(_, t)| t.of > 0 && 4 * t.holds >= 3 * t.of)
                    .count(),
                of: findings.len(),
            },
            findings,
        }
    }
}

impl Findings for MoodFindings {
    const COLUMNS: &'static [&'static str] = &[
        "Table III cells (median, range)",
        "runs >= 14/16",
        "findings in >= 75 % of runs",
    ];

    fn cells(findings: Option<&Self>) -> Vec<String> {
        vec![
            spread_text(findings.map(|m| m.pattern_matches), 0),
            findings.map_or("-".to_owned(), |m| m.pattern_14.to_string()),
            findings.map_or("-".to_owned(), |m| m.findings_held.to_string()),
        ]
    }

    fn figure_columns() -> Vec<String> {
        vec![
            "Table III >= 14/16".to_owned(),
            "Table III findings >= 75 %".to_owned(),
        ]
    }

    fn figure_cells(&self) -> Vec<Cell> {
        vec![tally_cell(self.pattern_14), tally_cell(self.findings_held)]
    }
}
