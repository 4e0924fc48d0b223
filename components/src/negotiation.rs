//! The Ultimatum Game as the paper plays it, and the offline environment
//! the negotiation policy is pre-trained in.
//!
//! NICO and the participant split 100 points (5 points buy a bonbon). NICO
//! proposes; its first offer is random with at most 20 points for the
//! participant. On a rejection NICO asks for reasons, watches the
//! participant's affect, and updates its offer; the negotiation ends on
//! acceptance, or is aborted with no points for anyone after 20 consecutive
//! rejections. Shares are fractions of the 100 points in [0, 1].
//!
//! # The offline environment
//! The paper pre-trains with a stochastic acceptance model (p = 1 for a
//! participant share >= 0.7, p = the share in [0.5, 0.7), 0.1 in
//! [0.4, 0.5), 0 below) and states built from perceived clips plus 500
//! random arousal-valence samples, "each decayed into a trajectory" as a
//! respondent facing consecutive unfair offers. It gives neither the decay
//! nor how an offer moves the respondent; here (every constant is a field of
//! [`PretrainEnvConfig`]):
//!
//! - a start state s0 (a perceived arousal-valence, or a standard-normal
//!   draw clipped to [-1, 1]) decays over consecutive rejections towards a
//!   target u: s_k = u + (s0 - u) exp(-`decay` k). By default u is the
//!   affect of a wronged respondent, `unfair` = (0.5, -0.8) (aroused,
//!   displeased); the option `neutral` decays towards (0, 0) as the paper's
//!   decay function y = exp(-tau t) does (see [`DecayTarget`]);
//! - the offer itself moves the respondent: the mood after rejecting an offer
//!   with participant share h is s_k + `fairness` (h - 0.5) (-0.5, 1), clipped
//!   to [-1, 1]: a fairer offer calms and pleases, an unfair one agitates and
//!   displeases. The robot's mood follows the respondent's affect (the mood
//!   pipeline's job), so this is the mood the policy sees.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::perception::{normal, unit};

/// Points to split.
pub const POINTS: u32 = 100;
/// Points a bonbon costs.
pub const POINTS_PER_BONBON: u32 = 5;
/// Consecutive rejections after which the negotiation is aborted.
pub const MAX_REJECTIONS: usize = 20;
/// The first offer gives the participant at most this share.
pub const FIRST_OFFER_MAX: f64 = 0.2;

/// An offer: the robot's and the participant's shares (summing to 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Split {
    /// The robot's share r.
    pub robot: f64,
    /// The participant's share h.
    pub participant: f64,
}

impl Split {
    /// The split that gives the participant `h` (clipped to [0, 1]).
    pub fn offering(h: f64) -> Split {
        let h = h.clamp(0.0, 1.0);
        Split {
            robot: 1.0 - h,
            participant: h,
        }
    }

    /// The participant's points, rounded to whole bonbons' worth of 5.
    pub fn participant_points(&self) -> u32 {
        let points = (self.participant * f64::from(POINTS) / f64::from(POINTS_PER_BONBON)).round()
            as u32
            * POINTS_PER_BONBON;
        points.min(POINTS)
    }
}

/// The robot's first offer: at most 20 points for the participant, drawn
/// from `rng` ([`FirstOffer::Uniform`]).
pub fn first_offer(rng: &mut ChaCha8Rng) -> Split {
    FirstOffer::Uniform.draw(rng)
}

/// How the robot's first offer is drawn. The paper: "a random unfair offer
/// with at the most 20 points offered to the respondent"; its Table V has
/// first offers of 14-15 points (standard errors 0.9-1.2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FirstOffer {
    /// Any share up to 20 points, uniformly: mean 10 points.
    #[default]
    Uniform,
    /// One to four whole bonbons (5, 10, 15 or 20 points), each equally
    /// likely: mean 12.5 points, standard deviation 5.6. The game is played
    /// for bonbons, and an offer of none is no offer.
    Bonbons,
}

impl FirstOffer {
    /// A first offer drawn from `rng` (one uniform draw either way, so the
    /// readings share their streams).
    pub fn draw(self, rng: &mut ChaCha8Rng) -> Split {
        let u = unit(rng);
        match self {
            FirstOffer::Uniform => Split::offering(FIRST_OFFER_MAX * u),
            FirstOffer::Bonbons => {
                let bonbons = (1.0 + (4.0 * u).floor()).min(4.0);
                Split::offering(bonbons * f64::from(POINTS_PER_BONBON) / f64::from(POINTS))
            }
        }
    }
}

/// The paper's acceptance model: the probability that a participant accepts
/// a share `h`.
pub fn paper_acceptance(h: f64) -> f64 {
    if h >= 0.7 {
        1.0
    } else if h >= 0.5 {
        h
    } else if h >= 0.4 {
        0.1
    } else {
        0.0
    }
}

/// How a negotiation ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// The participant accepted an offer.
    Accepted,
    /// 20 consecutive rejections: nobody gets anything.
    Aborted,
}

/// The reward's weights (the paper names the terms, not their scales).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct RewardConfig {
    /// Offer reward: paid when a new offer raises the participant's share
    /// while the robot keeps more than half.
    pub offer: f64,
    /// Mood reward: the cosine distance between the previous and the new
    /// mood, signed by the change of valence (a positive change rewarded),
    /// times this.
    pub mood: f64,
    /// On acceptance: the robot's share times this.
    pub accepted: f64,
    /// On abort: minus this.
    pub aborted: f64,
    /// How the offer reward is counted.
    pub offer_rule: OfferRule,
}

/// How the offer reward is counted (the paper: "intermediate positive
/// rewards if the new offer increases the respondent's share while keeping
/// the robot's share > 50 %"; it gives no scale).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OfferRule {
    /// `offer` times the rise of the participant's share below one half:
    /// the shaping of a whole negotiation is at most `offer` / 2 however
    /// many raises it takes, so it guides the policy towards fair offers
    /// without paying it to creep up in small steps.
    #[default]
    PerPoint,
    /// `offer` for every raise, however small: the sum grows with the
    /// number of raises, and the learned policy takes more rounds as it
    /// learns (kept to show the difference).
    PerRaise,
}

impl Default for RewardConfig {
    /// Every field a scenario leaves out.
    fn default() -> Self {
        RewardConfig {
            // Per point (the default rule): at most 0.25 over a
            // negotiation, half of what an accepted even split pays the
            // robot.
            offer: 0.5,
            // The cosine distance between two moods near neutral can swing
            // by up to 2 from one chunk to the next; at weight 0.5 that
            // noise drowns the payoff (at most 1) and training settles on
            // over-generous offers.
            mood: 0.1,
            accepted: 1.0,
            aborted: 1.0,
            offer_rule: OfferRule::PerPoint,
        }
    }
}

/// 1 - cos(a, b), 0 when either is the zero vector.
pub fn cosine_distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    let na = (a[0] * a[0] + a[1] * a[1]).sqrt();
    let nb = (b[0] * b[0] + b[1] * b[1]).sqrt();
    if na == 0.0 || nb == 0.0 {
        return 0.0;
    }
    1.0 - (a[0] * b[0] + a[1] * b[1]) / (na * nb)
}

impl RewardConfig {
    /// The offer reward for moving from `previous` to `next`.
    pub fn offer_reward(&self, previous: Split, next: Split) -> f64 {
        match self.offer_rule {
            OfferRule::PerPoint => {
                self.offer * (next.participant.min(0.5) - previous.participant.min(0.5)).max(0.0)
            }
            OfferRule::PerRaise => {
                if next.participant > previous.participant && next.robot > 0.5 {
                    self.offer
                } else {
                    0.0
                }
            }
        }
    }

    /// The mood reward for a change of mood (arousal, valence).
    pub fn mood_reward(&self, previous: [f64; 2], next: [f64; 2]) -> f64 {
        let sign = (next[1] - previous[1]).signum();
        if next[1] == previous[1] {
            return 0.0;
        }
        self.mood * sign * cosine_distance(previous, next)
    }
}

/// The offline environment's dynamics.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct PretrainEnvConfig {
    /// What consecutive rejections decay a respondent's affect towards.
    #[serde(default)]
    pub decay_towards: DecayTarget,
    /// The affect of a wronged respondent (the target of
    /// [`DecayTarget::Unfair`]).
    #[serde(default = "unfair")]
    pub unfair: [f64; 2],
    /// Rate of that decay per rejection.
    #[serde(default = "decay")]
    pub decay: f64,
    /// How far an offer's fairness moves the affect.
    #[serde(default = "fairness")]
    pub fairness: f64,
    /// Largest change of the participant's share per update (the action
    /// range: the actor's output in [-1, 1] times this).
    #[serde(default = "max_step")]
    pub max_step: f64,
    /// Which mood the policy sees in an episode.
    #[serde(default)]
    pub mood: EpisodeMoodSource,
    /// Who answers in an episode: none, the paper's rule with the decayed
    /// start state as the respondent's affect (the paper's environment); or
    /// a simulated participant of this acceptance model, drawn afresh each
    /// episode, whose own answers and reactions (the last of
    /// [`REACTION_CHUNKS`] chunks) replace both.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub respondent: Option<crate::respondents::AcceptanceModel>,
    /// How an episode's first offer is drawn.
    #[serde(default)]
    pub first_offer: FirstOffer,
}

/// The chunks of a respondent's reaction in a pre-training episode (the
/// study's and the crowd's default watch); the last is the affect.
pub const REACTION_CHUNKS: usize = 3;

/// Which mood the policy sees in a pre-training episode. The paper builds
/// its pre-training states from the Perception-GWR's winners on videos and
/// decayed random samples, without the mood network; in its sessions the
/// policy sees the mood network's mean.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EpisodeMoodSource {
    /// The respondent's affect itself ([`respondent_affect`]): the robot's
    /// mood is taken to follow it.
    #[default]
    Respondent,
    /// The robot's own pipeline watching the respondent: the respondent's
    /// affect rendered into features, perceived, remembered and learned by
    /// a No Core mood, as a session does ([`EpisodeMood`]); so the policy
    /// learns on moods like those it meets in sessions.
    Robot,
}

/// The robot's mood in a pre-training episode when it comes from the
/// robot's own pipeline ([`EpisodeMoodSource::Robot`]).
pub trait EpisodeMood: Send {
    /// The robot's mood after watching the respondent show `affect` (a
    /// reaction that builds up over the chunks the robot watches).
    fn watch(&mut self, affect: [f64; 2]) -> [f64; 2];
}

/// Makes one episode's [`EpisodeMood`] from the episode's seed.
pub trait EpisodeMoodMaker: Send + Sync + std::fmt::Debug {
    /// The robot's pipeline for the episode of `seed` (a new respondent).
    fn make(&self, seed: u64) -> Box<dyn EpisodeMood>;
}

/// An episode's pipeline (shown by name only).
struct Watcher(Box<dyn EpisodeMood>);

impl std::fmt::Debug for Watcher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("the robot's mood pipeline")
    }
}

/// What the start state of a pre-training episode decays towards over
/// consecutive rejections (the paper: "each added sample undergoes an
/// interaction decay (forming a trajectory) simulating robot mood").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DecayTarget {
    /// The affect of a wronged respondent, `unfair`: every rejection turns
    /// the affect towards aroused displeasure, whatever the offer (the
    /// paper: "a respondent that witnesses consecutive unfair offers from
    /// the robot and rejects them"). The mood then tells how long the
    /// negotiation has run, which the offer alone does not.
    #[default]
    Unfair,
    /// Neutral (0, 0): the paper's one decay function, y = exp(-tau t),
    /// which scales a state towards neutral as the interaction goes on (its
    /// time perception). The displeasure comes from the offers themselves
    /// (the `fairness` shift).
    Neutral,
}

fn unfair() -> [f64; 2] {
    [0.5, -0.8]
}
fn decay() -> f64 {
    0.15
}
fn fairness() -> f64 {
    0.8
}
fn max_step() -> f64 {
    // 20 points. The paper gives no range. With it the policy learns an
    // offer it aims at (about an even split) and how far to move towards
    // it, and stops there. With one bonbon's worth (0.05) pre-training
    // gives the paper's learning curve (about 15 negotiations per episode
    // falling to about 10), but the actor saturates at its bound: it
    // raises by 5 points in every state, the fixed-increment baseline,
    // and never stops raising (a hold-out participant is offered 97
    // points).
    0.2
}

impl Default for PretrainEnvConfig {
    fn default() -> Self {
        PretrainEnvConfig {
            decay_towards: DecayTarget::Unfair,
            unfair: unfair(),
            decay: decay(),
            fairness: fairness(),
            max_step: max_step(),
            mood: EpisodeMoodSource::Respondent,
            respondent: None,
            first_offer: FirstOffer::Uniform,
        }
    }
}

/// The affect of a respondent who started at `start` after rejecting
/// `rejections` offers, the last of them `offer` (see the module
/// documentation).
pub fn respondent_affect(
    config: &PretrainEnvConfig,
    start: [f64; 2],
    rejections: usize,
    offer: Split,
) -> [f64; 2] {
    let y = (-config.decay * rejections as f64).exp();
    let shift = config.fairness * (offer.participant - 0.5);
    let u = match config.decay_towards {
        DecayTarget::Neutral => [0.0, 0.0],
        DecayTarget::Unfair => config.unfair,
    };
    [
        (u[0] + (start[0] - u[0]) * y - 0.5 * shift).clamp(-1.0, 1.0),
        (u[1] + (start[1] - u[1]) * y + shift).clamp(-1.0, 1.0),
    ]
}

/// What a respondent shows over `chunks` chunks after a rejection whose
/// affect is `target`: the reaction builds up over the first two chunks.
pub fn reaction_chunks(target: [f64; 2], chunks: usize) -> Vec<[f64; 2]> {
    (0..chunks)
        .map(|k| {
            let w = ((k + 1) as f64 / 2.0).min(1.0);
            [w * target[0], w * target[1]]
        })
        .collect()
}

/// The state the policy sees: the mood and the rejected offer, as
/// (arousal, valence, robot share, participant share).
pub fn policy_state(mood: [f64; 2], offer: Split) -> [f32; 4] {
    [
        mood[0] as f32,
        mood[1] as f32,
        offer.robot as f32,
        offer.participant as f32,
    ]
}

/// Standard-normal arousal-valence samples clipped to [-1, 1] (the paper's
/// 500 random start states).
pub fn random_starts(n: usize, seed: u64) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            [
                normal(&mut rng).clamp(-1.0, 1.0),
                normal(&mut rng).clamp(-1.0, 1.0),
            ]
        })
        .collect()
}

/// One step of an episode, as the policy learns it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// The state before the action.
    pub state: [f32; 4],
    /// The action in [-1, 1].
    pub action: f32,
    /// The reward.
    pub reward: f32,
    /// The state after it (meaningless when `done`).
    pub next: [f32; 4],
    /// Whether the negotiation ended.
    pub done: bool,
}

/// One negotiation in the offline environment.
#[derive(Debug)]
pub struct PretrainEpisode {
    config: PretrainEnvConfig,
    watcher: Option<Watcher>,
    respondent: crate::respondents::Respondent,
    /// The current (rejected) offer.
    pub offer: Split,
    /// The current mood.
    pub mood: [f64; 2],
    /// Offers made so far (the first included).
    pub rounds: usize,
    /// Consecutive rejections so far.
    pub rejections: usize,
    /// How it ended, once it has.
    pub outcome: Option<Outcome>,
}

impl PretrainEpisode {
    /// A negotiation with start state `start`, responses and the first offer
    /// drawn from `seed`. The first offer has already been rejected or
    /// accepted when this returns (check `outcome`).
    pub fn new(config: PretrainEnvConfig, start: [f64; 2], seed: u64) -> PretrainEpisode {
        Self::begin(config, start, seed, None)
    }

    /// The same, with the mood the robot's own pipeline makes of the
    /// respondent's affect: it first watches the respondent's start state
    /// (the introduction), then each reaction to a rejection.
    pub fn watched(
        config: PretrainEnvConfig,
        start: [f64; 2],
        seed: u64,
        mood: Box<dyn EpisodeMood>,
    ) -> PretrainEpisode {
        Self::begin(config, start, seed, Some(Watcher(mood)))
    }

    fn begin(
        config: PretrainEnvConfig,
        start: [f64; 2],
        seed: u64,
        mut watcher: Option<Watcher>,
    ) -> PretrainEpisode {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let offer = config.first_offer.draw(&mut rng);
        // The paper's respondent answers from the episode's stream after the
        // first offer; a simulated participant is seeded from its next draw.
        let respondent = match config.respondent {
            None => crate::respondents::Respondent::Pretrain {
                start,
                reaction: config,
                rng,
            },
            Some(model) => {
                let seed = rand_chacha::rand_core::Rng::next_u64(&mut rng);
                crate::respondents::Respondent::Participant(crate::respondents::Participant::new(
                    model, seed,
                ))
            }
        };
        let mood = match &mut watcher {
            Some(w) => w.0.watch(start),
            None => start,
        };
        let mut episode = PretrainEpisode {
            config,
            watcher,
            respondent,
            offer,
            mood,
            rounds: 0,
            rejections: 0,
            outcome: None,
        };
        episode.respond();
        episode
    }

    /// The participant answers the current offer.
    fn respond(&mut self) {
        self.rounds += 1;
        if self.respondent.answer(self.offer) == Some(true) {
            self.outcome = Some(Outcome::Accepted);
            return;
        }
        self.rejections += 1;
        // What the respondent shows once its reaction has built up (the
        // paper's respondent: exactly `respondent_affect`).
        let affect = self
            .respondent
            .react(self.offer, self.rejections, REACTION_CHUNKS)
            .last()
            .copied()
            .unwrap_or(self.mood);
        self.mood = match &mut self.watcher {
            Some(w) => w.0.watch(affect),
            None => affect,
        };
        if self.rejections >= MAX_REJECTIONS {
            self.outcome = Some(Outcome::Aborted);
        }
    }

    /// The policy's state now.
    pub fn state(&self) -> [f32; 4] {
        policy_state(self.mood, self.offer)
    }

    /// Applies `action` (in [-1, 1]) to the rejected offer, lets the
    /// participant answer, and returns the transition.
    pub fn step(&mut self, action: f32, rewards: &RewardConfig) -> Transition {
        let state = self.state();
        let action = action.clamp(-1.0, 1.0);
        let previous = self.offer;
        let previous_mood = self.mood;
        self.offer =
            Split::offering(previous.participant + self.config.max_step * f64::from(action));
        self.respond();
        let reward = session_reward(
            rewards,
            previous,
            self.offer,
            previous_mood,
            self.mood,
            self.outcome,
        );
        Transition {
            state,
            action,
            reward: reward as f32,
            next: self.state(),
            done: self.outcome.is_some(),
        }
    }

    /// The robot's payoff so far: its share if accepted, else 0.
    pub fn robot_payoff(&self) -> f64 {
        match self.outcome {
            Some(Outcome::Accepted) => self.offer.robot,
            _ => 0.0,
        }
    }
}

/// What the robot learns from one update of its offer in a session.
pub fn session_reward(
    rewards: &RewardConfig,
    previous: Split,
    next: Split,
    mood_before: [f64; 2],
    mood_after: [f64; 2],
    outcome: Option<Outcome>,
) -> f64 {
    rewards.offer_reward(previous, next)
        + match outcome {
            Some(Outcome::Accepted) => rewards.accepted * next.robot,
            Some(Outcome::Aborted) => -rewards.aborted,
            None => rewards.mood_reward(mood_before, mood_after),
        }
}

/// A policy that raises the participant's share by a fixed step after every
/// rejection (the baseline the learned policy must beat).
pub fn fixed_increment_action(step: f64, config: &PretrainEnvConfig) -> f32 {
    (step / config.max_step).clamp(-1.0, 1.0) as f32
}

/// The trained actor as plain arrays (state -> FC 50, ReLU -> FC 1, tanh),
/// for many sessions at once: no autodiff graph, no allocation, `&self`,
/// so thousands of sessions can act in parallel. Weights are stored
/// inputs x outputs, row-major, as the policy file holds them.
#[derive(Clone, Debug, PartialEq)]
pub struct PlainActor {
    hidden_weight: Vec<f32>,
    hidden_bias: Vec<f32>,
    output_weight: Vec<f32>,
    output_bias: f32,
    /// The action range: the largest change of the participant's share.
    pub max_step: f64,
}

/// The actor's hidden width.
pub const ACTOR_HIDDEN: usize = 50;

impl PlainActor {
    /// From the two layers' weights (4 x 50 and 50 x 1) and biases;
    /// `None` if a shape is wrong.
    pub fn new(
        hidden: (Vec<f32>, Vec<f32>),
        output: (Vec<f32>, Vec<f32>),
        max_step: f64,
    ) -> Option<PlainActor> {
        let ok = hidden.0.len() == 4 * ACTOR_HIDDEN
            && hidden.1.len() == ACTOR_HIDDEN
            && output.0.len() == ACTOR_HIDDEN
            && output.1.len() == 1;
        ok.then(|| PlainActor {
            hidden_weight: hidden.0,
            hidden_bias: hidden.1,
            output_weight: output.0,
            output_bias: output.1[0],
            max_step,
        })
    }

    /// The action in [-1, 1] for a state.
    pub fn act(&self, state: [f32; 4]) -> f32 {
        let mut y = self.output_bias;
        for j in 0..ACTOR_HIDDEN {
            let mut h = self.hidden_bias[j];
            for (i, s) in state.iter().enumerate() {
                h += s * self.hidden_weight[i * ACTOR_HIDDEN + j];
            }
            y += h.max(0.0) * self.output_weight[j];
        }
        y.tanh()
    }
}
