//! A crowd's figures from its sessions' records (the study's figures, one
//! definition for both): per condition, per pair of conditions, paired
//! per participant.

use std::collections::BTreeMap;

use affcore_components::negotiation::Outcome;
use affcore_components::stats::{PairedDifference, hedges_g, paired_difference};
use serde::{Deserialize, Serialize};

use crate::experiments::study::{
    ConditionResults, Estimate, Game, negotiation_figures, points_per_update,
};

use super::{CrowdRecord, CrowdSpec};

/// One condition's figures over the crowd (points are the participant's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdCondition {
    /// The condition.
    pub condition: String,
    /// Sessions.
    pub sessions: usize,
    /// The study's figures: success rate, interactions, offers.
    #[serde(flatten)]
    pub figures: ConditionResults,
    /// The robot's final mood arousal.
    pub mood_arousal: Estimate,
    /// The robot's final mood valence.
    pub mood_valence: Estimate,
    /// Points added to the participant's share per update, one value per
    /// negotiation with an update.
    pub update: Estimate,
}

/// Hedges' g between two conditions, over their sessions: for `a` against
/// `b`, (mean b - mean a) over the pooled standard deviation, small-sample
/// corrected.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConditionPair {
    /// The first condition.
    pub a: String,
    /// The second.
    pub b: String,
    /// Interactions (rejections before acceptance, accepted negotiations).
    pub interactions: Option<f64>,
    /// Points added per update.
    pub update: Option<f64>,
}

/// What the robot of condition `b` does differently from the robot of
/// condition `a` to the same participants (a paired crowd): each figure is
/// the mean over participants of b's value minus a's, with its 95 % paired
/// t interval; `None` where fewer than two participants have both values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairedEffect {
    /// The first condition.
    pub a: String,
    /// The second.
    pub b: String,
    /// Participants who met both robots.
    pub participants: usize,
    /// Points added to the participant's share per update (participants
    /// with an update in both negotiations).
    pub points_per_update: Option<PairedDifference>,
    /// Rejections before acceptance with aborted negotiations censored at
    /// the limit (20), not dropped: the restricted mean of the rounds to
    /// acceptance.
    pub rounds_to_acceptance: Option<PairedDifference>,
    /// Success (1 accepted, 0 aborted).
    pub success: Option<PairedDifference>,
    /// The final offer of aborted negotiations, in points (participants
    /// who rejected both robots' every offer).
    pub final_offer_if_aborted: Option<PairedDifference>,
}

/// Two conditions (a, b) and the participants' sessions with each robot.
pub(super) type ConditionsMet<'r> = (String, String, Vec<(&'r CrowdRecord, &'r CrowdRecord)>);

/// The participants of a paired crowd who finished a session with both
/// robots, for every two conditions (a, b) in the scenario's order.
pub(super) fn participant_pairs<'r>(
    spec: &CrowdSpec,
    records: &'r [CrowdRecord],
) -> Vec<ConditionsMet<'r>> {
    let mut seats: BTreeMap<usize, BTreeMap<&str, &CrowdRecord>> = BTreeMap::new();
    for r in records
        .iter()
        .filter(|r| r.fault.is_none() && r.outcome.is_some())
    {
        seats
            .entry(spec.person(r.index))
            .or_default()
            .insert(r.condition.as_str(), r);
    }
    condition_pairs(spec)
        .into_iter()
        .map(|(a, b)| {
            let met = seats
                .values()
                .filter_map(|s| Some((*s.get(a)?, *s.get(b)?)))
                .collect();
            (a.to_owned(), b.to_owned(), met)
        })
        .collect()
}

/// The crowd's conditions, each once, in the scenario's order.
fn distinct_conditions(spec: &CrowdSpec) -> Vec<&str> {
    let mut names: Vec<&str> = Vec::new();
    for c in &spec.conditions {
        if !names.contains(&c.as_str()) {
            names.push(c);
        }
    }
    names
}

/// Every two distinct conditions (a before b in the scenario's order).
fn condition_pairs(spec: &CrowdSpec) -> Vec<(&str, &str)> {
    let names = distinct_conditions(spec);
    let mut pairs = Vec::new();
    for (i, a) in names.iter().enumerate() {
        for b in &names[i + 1..] {
            pairs.push((*a, *b));
        }
    }
    pairs
}

/// The paired effects between every two conditions of a paired crowd's
/// records (finished sessions only; a participant counts for a pair when
/// both of its sessions finished).
pub fn paired_effects(spec: &CrowdSpec, records: &[CrowdRecord]) -> Vec<PairedEffect> {
    let difference = |pairs: &[(&CrowdRecord, &CrowdRecord)],
                      f: &dyn Fn(&CrowdRecord) -> Option<f64>| {
        let d: Vec<f64> = pairs
            .iter()
            .filter_map(|(a, b)| Some(f(b)? - f(a)?))
            .collect();
        paired_difference(&d).ok()
    };
    let accepted = |r: &CrowdRecord| r.outcome == Some(Outcome::Accepted);
    participant_pairs(spec, records)
        .into_iter()
        .map(|(a, b, pairs)| PairedEffect {
            a,
            b,
            participants: pairs.len(),
            points_per_update: difference(&pairs, &|r| points_per_update(&r.offers)),
            rounds_to_acceptance: difference(&pairs, &|r| Some(r.rejections as f64)),
            success: difference(&pairs, &|r| Some(f64::from(u8::from(accepted(r))))),
            final_offer_if_aborted: difference(&pairs, &|r| {
                (!accepted(r)).then(|| r.offers.last().copied()).flatten()
            }),
        })
        .collect()
}

/// Everything a crowd's `results.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdResults {
    /// The scenario.
    pub scenario: String,
    /// The run's seed.
    pub seed: u64,
    /// Sessions.
    pub sessions: usize,
    /// Session-chunks run.
    pub session_chunks: usize,
    /// Offers made.
    pub offers: usize,
    /// Per condition, in the scenario's order.
    pub conditions: Vec<CrowdCondition>,
    /// Hedges' g between every pair of conditions, in the scenario's order.
    pub hedges_g: Vec<ConditionPair>,
    /// With `paired = true`: what each robot does differently to the same
    /// participants, for every pair of conditions.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub paired: Vec<PairedEffect>,
    /// With `paired = true`, in a whole run (a merge has no actor): the
    /// chain from mood to offers on the sessions' own states.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub chain: Vec<super::chain::ChainLink>,
    /// Participants per acceptance model.
    pub acceptance_models: BTreeMap<String, usize>,
    /// Sessions skipped for a fault (with `faults = "skip"`), left out of
    /// the figures above.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub skipped: Vec<SkippedSession>,
}

/// A session skipped for a fault.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkippedSession {
    /// The session's index.
    pub index: usize,
    /// The fault, in words.
    pub fault: String,
}

/// The figures of a crowd's records (all of its sessions, in index order).
pub fn crowd_results(
    spec: &CrowdSpec,
    scenario: &str,
    seed: u64,
    records: &[CrowdRecord],
) -> CrowdResults {
    let skipped = records
        .iter()
        .filter_map(|r| {
            r.fault.as_ref().map(|f| SkippedSession {
                index: r.index,
                fault: f.clone(),
            })
        })
        .collect();
    let records: Vec<CrowdRecord> = records
        .iter()
        .filter(|r| r.fault.is_none())
        .cloned()
        .collect();
    let records = &records[..];
    let mut conditions = Vec::new();
    let interactions =
        |r: &CrowdRecord| (r.outcome == Some(Outcome::Accepted)).then_some(r.rejections as f64);
    let update = |r: &CrowdRecord| points_per_update(&r.offers);
    let values = |name: &str, f: &dyn Fn(&CrowdRecord) -> Option<f64>| -> Vec<f64> {
        records
            .iter()
            .filter(|r| r.condition == name)
            .filter_map(f)
            .collect()
    };
    for name in distinct_conditions(spec) {
        let of: Vec<&CrowdRecord> = records.iter().filter(|r| r.condition == name).collect();
        let games: Vec<Game<'_>> = of
            .iter()
            .map(|r| Game {
                outcome: r.outcome,
                rejections: r.rejections,
                offers: &r.offers,
            })
            .collect();
        conditions.push(CrowdCondition {
            condition: name.to_owned(),
            sessions: of.len(),
            figures: negotiation_figures(&games),
            mood_arousal: Estimate::of(
                &of.iter()
                    .filter_map(|r| r.mood.map(|m| m[0]))
                    .collect::<Vec<_>>(),
            ),
            mood_valence: Estimate::of(
                &of.iter()
                    .filter_map(|r| r.mood.map(|m| m[1]))
                    .collect::<Vec<_>>(),
            ),
            update: Estimate::of(&values(name, &update)),
        });
    }
    let g = |a: &str, b: &str, f: &dyn Fn(&CrowdRecord) -> Option<f64>| {
        hedges_g(&values(b, f), &values(a, f))
            .ok()
            .filter(|g| g.is_finite())
    };
    let hedges = condition_pairs(spec)
        .into_iter()
        .map(|(a, b)| ConditionPair {
            a: a.to_owned(),
            b: b.to_owned(),
            interactions: g(a, b, &interactions),
            update: g(a, b, &update),
        })
        .collect();
    let mut acceptance_models = BTreeMap::new();
    for r in records {
        *acceptance_models.entry(r.acceptance.clone()).or_insert(0) += 1;
    }
    let paired = if spec.paired {
        paired_effects(spec, records)
    } else {
        Vec::new()
    };
    CrowdResults {
        scenario: scenario.to_owned(),
        seed,
        sessions: records.len(),
        session_chunks: records.iter().map(|r| r.chunks).sum(),
        offers: records.iter().map(|r| r.offers.len()).sum(),
        conditions,
        hedges_g: hedges,
        paired,
        chain: Vec::new(),
        acceptance_models,
        skipped,
    }
}
