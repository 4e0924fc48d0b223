//! What the pre-training's runs say: how the policy's offers follow its
//! mood input, each policy's learning against the paper's description, and
//! the smoothing of the training curve.

use serde::{Deserialize, Serialize};

use super::{EpisodeStats, Evaluation, PretrainSpec, Pretrained, play_evaluation};

/// How the policy's offer update responds to each part of its state,
/// measured on the states it meets: the mean slope of the update (points
/// added to the participant's share) per unit of mood arousal, of mood
/// valence and of the participant's share already offered, by central
/// differences of +-0.05 around each state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sensitivity {
    /// Points per unit of arousal.
    pub arousal: f64,
    /// Points per unit of valence.
    pub valence: f64,
    /// Points per unit of the participant's share.
    pub offer: f64,
    /// The mean update, in points.
    pub mean_update: f64,
    /// States measured.
    pub states: usize,
}

/// The slopes of `policy` (state -> action in [-1, 1], times `max_step`)
/// over `states`.
pub fn sensitivity(
    states: &[[f32; 4]],
    max_step: f64,
    mut policy: impl FnMut([f32; 4]) -> f32,
) -> Sensitivity {
    const H: f32 = 0.05;
    let points = |a: f32| 100.0 * max_step * f64::from(a);
    let mut sum = Sensitivity::default();
    for &s in states {
        let mut slope = |i: usize| {
            let (mut up, mut down) = (s, s);
            up[i] += H;
            down[i] -= H;
            if i == 3 {
                up[2] = 1.0 - up[3];
                down[2] = 1.0 - down[3];
            }
            (points(policy(up)) - points(policy(down))) / f64::from(2.0 * H)
        };
        sum.arousal += slope(0);
        sum.valence += slope(1);
        sum.offer += slope(3);
        sum.mean_update += points(policy(s));
    }
    let n = states.len().max(1) as f64;
    Sensitivity {
        arousal: sum.arousal / n,
        valence: sum.valence / n,
        offer: sum.offer / n,
        mean_update: sum.mean_update / n,
        states: states.len(),
    }
}

/// One replication's figures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Replication {
    /// The seed its start states, episodes and learner were drawn from.
    pub seed: u64,
    /// The trained policy on fresh episodes without noise.
    #[serde(rename = "final")]
    pub final_: Evaluation,
    /// Mean rounds over the first and the last window of training episodes
    /// (the learning curve's two ends; [`smoothing`] episodes each).
    pub rounds_first: f64,
    /// ... and over the last window.
    pub rounds_last: f64,
    /// How its update responds to its state.
    pub sensitivity: Sensitivity,
}

impl Replication {
    /// Whether it learned what the paper describes: negotiations per
    /// episode falling, to at most 11 rounds, with final offers of 40-60 %.
    pub fn as_the_paper(&self) -> bool {
        self.rounds_last < self.rounds_first
            && self.final_.mean_rounds <= 11.0
            && (0.4..=0.6).contains(&self.final_.mean_offer)
    }
}

/// The mean rounds of the first and the last window of a learning curve.
pub(super) fn curve_ends(curve: &[EpisodeStats]) -> (f64, f64) {
    let width = smoothing(curve.len()).min(curve.len()).max(1);
    let mean =
        |w: &[EpisodeStats]| w.iter().map(|e| e.rounds as f64).sum::<f64>() / w.len().max(1) as f64;
    (
        mean(&curve[..width.min(curve.len())]),
        mean(&curve[curve.len().saturating_sub(width)..]),
    )
}

/// Evaluates a trained policy as a replication reports it: one pass over
/// the evaluation episodes gives both its figures and the states its slopes
/// are measured on.
pub fn assess(
    spec: &PretrainSpec,
    starts: &[[f64; 2]],
    seed: u64,
    trained: &Pretrained,
) -> Replication {
    let actor = trained.ddpg.actor.plain(spec.env.max_step);
    let mut visited = Vec::new();
    let final_ = play_evaluation(
        spec,
        starts,
        seed,
        spec.evaluation,
        |s| actor.act(s),
        |s| visited.push(s),
    );
    let (rounds_first, rounds_last) = curve_ends(&trained.curve);
    Replication {
        seed,
        final_,
        rounds_first,
        rounds_last,
        sensitivity: sensitivity(&visited, spec.env.max_step, |s| actor.act(s)),
    }
}

/// Means of `f` over windows of `width` episodes, at each window's last
/// episode.
pub fn moving_average(
    curve: &[EpisodeStats],
    width: usize,
    f: impl Fn(&EpisodeStats) -> f64,
) -> Vec<(f64, f64)> {
    let width = width.max(1);
    let mut out = Vec::new();
    let mut sum = 0.0;
    for (i, e) in curve.iter().enumerate() {
        sum += f(e);
        if i >= width {
            sum -= f(&curve[i - width]);
        }
        if i + 1 >= width {
            out.push((e.episode as f64, sum / width as f64));
        }
    }
    out
}

/// The width of the moving averages of the learning curves.
pub fn smoothing(episodes: usize) -> usize {
    (episodes / 30).clamp(1, 100)
}
