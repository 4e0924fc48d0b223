//! The experiment's statistics: each condition against No Core (median,
//! Mann-Whitney U, two-sided p, the change over an interaction), the paper's
//! findings checked against a run, and their tally over replications.

use affcore_components::stats::{Alternative, Method, mann_whitney_u, median};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use super::{MoodCarryover, MoodExperimentSpec, MoodRun, Sampling};
use affcore_components::mood::MoodOrder;

/// One side of a condition's comparison with No Core.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Median of the condition's samples.
    pub median: f64,
    /// Mann-Whitney U of the condition's samples against No Core's (null
    /// for No Core itself). U above n1 n2 / 2 means the condition's mood
    /// tends to be higher.
    pub u: Option<f64>,
    /// Two-sided p-value.
    pub p: Option<f64>,
    /// How the p-value was computed.
    pub method: Option<String>,
    /// Mean change over an interaction: the mood at a clip's last chunk
    /// minus the mood at its first, averaged over clips.
    pub change_over_interaction: f64,
}

/// One condition's row of the results.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ConditionResult {
    /// `no-core`, `patient`, `impatient-inhibitory`, ...
    pub name: String,
    /// `none`, `patient` or `impatient`.
    pub time_perception: String,
    /// `none`, `excitatory` or `inhibitory`.
    pub social_conditioning: String,
    /// Samples per variable.
    pub samples: usize,
    /// Arousal against No Core.
    pub arousal: Comparison,
    /// Valence against No Core.
    pub valence: Comparison,
}

/// The per-condition statistics of a run.
pub(crate) fn compare(run: &MoodRun, sampling: Sampling) -> Result<Vec<ConditionResult>> {
    let samples = run.samples(sampling);
    let column = |k: usize, v: usize| -> Vec<f64> {
        samples
            .iter()
            .filter(|s| s.condition == k)
            .map(|s| if v == 0 { s.arousal } else { s.valence })
            .collect()
    };
    let change = |k: usize, v: usize| -> f64 {
        let ends = run.samples(Sampling::ClipEnd);
        let mut total = 0.0;
        let mut n = 0usize;
        for end in ends.iter().filter(|s| s.condition == k) {
            if let Some(first) = run
                .trajectory
                .iter()
                .find(|s| s.condition == k && s.clip == end.clip)
            {
                total += if v == 0 {
                    end.arousal - first.arousal
                } else {
                    end.valence - first.valence
                };
                n += 1;
            }
        }
        total / n.max(1) as f64
    };
    let mut out = Vec::with_capacity(run.conditions.len());
    for (k, condition) in run.conditions.iter().enumerate() {
        let mut sides = Vec::with_capacity(2);
        for v in 0..2 {
            let x = column(k, v);
            let baseline = column(0, v);
            let test = if k == 0 {
                None
            } else {
                Some(
                    mann_whitney_u(&x, &baseline, Alternative::TwoSided, Method::Auto)
                        .with_context(|| format!("condition `{}`", condition.name()))?,
                )
            };
            sides.push(Comparison {
                median: median(&x)
                    .with_context(|| format!("condition `{}` has no mood", condition.name()))?,
                u: test.map(|t| t.u),
                p: test.map(|t| t.p),
                method: test.map(|t| {
                    match t.method {
                        Method::Exact => "exact",
                        _ => "asymptotic",
                    }
                    .to_owned()
                }),
                change_over_interaction: change(k, v),
            });
        }
        out.push(ConditionResult {
            name: condition.name(),
            time_perception: condition
                .time_perception
                .map_or("none", |t| t.name())
                .to_owned(),
            social_conditioning: condition
                .social_conditioning
                .map_or("none", |s| s.name())
                .to_owned(),
            samples: column(k, 0).len(),
            arousal: sides[0].clone(),
            valence: sides[1].clone(),
        });
    }
    Ok(out)
}

/// `results.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MoodResults {
    /// Samples per condition and variable.
    pub samples_per_condition: usize,
    /// How samples were taken.
    pub sampling: Sampling,
    /// Whether the mood carried over between clips.
    pub mood: MoodCarryover,
    /// Where the clips came from.
    pub source: crate::experiments::media::StimulusSource,
    /// Clips shown.
    pub clips: usize,
    /// Chunks per clip (the longest clip's, for recorded clips).
    pub chunks: usize,
    /// The order of the mood inputs.
    pub order: MoodOrder,
    /// One row per condition, No Core first.
    pub conditions: Vec<ConditionResult>,
    /// The paper's findings checked against this run.
    pub findings: Vec<Finding>,
    /// Cells of the paper's table (8 conditions, arousal and valence) whose
    /// significance at p < 0.05 is the paper's, of 16.
    pub pattern_matches: usize,
    /// The experiment repeated on other clips, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replications: Option<Replications>,
}

/// How a finding fared over the replications.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FindingTally {
    /// What the paper found.
    pub claim: String,
    /// In how many replications it holds.
    pub holds: usize,
}

/// How often a condition differed from No Core over the replications.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConditionTally {
    /// The condition.
    pub name: String,
    /// Replications with arousal p < 0.05.
    pub arousal: usize,
    /// Replications with valence p < 0.05.
    pub valence: usize,
}

/// The experiment repeated on other clips.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Replications {
    /// Runs, the main one included.
    pub count: usize,
    /// Each finding's tally.
    pub findings: Vec<FindingTally>,
    /// Each condition's tally (No Core excluded).
    pub conditions: Vec<ConditionTally>,
    /// Each run's cells matching the paper's significance pattern (of 16),
    /// the main run first.
    pub pattern_matches: Vec<usize>,
}

impl Replications {
    /// Tallies the runs' per-condition results (each No Core first).
    pub fn tally(runs: &[MoodResults]) -> Replications {
        let mut tallies: Vec<FindingTally> = Vec::new();
        let mut conditions: Vec<ConditionTally> = Vec::new();
        for run in runs {
            for f in findings(run) {
                match tallies.iter_mut().find(|t| t.claim == f.claim) {
                    Some(t) => t.holds += usize::from(f.holds),
                    None => tallies.push(FindingTally {
                        claim: f.claim,
                        holds: usize::from(f.holds),
                    }),
                }
            }
            for c in run.conditions.iter().skip(1) {
                let (a, v) = (
                    usize::from(significant(&c.arousal)),
                    usize::from(significant(&c.valence)),
                );
                match conditions.iter_mut().find(|t| t.name == c.name) {
                    Some(t) => {
                        t.arousal += a;
                        t.valence += v;
                    }
                    None => conditions.push(ConditionTally {
                        name: c.name.clone(),
                        arousal: a,
                        valence: v,
                    }),
                }
            }
        }
        Replications {
            count: runs.len(),
            findings: tallies,
            conditions,
            pattern_matches: runs.iter().map(|r| r.pattern_matches).collect(),
        }
    }
}

/// How many of the paper's 16 cells (its table's conditions, arousal and
/// valence) have the paper's significance at p < 0.05 in `results`; a
/// condition the run lacks matches in none of its cells.
pub fn pattern_matches(results: &MoodResults) -> usize {
    super::report::PAPER_TABLE
        .iter()
        .map(|&(name, _, pa, _, pv)| {
            find(results, name).map_or(0, |c| {
                usize::from(significant(&c.arousal) == (pa < 0.05))
                    + usize::from(significant(&c.valence) == (pv < 0.05))
            })
        })
        .sum()
}

fn find<'a>(results: &'a MoodResults, name: &str) -> Option<&'a ConditionResult> {
    results.conditions.iter().find(|c| c.name == name)
}

fn significant(s: &Comparison) -> bool {
    s.p.is_some_and(|p| p < 0.05)
}

/// One of the paper's findings, checked against a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    /// What the paper found.
    pub claim: String,
    /// Whether this run shows it (alpha = 0.05).
    pub holds: bool,
    /// The figures it rests on.
    pub detail: String,
}

/// Each of the paper's findings, and the directions the mood must take,
/// checked against one run.
pub fn findings(results: &MoodResults) -> Vec<Finding> {
    let mut out = Vec::new();
    let Some(none) = find(results, "no-core") else {
        return out;
    };
    let p = |s: &Comparison| s.p.map_or("-".to_owned(), p_text);
    let mut push = |claim: String, holds: bool, detail: String| {
        out.push(Finding {
            claim,
            holds,
            detail,
        })
    };
    for (name, raises) in [("excitatory", true), ("inhibitory", false)] {
        if let Some(c) = find(results, name) {
            push(
                format!("the {name} core changes the mood's arousal, not its valence"),
                significant(&c.arousal) && !significant(&c.valence),
                format!(
                    "arousal p = {}, valence p = {}",
                    p(&c.arousal),
                    p(&c.valence)
                ),
            );
            push(
                format!(
                    "the {name} core {} arousal against No Core",
                    if raises { "raises" } else { "lowers" }
                ),
                (c.arousal.median > none.arousal.median) == raises
                    && c.arousal.median != none.arousal.median,
                format!(
                    "median {:.3} against {:.3}",
                    c.arousal.median, none.arousal.median
                ),
            );
        }
    }
    if let Some(c) = find(results, "patient") {
        push(
            "the patient core changes valence a little, arousal not".to_owned(),
            !significant(&c.arousal) && significant(&c.valence),
            format!(
                "arousal p = {}, valence p = {}",
                p(&c.arousal),
                p(&c.valence)
            ),
        );
    }
    if let Some(c) = find(results, "impatient") {
        push(
            "the impatient core changes both arousal and valence".to_owned(),
            significant(&c.arousal) && significant(&c.valence),
            format!(
                "arousal p = {}, valence p = {}",
                p(&c.arousal),
                p(&c.valence)
            ),
        );
        push(
            "the impatient core lowers valence over an interaction".to_owned(),
            c.valence.change_over_interaction < none.valence.change_over_interaction,
            format!(
                "mean change {:+.4} against No Core's {:+.4}",
                c.valence.change_over_interaction, none.valence.change_over_interaction
            ),
        );
    }
    if let Some(c) = find(results, "impatient-inhibitory") {
        push(
            "impatient with inhibitory changes both arousal and valence".to_owned(),
            significant(&c.arousal) && significant(&c.valence),
            format!(
                "arousal p = {}, valence p = {}",
                p(&c.arousal),
                p(&c.valence)
            ),
        );
    }
    out
}

/// The statistics and findings of one run (without replications).
pub(crate) fn results_of(spec: &MoodExperimentSpec, run: &MoodRun) -> Result<MoodResults> {
    let conditions = compare(run, spec.sampling)?;
    let mut results = MoodResults {
        samples_per_condition: conditions.first().map_or(0, |c| c.samples),
        sampling: spec.sampling,
        mood: spec.mood,
        source: spec.source,
        clips: run.clips.len(),
        chunks: run.clips.iter().map(|c| c.chunks.len()).max().unwrap_or(0),
        order: spec.order,
        conditions,
        findings: Vec::new(),
        pattern_matches: 0,
        replications: None,
    };
    results.findings = findings(&results);
    results.pattern_matches = pattern_matches(&results);
    Ok(results)
}

/// A p-value as the report prints it.
pub(super) fn p_text(p: f64) -> String {
    if p < 0.001 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}
