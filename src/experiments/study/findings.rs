//! What the sensitivity table reads of the user study: in how many of its
//! studies each of the paper's directions holds, and the personalities'
//! effect size.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::{PAPER_DIRECTIONS, StudyReplication};
use crate::engine::experiment::{Cell, Findings};
use crate::engine::sensitivity::{Spread, Tally, spread_text, tally_cell};

/// The short column names of the paper's study directions.
pub const DIRECTION_COLUMNS: [&str; 6] = [
    "PH > IL interactions",
    "PH > base",
    "IL < base",
    "IL >= 50 % more",
    "IL aborts higher",
    "PH succeeds >=",
];

/// The study's findings at the paper's size under one reading, over its
/// studies (the main one and its replications).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyFindings {
    /// Each of the paper's directions ([`PAPER_DIRECTIONS`]): studies where
    /// it holds, of those that can tell.
    pub directions: Vec<Tally>,
    /// Hedges' g of interactions, Patient High-arousal against Impatient
    /// Low-arousal (the paper: -0.87).
    pub g_interactions: Option<Spread>,
}

impl StudyFindings {
    /// From the main study's table and effect and its replications.
    pub fn of(main: &StudyReplication, replications: &[StudyReplication]) -> StudyFindings {
        let all: Vec<&StudyReplication> = std::iter::once(main).chain(replications).collect();
        StudyFindings {
            directions: (0..PAPER_DIRECTIONS.len())
                .map(|k| Tally {
                    holds: all.iter().filter(|r| r.directions[k] == Some(true)).count(),
                    of: all.iter().filter(|r| r.directions[k].is_some()).count(),
                })
                .collect(),
            g_interactions: Spread::of(all.iter().filter_map(|r| {
                r.hedges_g
                    .interactions
                    .patient_high_arousal_vs_impatient_low_arousal
            })),
        }
    }
}

impl Findings for StudyFindings {
    fn tables(rows: &[(&str, &Self)], md: &mut String) {
        study_table(md, rows);
    }

    fn figure_columns() -> Vec<String> {
        DIRECTION_COLUMNS
            .iter()
            .map(|c| format!("study: {c}"))
            .collect()
    }

    fn figure_cells(&self) -> Vec<Cell> {
        self.directions.iter().map(|&t| tally_cell(t)).collect()
    }
}

/// The study's rows: each direction's tally and g.
fn study_table(md: &mut String, rows: &[(&str, &StudyFindings)]) {
    let _ = writeln!(
        md,
        "\nThe study at the paper's size: in how many studies each of the paper's \
         directions holds (of those that can tell), and Hedges' g of interactions \
         between the personalities (the paper reports -0.87; its table implies -0.24).\n"
    );
    let _ = write!(md, "| reading |");
    for c in DIRECTION_COLUMNS {
        let _ = write!(md, " {c} |");
    }
    let _ = writeln!(md, " g PH vs IL (median, range) |");
    let _ = writeln!(md, "|---|{}---|", "---|".repeat(DIRECTION_COLUMNS.len()));
    for (variant, s) in rows {
        let _ = write!(md, "| {variant} |");
        for t in &s.directions {
            let _ = write!(md, " {t} |");
        }
        let _ = writeln!(md, " {} |", spread_text(s.g_interactions, 2));
    }
}
