//! What the sensitivity table reads of the crowd: interactions, success
//! and updates per condition, the personalities' effect size, the paper's
//! directions at scale, and a paired crowd's chain.

use std::fmt::Write as _;

use affcore_components::stats::PairedDifference;
use serde::{Deserialize, Serialize};

use super::CrowdResults;
use crate::engine::experiment::{Cell, Findings};
use crate::engine::sensitivity::yes_no;
use crate::experiments::study::findings::DIRECTION_COLUMNS;
use crate::experiments::study::{Conditions, paper_directions};

/// The crowd's findings under one reading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdFindings {
    /// Sessions.
    pub sessions: usize,
    /// Interactions per condition (No Core, Patient High-arousal,
    /// Impatient Low-arousal).
    pub interactions: [Option<f64>; 3],
    /// Success rate per condition.
    pub success_rate: [Option<f64>; 3],
    /// Points added to the participant's share per update, per condition.
    pub update: [Option<f64>; 3],
    /// Hedges' g of interactions, Patient High-arousal against Impatient
    /// Low-arousal (at most -0.3 where Patient High-arousal needs more, by
    /// at least a small-to-medium effect).
    pub g_interactions: Option<f64>,
    /// Each of the paper's directions at scale.
    pub directions: [Option<bool>; 6],
    /// A paired crowd's chain, Patient High-arousal against Impatient
    /// Low-arousal (none for an unpaired crowd).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain: Option<ChainFindings>,
}

/// The paired effects of the personalities (Impatient Low-arousal minus
/// Patient High-arousal, the same participants) and what the policy's
/// slopes predict for them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChainFindings {
    /// Participants who met both robots.
    pub participants: usize,
    /// The mean mood arousal at the updates.
    pub mood_arousal: Option<PairedDifference>,
    /// Points per update, as played.
    pub observed: Option<PairedDifference>,
    /// The impatient robot's policy against the patient robot's on the
    /// patient robot's states (only where each personality plays its own).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<PairedDifference>,
    /// Slope times mood difference (plus the policy difference).
    pub predicted: Option<PairedDifference>,
    /// Patient states replayed with impatient moods (through the impatient
    /// robot's policy).
    pub counterfactual: Option<PairedDifference>,
    /// Rounds to acceptance (aborted negotiations at the limit).
    pub rounds: Option<PairedDifference>,
    /// Success.
    pub success: Option<PairedDifference>,
}

/// The crowd's condition names for the study's three conditions.
const CROWD_CONDITIONS: [&str; 3] = ["no-core", "patient-excitatory", "impatient-inhibitory"];

impl CrowdFindings {
    /// From a crowd's results; `None` unless it has the study's three
    /// conditions.
    pub fn of(results: &CrowdResults) -> Option<CrowdFindings> {
        let condition = |name: &str| results.conditions.iter().find(|c| c.condition == name);
        let found = CROWD_CONDITIONS.map(condition);
        let [b, p, i] = found.map(|c| c.map(|c| &c.figures));
        let conditions = Conditions {
            baseline: *b?,
            patient_high_arousal: *p?,
            impatient_low_arousal: *i?,
        };
        Some(CrowdFindings {
            sessions: results.sessions,
            interactions: [b, p, i].map(|c| c.and_then(|c| c.interactions.mean)),
            success_rate: [b, p, i].map(|c| c.map(|c| c.success_rate)),
            update: found.map(|c| c.and_then(|c| c.update.mean)),
            g_interactions: results
                .hedges_g
                .iter()
                .find(|g| personalities(&g.a, &g.b))
                .and_then(|g| g.interactions),
            directions: paper_directions(&conditions),
            chain: chain_findings(results),
        })
    }
}

/// Whether conditions (a, b) are Patient High-arousal and Impatient
/// Low-arousal, in that order.
fn personalities(a: &str, b: &str) -> bool {
    a == CROWD_CONDITIONS[1] && b == CROWD_CONDITIONS[2]
}

/// The personalities' paired effects and chain of a paired crowd.
fn chain_findings(results: &CrowdResults) -> Option<ChainFindings> {
    let paired = results.paired.iter().find(|p| personalities(&p.a, &p.b))?;
    let link = results.chain.iter().find(|c| personalities(&c.a, &c.b));
    Some(ChainFindings {
        participants: paired.participants,
        mood_arousal: link.and_then(|l| l.mood_arousal),
        observed: paired.points_per_update,
        policy: link.and_then(|l| l.policy),
        predicted: link.and_then(|l| l.predicted),
        counterfactual: link.and_then(|l| l.counterfactual),
        rounds: paired.rounds_to_acceptance,
        success: paired.success,
    })
}

impl Findings for CrowdFindings {
    fn tables(rows: &[(&str, &Self)], md: &mut String) {
        crowd_table(md, rows);
        chain_table(md, rows);
    }

    fn figure_columns() -> Vec<String> {
        std::iter::once("crowd: g PH vs IL <= -0.3".to_owned())
            .chain(DIRECTION_COLUMNS.iter().map(|c| format!("crowd: {c}")))
            .collect()
    }

    fn figure_cells(&self) -> Vec<Cell> {
        let mut row = vec![match self.g_interactions {
            Some(g) => Cell {
                share: Some(f64::from(u8::from(g <= -0.3))),
                text: format!("{g:+.2}"),
            },
            None => Cell::none(),
        }];
        row.extend(self.directions.iter().map(|d| match d {
            Some(v) => Cell {
                share: Some(f64::from(u8::from(*v))),
                text: yes_no(Some(*v)).to_owned(),
            },
            None => Cell::none(),
        }));
        row
    }
}

/// The crowd's rows: success, updates, interactions, g and directions.
fn crowd_table(md: &mut String, rows: &[(&str, &CrowdFindings)]) {
    let _ = writeln!(
        md,
        "\nThe crowd: interactions per condition, Hedges' g between the personalities \
         (target: at most -0.3, Patient High-arousal needing more) and the paper's \
         directions at scale.\n"
    );
    let _ = write!(
        md,
        "| reading | sessions | success (No Core, PH, IL) | points per update | \
         interactions No Core | Patient High-arousal | Impatient Low-arousal | g PH vs IL |"
    );
    for c in DIRECTION_COLUMNS {
        let _ = write!(md, " {c} |");
    }
    let _ = writeln!(md);
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|{}", "---|".repeat(6));
    for (variant, c) in rows {
        let num = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.2}"));
        let three = |v: [Option<f64>; 3], scale: f64, digits: usize| {
            v.map(|x| x.map_or("-".to_owned(), |x| format!("{:.digits$}", scale * x)))
                .join(" / ")
        };
        let _ = write!(
            md,
            "| {} | {} | {} % | {} | {} | {} | {} | {} |",
            variant,
            c.sessions,
            three(c.success_rate, 100.0, 0),
            three(c.update, 1.0, 1),
            num(c.interactions[0]),
            num(c.interactions[1]),
            num(c.interactions[2]),
            num(c.g_interactions),
        );
        for d in c.directions {
            let _ = write!(md, " {} |", yes_no(d));
        }
        let _ = writeln!(md);
    }
}

/// The paired crowds' chain: what the personality does to the same
/// participants under each reading, and what the slopes predict.
fn chain_table(md: &mut String, rows: &[(&str, &CrowdFindings)]) {
    if !rows.iter().any(|(_, c)| c.chain.is_some()) {
        return;
    }
    // The policy difference only where some reading plays personal policies.
    let personal = rows
        .iter()
        .any(|(_, c)| c.chain.is_some_and(|c| c.policy.is_some()));
    let _ = writeln!(
        md,
        "\nThe chain in the paired crowd: Impatient Low-arousal minus Patient High-arousal over \
         the same participants, mean [95 % interval]; predicted is the policy's slopes on the \
         session states times the mood difference, counterfactual the patient robot's states \
         replayed with the impatient robot's moods.{}\n",
        if personal {
            " Where each personality plays its own policy, policy is the impatient robot's \
             policy against the patient robot's on the patient robot's states; predicted adds \
             to it the impatient robot's policy's slopes times the mood difference, and the \
             replay goes through the impatient robot's policy."
        } else {
            ""
        }
    );
    let _ = writeln!(
        md,
        "| reading | participants | mood arousal | points per update | {}predicted | \
         counterfactual | rounds to acceptance | success |",
        if personal { "policy | " } else { "" }
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|---|{}",
        if personal { "---|" } else { "" }
    );
    for (variant, c) in rows {
        let Some(c) = c.chain else {
            continue;
        };
        let t = |d: Option<PairedDifference>, digits| {
            crate::experiments::crowd::paired_text(d.as_ref(), digits)
        };
        let policy = if personal {
            format!("{} | ", t(c.policy, 3))
        } else {
            String::new()
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {policy}{} | {} | {} | {} |",
            variant,
            c.participants,
            t(c.mood_arousal, 3),
            t(c.observed, 3),
            t(c.predicted, 3),
            t(c.counterfactual, 3),
            t(c.rounds, 3),
            t(c.success, 3),
        );
    }
}
