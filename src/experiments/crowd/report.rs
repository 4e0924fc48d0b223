//! The crowd's report section, its `results.json`, `sessions.csv` and
//! figures.

use crate::error::PathError;
use crate::io::output::OutputError;
use affcore_components::stats::PairedDifference;

use std::fmt::Write as _;
use std::path::Path;

use affcore_components::negotiation::Outcome;
use anyhow::Result;

use crate::experiments::study::{estimate_text, g_text};
use crate::io::output::write_atomic;

use super::CrowdRecord;
use super::CrowdResults;

/// The crowd's report section.
pub fn report_section(results: &CrowdResults) -> String {
    let mut md = String::new();
    let who = if results.paired.is_empty() {
        "a new simulated participant"
    } else {
        "a simulated participant who meets every condition's robot, each in a session of its own"
    };
    let _ = writeln!(
        md,
        "\n## Crowd: {} concurrent sessions\n\n{} session-chunks, {} offers. Each session: \
         {who} (its own perception source, answers and affective memory), an introduction \
         round, then one negotiation with a robot of the session's condition. Points are the \
         participant's; mean ± standard error.\n",
        results.sessions, results.session_chunks, results.offers
    );
    conditions_table(&mut md, results);
    hedges_table(&mut md, results);
    paired_table(&mut md, results);
    chain_table(&mut md, results);
    let models: Vec<String> = results
        .acceptance_models
        .iter()
        .map(|(m, n)| format!("{m} {n}"))
        .collect();
    let _ = writeln!(
        md,
        "\nParticipants by acceptance model: {}.",
        models.join(", ")
    );
    skipped_list(&mut md, results);
    md
}

/// Each condition's sessions, success, offers and moods.
fn conditions_table(md: &mut String, results: &CrowdResults) {
    let _ = writeln!(
        md,
        "| condition | sessions | success | interactions | first offer | accepted offer | final \
         offer (if rejected) | offered >= 50 | mood arousal | mood valence |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for c in &results.conditions {
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} % | {} | {} | {} | {} | {:.1} % | {} | {} |",
            c.condition,
            c.sessions,
            100.0 * c.figures.success_rate,
            estimate_text(&c.figures.interactions, 2),
            estimate_text(&c.figures.first_offer, 2),
            estimate_text(&c.figures.accepted_offer, 2),
            estimate_text(&c.figures.final_offer_if_rejected, 2),
            100.0 * c.figures.offered_at_least_50,
            estimate_text(&c.mood_arousal, 2),
            estimate_text(&c.mood_valence, 2),
        );
    }
}

/// Hedges' g between the conditions, where there are several.
fn hedges_table(md: &mut String, results: &CrowdResults) {
    if !results.hedges_g.is_empty() {
        let _ = writeln!(
            md,
            "\nHedges' g between the conditions (positive: the second is higher), of \
             interactions and of the points added per update:\n"
        );
        let _ = writeln!(md, "| conditions | interactions | points per update |");
        let _ = writeln!(md, "|---|---|---|");
        for p in &results.hedges_g {
            let _ = writeln!(
                md,
                "| {} vs {} | {} | {} |",
                p.a,
                p.b,
                g_text(p.interactions),
                g_text(p.update)
            );
        }
    }
}

/// The paired effects, where every participant met each robot.
fn paired_table(md: &mut String, results: &CrowdResults) {
    if !results.paired.is_empty() {
        let _ = writeln!(
            md,
            "\nPaired effects: every participant met each robot (the same person, answers, face \
             and voice, first offer). The second robot's figure minus the first's, mean over \
             participants [95 % paired t interval]; rounds count aborted negotiations at the \
             limit of 20 rejections (censored, not dropped):\n"
        );
        let _ = writeln!(
            md,
            "| conditions | participants | points per update | rounds to acceptance | success | \
             final offer (both aborted) |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|");
        for p in &results.paired {
            let _ = writeln!(
                md,
                "| {} vs {} | {} | {} | {} | {} | {} |",
                p.a,
                p.b,
                p.participants,
                paired_text(p.points_per_update.as_ref(), 2),
                paired_text(p.rounds_to_acceptance.as_ref(), 2),
                paired_text(p.success.as_ref(), 3),
                paired_text(p.final_offer_if_aborted.as_ref(), 2),
            );
        }
    }
}

/// The chain from the robots' moods to their offers, where the run made one.
fn chain_table(md: &mut String, results: &CrowdResults) {
    if !results.chain.is_empty() {
        // The policy difference only where the robots play policies of
        // their own.
        let personal = results.chain.iter().any(|c| c.policy.is_some());
        let _ = writeln!(
            md,
            "\nChain: the robots' moods at their updates (second minus first), the frozen \
             actor's slopes on each robot's own session states (points per unit of arousal / \
             valence), and the points per update they imply: predicted (slope times mood \
             difference, the first robot's states), counterfactual (the first robot's states \
             replayed with the second's moods) and observed, each a paired mean [95 % \
             interval]:{}\n",
            if personal {
                " (each personality plays its own policy: policy is the second robot's policy \
                 against the first's on the first robot's states; predicted adds to it the \
                 second robot's policy's slopes times the mood difference, and the replay goes \
                 through the second robot's policy)"
            } else {
                ""
            }
        );
        let _ = writeln!(
            md,
            "| conditions | participants | mood arousal | mood valence | slopes, first | slopes, \
             second | {}predicted | counterfactual | observed |",
            if personal { "policy | " } else { "" }
        );
        let _ = writeln!(
            md,
            "|---|---|---|---|---|---|---|---|---|{}",
            if personal { "---|" } else { "" }
        );
        for c in &results.chain {
            let slopes = |s: &crate::experiments::pretrain::Sensitivity| {
                format!("{:+.2} / {:+.2}", s.arousal, s.valence)
            };
            let policy = if personal {
                format!("{} | ", paired_text(c.policy.as_ref(), 3))
            } else {
                String::new()
            };
            let _ = writeln!(
                md,
                "| {} vs {} | {} | {} | {} | {} | {} | {policy}{} | {} | {} |",
                c.a,
                c.b,
                c.participants,
                paired_text(c.mood_arousal.as_ref(), 3),
                paired_text(c.mood_valence.as_ref(), 3),
                slopes(&c.slopes_a),
                slopes(&c.slopes_b),
                paired_text(c.predicted.as_ref(), 3),
                paired_text(c.counterfactual.as_ref(), 3),
                paired_text(c.observed.as_ref(), 3),
            );
        }
    }
}

/// The sessions skipped for a fault, the first 20 named.
fn skipped_list(md: &mut String, results: &CrowdResults) {
    if !results.skipped.is_empty() {
        let _ = writeln!(
            md,
            "\n{} sessions were skipped for a fault and are left out of the figures:\n",
            results.skipped.len()
        );
        for s in results.skipped.iter().take(20) {
            let _ = writeln!(md, "- session {}: {}", s.index, s.fault);
        }
        if results.skipped.len() > 20 {
            let _ = writeln!(md, "- ... and {} more", results.skipped.len() - 20);
        }
    }
}

/// A paired difference as `mean [low, high] (n)`, or `-`.
pub fn paired_text(d: Option<&PairedDifference>, digits: usize) -> String {
    d.map_or_else(
        || "-".to_owned(),
        |d| {
            format!(
                "{:+.digits$} [{:+.digits$}, {:+.digits$}] ({})",
                d.mean, d.low, d.high, d.n
            )
        },
    )
}

/// Writes `results.json` and `sessions.csv` of a whole crowd into `out`.
pub fn write_outputs(
    out: &Path,
    results: &CrowdResults,
    records: &[CrowdRecord],
) -> Result<(), OutputError> {
    std::fs::create_dir_all(out).map_err(PathError::at(out, "cannot create the output folder"))?;
    let path = out.join("results.json");
    crate::io::output::write_json(&path, results)?;
    let mut csv = String::from(
        "session,condition,acceptance,style,outcome,rejections,first_offer,final_offer,chunks,mood_arousal,mood_valence\n",
    );
    for r in records {
        let mood = |k: usize| r.mood.map_or_else(String::new, |m| format!("{:.6}", m[k]));
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{:.3},{:.3},{},{},{}",
            r.index,
            r.condition,
            r.acceptance,
            match r.style {
                affcore_components::respondents::Style::Commanding => "commanding",
                affcore_components::respondents::Style::Fawning => "fawning",
            },
            match r.outcome {
                Some(Outcome::Accepted) => "accepted",
                Some(Outcome::Aborted) => "aborted",
                None => "unfinished",
            },
            r.rejections,
            r.offers.first().copied().unwrap_or(0.0),
            r.offers.last().copied().unwrap_or(0.0),
            r.chunks,
            mood(0),
            mood(1),
        );
    }
    let path = out.join("sessions.csv");
    write_atomic(&path, csv.as_bytes()).map_err(PathError::at(&path, "cannot write"))?;
    Ok(())
}
