//! The chain from personality to offers, measured on a paired crowd's own
//! session states: how much the robots' moods differ at their updates, how
//! steeply the frozen actor's update responds to the mood in those states,
//! what that predicts for the offers, and what they did.
//!
//! For participant p, who met the robots of conditions a and b, update k
//! of each negotiation was chosen in state (mood m_k, offer h_k), by the
//! actor u_a of a's robot (u_b of b's; the same actor unless the
//! personalities play policies of their own). Over the updates both
//! negotiations had (k < min(n_a, n_b)):
//! - the **policy** difference is what b's actor does differently in a's
//!   states: mean_k [u_b(m^a_k, h^a_k) - u_a(m^a_k, h^a_k)], u in points
//!   (exactly 0 with one actor, and then left out);
//! - the **predicted** difference is the linear one, the policy difference
//!   plus b's actor's slopes at a's state times the mood difference:
//!   policy + mean_k S_b(m^a_k, h^a_k) . (m^b_k - m^a_k) (the linear part of
//!   the counterfactual below, u_b(m^b, h^a) - u_b(m^a, h^a) being the
//!   mood's);
//! - the **counterfactual** difference replays a's states through b's
//!   actor with b's moods: mean_k [u_b(m^b_k, h^a_k) - u_a(m^a_k, h^a_k)];
//! - the **observed** difference is b's points per update minus a's.
//!
//! The first three hold the offers as a's were, so they measure the mood's
//! (and the policy's) direct effect on each decision; the observed one also
//! carries what different offers did to the rest of the negotiation. Each
//! is a paired difference over participants with its 95 % interval.

use affcore_components::negotiation::{PlainActor, Split, policy_state};
use affcore_components::stats::{PairedDifference, paired_difference};
use serde::{Deserialize, Serialize};

use super::{CrowdPolicies, CrowdRecord, CrowdSpec};
use crate::experiments::pretrain::{Sensitivity, sensitivity};
use crate::experiments::study::points_per_update;

/// The chain between two conditions of a paired crowd (b against a).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChainLink {
    /// The first condition.
    pub a: String,
    /// The second.
    pub b: String,
    /// Participants with an update in both negotiations.
    pub participants: usize,
    /// The robots' mean mood arousal at their updates, b minus a.
    pub mood_arousal: Option<PairedDifference>,
    /// The same for valence.
    pub mood_valence: Option<PairedDifference>,
    /// The actor's slopes on a's session states (points per unit).
    pub slopes_a: Sensitivity,
    /// The actor's slopes on b's session states.
    pub slopes_b: Sensitivity,
    /// b's actor against a's on a's states, in points per update (only
    /// where the two robots play different policies).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<PairedDifference>,
    /// Slope times mood difference (plus the policy difference), in points
    /// per update.
    pub predicted: Option<PairedDifference>,
    /// a's states replayed through b's actor with b's moods, in points per
    /// update.
    pub counterfactual: Option<PairedDifference>,
    /// b's points per update minus a's, as played.
    pub observed: Option<PairedDifference>,
}

/// A negotiation's update states: (mood, offer) of each update.
fn states(r: &CrowdRecord) -> Vec<[f32; 4]> {
    r.moods
        .iter()
        .zip(&r.offers)
        .map(|(&mood, &points)| policy_state(mood, Split::offering(points / 100.0)))
        .collect()
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// An actor's update in points.
fn points(actor: &PlainActor, s: [f32; 4]) -> f64 {
    100.0 * actor.max_step * f64::from(actor.act(s))
}

/// The chain between every two conditions of a paired crowd's records,
/// through the actors the robots played (finished sessions only).
pub fn chain_links(
    spec: &CrowdSpec,
    records: &[CrowdRecord],
    policies: &CrowdPolicies,
) -> Vec<ChainLink> {
    let pairs = super::analysis::participant_pairs(spec, records);
    let mut links = Vec::new();
    for (a, b, met) in pairs {
        let (actor, other) = (policies.of(&a), policies.of(&b));
        let personal = actor != other;
        // Each negotiation's update states, built once.
        let met: Vec<_> = met
            .into_iter()
            .filter(|(x, y)| !x.moods.is_empty() && !y.moods.is_empty())
            .map(|(x, y)| (x, y, states(x), states(y)))
            .collect();
        let slope = |s: Vec<[f32; 4]>, u: &PlainActor| sensitivity(&s, u.max_step, |x| u.act(x));
        let slopes_a = slope(
            met.iter().flat_map(|p| p.2.iter().copied()).collect(),
            actor,
        );
        let slopes_b = slope(
            met.iter().flat_map(|p| p.3.iter().copied()).collect(),
            other,
        );
        let mood = |d: usize| {
            let diffs: Vec<f64> = met
                .iter()
                .filter_map(|(x, y, ..)| {
                    Some(mean(y.moods.iter().map(|m| m[d]))? - mean(x.moods.iter().map(|m| m[d]))?)
                })
                .collect();
            paired_difference(&diffs).ok()
        };
        let (mut policy, mut predicted, mut counterfactual, mut observed) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (x, y, sx, sy) in &met {
            let k = sx.len().min(sy.len());
            let each = |f: &dyn Fn(usize) -> f64| mean((0..k).map(f));
            // With one actor the policy difference is exactly 0.
            let own = |i: usize| {
                if personal {
                    points(other, sx[i]) - points(actor, sx[i])
                } else {
                    0.0
                }
            };
            policy.extend(each(&own));
            // The mood's part through the actor that meets b's moods: b's.
            predicted.extend(each(&|i| {
                let s = sensitivity(&sx[i..=i], other.max_step, |s| other.act(s));
                s.arousal * (y.moods[i][0] - x.moods[i][0])
                    + s.valence * (y.moods[i][1] - x.moods[i][1])
                    + own(i)
            }));
            counterfactual.extend(each(&|i| {
                let mut swapped = sx[i];
                swapped[0] = sy[i][0];
                swapped[1] = sy[i][1];
                points(other, swapped) - points(actor, sx[i])
            }));
            observed.extend(
                points_per_update(&y.offers)
                    .zip(points_per_update(&x.offers))
                    .map(|(py, px)| py - px),
            );
        }
        links.push(ChainLink {
            a,
            b,
            participants: met.len(),
            mood_arousal: mood(0),
            mood_valence: mood(1),
            slopes_a,
            slopes_b,
            policy: personal.then(|| paired_difference(&policy).ok()).flatten(),
            predicted: paired_difference(&predicted).ok(),
            counterfactual: paired_difference(&counterfactual).ok(),
            observed: paired_difference(&observed).ok(),
        });
    }
    links
}
