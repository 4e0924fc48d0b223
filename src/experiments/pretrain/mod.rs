//! Offline pre-training of the negotiation policy ("Pre-Training Robot
//! Behaviour Model Off-line"): DDPG on the offline environment of
//! [`affcore_components::negotiation`], with start states from perceived
//! clips and 500 random arousal-valence samples; then evaluation on fresh
//! episodes without exploration noise, against a fixed-increment baseline
//! on the very same episodes.

use std::sync::Arc;

use affcore_components::affective_core::{AffectiveCores, CoreCondition};
use affcore_components::clips::{ArousalBand, generate_clips};
use affcore_components::negotiation::{
    EpisodeMood, EpisodeMoodMaker, EpisodeMoodSource, Outcome, PretrainEnvConfig, PretrainEpisode,
    RewardConfig, fixed_increment_action, random_starts, reaction_chunks,
};
use affcore_components::perception::{FeatureSpace, perceive_clip};
use affcore_components::perception::{PerceptionModel, SyntheticSource};
use affcore_components::session::Stimulus;
use affcore_components::synth::derive_seed;
use affcore_gwr::Real;
use affcore_gwr::{Network, PaperModel};
use anyhow::{Result, bail};
use bevy_ecs::prelude::{Entity, World};
use serde::{Deserialize, Serialize};

use crate::defaults::count;
use crate::engine::scenario::PerceivedSpec;
use crate::engine::sessions::SessionTiming;
use crate::engine::world::{
    run_chunk, session_world, spawn_no_core_robot, spawn_paper_robot, spawn_user, start_session,
};
use crate::learning::ddpg::{Ddpg, DdpgConfig};

mod experiment;
pub mod findings;
pub mod policies;

pub use experiment::{Pretrain, PretrainRun, PretrainSummary};

/// The `[pretrain]` section of a scenario.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct PretrainSpec {
    /// The Perception-GWR the clips are perceived through (a network of the
    /// scenario trained on `features`).
    pub perception: String,
    /// Clips perceived for start states (the paper's 20 videos).
    #[serde(default = "count::<{ PretrainSpec::CLIPS }>")]
    pub clips: usize,
    /// Chunks per clip.
    #[serde(default = "count::<{ PerceivedSpec::CHUNKS }>")]
    pub chunks: usize,
    /// Random standard-normal start states (the paper's 500).
    #[serde(default = "count::<{ PretrainSpec::RANDOM }>")]
    pub random: usize,
    /// Training episodes.
    #[serde(default = "count::<{ PretrainSpec::EPISODES }>")]
    pub episodes: usize,
    /// Evaluation episodes (no exploration noise).
    #[serde(default = "count::<{ PretrainSpec::EVALUATION }>")]
    pub evaluation: usize,
    /// The baseline policy's fixed increment of the participant's share.
    #[serde(default = "PretrainSpec::default_baseline_step")]
    pub baseline_step: f64,
    /// The environment's dynamics.
    #[serde(default)]
    pub env: PretrainEnvConfig,
    /// The reward's weights.
    #[serde(default)]
    pub rewards: RewardConfig,
    /// DDPG's hyper-parameters (its seed is derived from the run's).
    #[serde(default)]
    pub ddpg: DdpgConfig,
    /// Negotiation sessions played in the World with the saved policy,
    /// loaded back from its file (0: none).
    #[serde(default = "count::<{ PretrainSpec::SESSIONS }>")]
    pub sessions: usize,
    /// Chunks the robot watches the participant after a rejection
    /// ([`SessionTiming::WATCH`]).
    #[serde(default = "count::<{ SessionTiming::WATCH }>")]
    pub watch: usize,
    /// Whether the policy keeps learning during those sessions.
    #[serde(default)]
    pub online: bool,
    /// Further policies pre-trained as this one from other seeds (start
    /// states, episodes, weights and noise all drawn anew; the networks
    /// stay), to show how far the result rests on the seed.
    #[serde(default)]
    pub replications: usize,
    /// Personalities (core conditions, such as `patient-excitatory`) that
    /// get a policy of their own: pre-trained as the main one (the same
    /// start states, episodes, initial weights and noise), the robot in
    /// every episode carrying the condition's cores, so that its mood, and
    /// the reward it reads from it, are that personality's. Needs
    /// `env.mood = "robot"` and the scenario's `[robot]`; each is saved
    /// beside `policy.safetensors` as `policy-<condition>.safetensors`,
    /// which a crowd or study with `personal-policies = true` plays.
    #[serde(default)]
    pub personalities: Vec<String>,
    /// The robot's pipeline for `env.mood = "robot"`, set by the runner
    /// from the scenario's Perception-GWR (not a field of the file).
    #[serde(skip)]
    pub robot_mood: Option<Arc<dyn EpisodeMoodMaker>>,
}

impl PretrainSpec {
    /// An episode from `start` drawn from `seed`, its mood as `env.mood`
    /// says ([`pretrain`] refuses the robot's mood without its pipeline).
    pub fn episode(&self, start: [f64; 2], seed: u64) -> PretrainEpisode {
        match (&self.robot_mood, self.env.mood) {
            (Some(maker), EpisodeMoodSource::Robot) => {
                PretrainEpisode::watched(self.env, start, seed, maker.make(seed))
            }
            _ => PretrainEpisode::new(self.env, start, seed),
        }
    }
}

/// The robot's pipeline (Perception-GWR, affective memory, mood, and the
/// cores of a personality if it has one; without one the No Core robot)
/// watching a pre-training respondent: `env.mood = "robot"`.
#[derive(Debug)]
pub struct RobotMoodMaker<F: Real> {
    /// The Perception-GWR and its readout.
    pub model: Arc<PerceptionModel<F>>,
    /// The feature space the respondents' affect is rendered in.
    pub space: Arc<FeatureSpace>,
    /// Chunks the robot watches each reaction (`pretrain.watch`).
    pub watch: usize,
    /// The personality whose cores every episode's robot carries (a fresh
    /// copy each episode), or none: the No Core robot.
    pub personality: Option<Personality<F>>,
}

/// A personality a policy is pre-trained with: its condition and cores.
#[derive(Clone, Debug)]
pub struct Personality<F: Real> {
    /// The core condition.
    pub condition: CoreCondition,
    /// Its cores, frozen as the crowd's robots carry them.
    pub cores: AffectiveCores<F>,
}

impl<F: Real> EpisodeMoodMaker for RobotMoodMaker<F> {
    fn make(&self, seed: u64) -> Box<dyn EpisodeMood> {
        let source = SyntheticSource::new(
            self.space.clone(),
            derive_seed(seed, "pretrain-respondent"),
            derive_seed(seed, "pretrain-face-and-voice"),
            0.0,
        );
        Box::new(RobotMood {
            session: EpisodeSession::new::<F>(
                self.model.clone(),
                source,
                self.personality.as_ref(),
            )
            .ok(),
            watch: self.watch.max(1),
        })
    }
}

/// One episode's robot and respondent: a World with a user (the
/// respondent's face and voice), a robot (No Core, or of a personality) and
/// their session, run by the session schedule like every other session.
struct EpisodeSession {
    world: World,
    user: Entity,
    robot: Entity,
}

impl EpisodeSession {
    fn new<F: Real>(
        model: Arc<PerceptionModel<F>>,
        source: SyntheticSource,
        personality: Option<&Personality<F>>,
    ) -> Result<Self> {
        let mut world = session_world(model, 2);
        let user = spawn_user::<F>(
            &mut world,
            Box::new(source),
            PaperModel::AffectiveMemory.params(),
        )?;
        let robot = match personality {
            Some(p) => spawn_paper_robot::<F>(
                &mut world,
                p.condition,
                p.cores.clone(),
                affcore_components::affect::CoreClock::Chunks,
            )?,
            None => spawn_no_core_robot::<F>(&mut world)?,
        };
        start_session(&mut world, robot, user);
        Ok(EpisodeSession { world, user, robot })
    }
}

/// One episode's pipeline.
struct RobotMood {
    /// `None` only if the paper's memory and mood parameters were refused,
    /// which they are not; the mood then stays the respondent's affect.
    session: Option<EpisodeSession>,
    watch: usize,
}

impl EpisodeMood for RobotMood {
    fn watch(&mut self, affect: [f64; 2]) -> [f64; 2] {
        let Some(session) = &mut self.session else {
            return affect;
        };
        let world = &mut session.world;
        if let Some(mut stimulus) = world.get_mut::<Stimulus>(session.user) {
            stimulus.0.express(&reaction_chunks(affect, self.watch));
        }
        for _ in 0..self.watch {
            // The affect is clipped to [-1, 1], so every feature is finite
            // and no network refuses it.
            if run_chunk(world).is_err() {
                break;
            }
        }
        world
            .get::<affcore_components::session::RobotMood>(session.robot)
            .and_then(|m| m.affect)
            .unwrap_or(affect)
    }
}

impl PretrainSpec {
    /// Clips perceived for start states (the paper's 20 videos).
    pub const CLIPS: usize = 20;
    /// Random start states (the paper's 500).
    pub const RANDOM: usize = 500;
    /// Training episodes.
    pub const EPISODES: usize = 3000;
    /// Evaluation episodes.
    pub const EVALUATION: usize = 500;
    /// Sessions played with the saved policy.
    pub const SESSIONS: usize = 100;
    /// The baseline policy's increment.
    pub const BASELINE_STEP: f64 = 0.05;

    fn default_baseline_step() -> f64 {
        PretrainSpec::BASELINE_STEP
    }

    /// Checks the numbers; errors name the field.
    pub fn validate(&self) -> Result<()> {
        for (name, value) in [
            ("episodes", self.episodes),
            ("evaluation", self.evaluation),
            ("ddpg.batch", self.ddpg.batch),
            ("ddpg.replay", self.ddpg.replay),
        ] {
            if value == 0 {
                bail!("field `pretrain.{name}` = 0: must be at least 1");
            }
        }
        for (name, v) in [
            ("rewards.offer", self.rewards.offer),
            ("rewards.mood", self.rewards.mood),
            ("rewards.accepted", self.rewards.accepted),
            ("rewards.aborted", self.rewards.aborted),
        ] {
            if !v.is_finite() {
                bail!("field `pretrain.{name}` = {v}: must be a finite number");
            }
        }
        // Learning rates, noise and the environment's dynamics: a NaN or an
        // infinity here trains an all-NaN policy.
        for (name, v) in [
            ("ddpg.actor-lr", self.ddpg.actor_lr),
            ("ddpg.critic-lr", self.ddpg.critic_lr),
            ("ddpg.noise-start", self.ddpg.noise_start),
            ("ddpg.noise-end", self.ddpg.noise_end),
            ("env.decay", self.env.decay),
            ("env.fairness", self.env.fairness),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                bail!("field `pretrain.{name}` = {v}: must be a finite number >= 0");
            }
        }
        for (k, v) in self.env.unfair.iter().enumerate() {
            if !(-1.0..=1.0).contains(v) {
                bail!("field `pretrain.env.unfair[{k}]` = {v}: must lie in [-1, 1]");
            }
        }
        if let Some(model) = self.env.respondent
            && let Err(e) = model.validate()
        {
            bail!("field `pretrain.env.respondent`: {e}");
        }
        self.validate_personalities()?;
        if self.replications > 1000 {
            bail!(
                "field `pretrain.replications` = {}: must be at most 1,000",
                self.replications
            );
        }
        // The start states (perceived chunks and random samples), and one
        // record of the learning curve per episode.
        crate::resources::check_memory(
            "pretrain.random",
            self.random as u128,
            self.random as u128 + (self.clips as u128) * (self.chunks as u128),
            16,
        )?;
        crate::resources::check_memory(
            "pretrain.episodes",
            self.episodes as u128,
            self.episodes as u128,
            64,
        )?;
        if self.clips + self.random == 0 {
            bail!("fields `pretrain.clips` and `pretrain.random` are both 0: no start states");
        }
        let unit = |name: &str, v: f64| -> Result<()> {
            if !(0.0..=1.0).contains(&v) {
                bail!("field `pretrain.{name}` = {v}: must lie in [0, 1]");
            }
            Ok(())
        };
        unit("ddpg.gamma", f64::from(self.ddpg.gamma))?;
        unit("ddpg.tau", f64::from(self.ddpg.tau))?;
        unit("baseline-step", self.baseline_step)?;
        if !(self.env.max_step > 0.0 && self.env.max_step <= 1.0) {
            bail!(
                "field `pretrain.env.max-step` = {}: must lie in (0, 1]",
                self.env.max_step
            );
        }
        for (name, v) in [
            ("ddpg.actor-lr", self.ddpg.actor_lr),
            ("ddpg.critic-lr", self.ddpg.critic_lr),
            ("env.decay", self.env.decay),
            ("env.fairness", self.env.fairness),
        ] {
            if !v.is_finite() || v < 0.0 {
                bail!("field `pretrain.{name}` = {v}: must be a finite number >= 0");
            }
        }
        Ok(())
    }
}

impl PretrainSpec {
    /// The personalities' conditions, in order; errors name the entry.
    pub fn personality_conditions(&self) -> Result<Vec<CoreCondition>> {
        let mut seen = Vec::new();
        for (i, name) in self.personalities.iter().enumerate() {
            let field = format!("field `pretrain.personalities[{i}]` = {name:?}");
            let Some(c) = CoreCondition::named(name) else {
                bail!(
                    "{field}: not a core condition (patient, impatient, excitatory, inhibitory, \
                     or time-social such as patient-excitatory)"
                );
            };
            if c == CoreCondition::NO_CORE {
                bail!(
                    "{field}: the main policy is the No Core robot's (with `env.mood = \"robot\"`); \
                     list only personalities with cores"
                );
            }
            if seen.contains(&c) {
                bail!("{field}: listed twice");
            }
            seen.push(c);
        }
        Ok(seen)
    }

    fn validate_personalities(&self) -> Result<()> {
        self.personality_conditions()?;
        if !self.personalities.is_empty() && self.env.mood != EpisodeMoodSource::Robot {
            bail!(
                "field `pretrain.personalities` = {:?}: a personality acts through the robot's \
                 mood, so it needs `pretrain.env.mood = \"robot\"` (it is \"respondent\")",
                self.personalities
            );
        }
        Ok(())
    }
}

/// The file of the policy pre-trained for `condition`, beside `policy`:
/// `<stem>-<condition>.safetensors` (`policy-patient-excitatory.safetensors`
/// beside `policy.safetensors`).
pub fn personal_policy_file(policy: &std::path::Path, condition: &str) -> std::path::PathBuf {
    let stem = policy
        .file_stem()
        .map_or_else(|| "policy".into(), |s| s.to_string_lossy().into_owned());
    policy.with_file_name(format!("{stem}-{condition}.safetensors"))
}

/// The start states: the perceived winners of generated clips, then the
/// random samples.
pub fn start_states<F: Real>(
    spec: &PretrainSpec,
    perception: &Network<F>,
    space: &Arc<FeatureSpace>,
    seed: u64,
) -> Vec<[f64; 2]> {
    let clips = generate_clips(
        spec.clips,
        ArousalBand::Any,
        spec.chunks,
        crate::engine::persons::PRETRAIN_CLIPS,
        derive_seed(seed, "clips"),
    );
    let mut starts = Vec::new();
    for (i, clip) in clips.iter().enumerate() {
        starts.extend(perceive_clip(
            space,
            clip,
            perception,
            2,
            derive_seed(seed, &format!("clip-{i}")),
        ));
    }
    starts.extend(random_starts(spec.random, derive_seed(seed, "random")));
    starts
}

/// One training episode's figures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStats {
    /// 1-based.
    pub episode: usize,
    /// Sum of rewards.
    pub reward: f64,
    /// Offers made.
    pub rounds: usize,
    /// The participant's share of the last offer.
    pub offer: f64,
}

/// Figures over evaluation episodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Mean participant share of the final offer (0..1).
    pub mean_offer: f64,
    /// Mean offers per negotiation.
    pub mean_rounds: f64,
    /// Share of negotiations that ended in acceptance.
    pub acceptance_rate: f64,
    /// Mean robot payoff: its share when accepted, 0 when aborted.
    pub mean_payoff: f64,
}

fn episode_seed(seed: u64, kind: &str, i: usize) -> u64 {
    derive_seed(seed, &format!("{kind}-{i}"))
}

fn start_of(starts: &[[f64; 2]], seed: u64) -> [f64; 2] {
    starts[(seed % starts.len() as u64) as usize]
}

/// Plays `n` evaluation episodes with `policy` (state -> action).
pub fn evaluate(
    spec: &PretrainSpec,
    starts: &[[f64; 2]],
    seed: u64,
    n: usize,
    policy: impl FnMut([f32; 4]) -> f32,
) -> Evaluation {
    play_evaluation(spec, starts, seed, n, policy, |_| {})
}

/// Plays `n` evaluation episodes, showing `visit` every state the policy
/// acts in (for [`assess`], which measures its slopes there).
fn play_evaluation(
    spec: &PretrainSpec,
    starts: &[[f64; 2]],
    seed: u64,
    n: usize,
    mut policy: impl FnMut([f32; 4]) -> f32,
    mut visit: impl FnMut([f32; 4]),
) -> Evaluation {
    let (mut offer, mut rounds, mut accepted, mut payoff) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let s = episode_seed(seed, "eval", i);
        let mut episode = spec.episode(start_of(starts, s), s);
        while episode.outcome.is_none() {
            let state = episode.state();
            visit(state);
            let action = policy(state);
            episode.step(action, &spec.rewards);
        }
        offer += episode.offer.participant;
        rounds += episode.rounds as f64;
        accepted += f64::from(u8::from(episode.outcome == Some(Outcome::Accepted)));
        payoff += episode.robot_payoff();
    }
    let n = n.max(1) as f64;
    Evaluation {
        mean_offer: offer / n,
        mean_rounds: rounds / n,
        acceptance_rate: accepted / n,
        mean_payoff: payoff / n,
    }
}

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

/// What pre-training produced.
pub struct Pretrained {
    /// The learner (its actor is the policy).
    pub ddpg: Ddpg,
    /// One entry per training episode.
    pub curve: Vec<EpisodeStats>,
}

/// Trains the policy for `spec.episodes` episodes. `on_episode(done)`
/// reports progress.
pub fn pretrain(
    spec: &PretrainSpec,
    starts: &[[f64; 2]],
    seed: u64,
    mut on_episode: impl FnMut(usize),
) -> Result<Pretrained> {
    spec.validate()?;
    if starts.is_empty() {
        bail!("no start states");
    }
    if spec.env.mood == EpisodeMoodSource::Robot && spec.robot_mood.is_none() {
        bail!(
            "field `pretrain.env.mood` = \"robot\": the robot's mood needs its Perception-GWR \
             (run the pre-training from a scenario)"
        );
    }
    let mut ddpg = Ddpg::new(DdpgConfig {
        seed: derive_seed(seed, "ddpg"),
        ..spec.ddpg
    });
    let mut curve = Vec::with_capacity(spec.episodes);
    let last = (spec.episodes - 1).max(1) as f64;
    for i in 0..spec.episodes {
        let sigma = spec.ddpg.noise_start
            + (spec.ddpg.noise_end - spec.ddpg.noise_start) * (i as f64 / last);
        let s = episode_seed(seed, "train", i);
        let mut episode = spec.episode(start_of(starts, s), s);
        let mut reward = 0.0;
        while episode.outcome.is_none() {
            let state = episode.state();
            let action = if ddpg.replay.len() < spec.ddpg.warmup {
                ddpg.random_action()
            } else {
                ddpg.explore(state, sigma)
            };
            let t = episode.step(action, &spec.rewards);
            reward += f64::from(t.reward);
            ddpg.observe(t);
        }
        curve.push(EpisodeStats {
            episode: i + 1,
            reward,
            rounds: episode.rounds,
            offer: episode.offer.participant,
        });
        on_episode(i + 1);
    }
    Ok(Pretrained { ddpg, curve })
}

/// The trained policy and the baseline, each over the same evaluation
/// episodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// The trained policy, without noise.
    pub policy: Evaluation,
    /// The fixed-increment baseline.
    pub baseline: Evaluation,
}

/// Evaluates the trained policy and the baseline on the same episodes.
pub fn compare(spec: &PretrainSpec, starts: &[[f64; 2]], seed: u64, ddpg: &Ddpg) -> Comparison {
    let actor = ddpg.actor.plain(spec.env.max_step);
    Comparison {
        policy: evaluate(spec, starts, seed, spec.evaluation, |s| actor.act(s)),
        baseline: evaluate_baseline(spec, starts, seed),
    }
}

/// The fixed-increment baseline on the evaluation episodes.
pub fn evaluate_baseline(spec: &PretrainSpec, starts: &[[f64; 2]], seed: u64) -> Evaluation {
    let step = fixed_increment_action(spec.baseline_step, &spec.env);
    evaluate(spec, starts, seed, spec.evaluation, |_| step)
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
fn curve_ends(curve: &[EpisodeStats]) -> (f64, f64) {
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

/// Pre-trains and evaluates one policy from `seed` (start states perceived
/// through `perception`): what a replication reports.
pub fn replicate<F: Real>(
    spec: &PretrainSpec,
    perception: &Network<F>,
    space: &Arc<FeatureSpace>,
    seed: u64,
) -> Result<Replication> {
    let starts = start_states(spec, perception, space, seed);
    let trained = pretrain(spec, &starts, seed, |_| {})?;
    Ok(assess(spec, &starts, seed, &trained))
}

/// `results.json` of a pre-training run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PretrainResults {
    /// The trained policy on fresh episodes without noise.
    #[serde(rename = "final")]
    pub final_: Evaluation,
    /// The fixed-increment baseline on the same episodes.
    pub baseline: Evaluation,
    /// The baseline's increment.
    pub baseline_step: f64,
    /// How the trained policy's update responds to its state, on the
    /// states of the evaluation episodes.
    pub sensitivity: Sensitivity,
    /// Start states: perceived, random.
    pub start_states: [usize; 2],
    /// DDPG updates done.
    pub updates: usize,
    /// The saved policy, loaded back, negotiating in sessions in the World.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sessions: Option<crate::engine::sessions::SessionFigures>,
    /// The main policy's figures as a replication's (seed: the run's
    /// pre-training seed), then each further replication's.
    pub replications: Vec<Replication>,
    /// The policies pre-trained with the personalities' cores, on the
    /// main policy's seed (`pretrain.personalities`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub personalities: Vec<PersonalPolicy>,
    /// One entry per training episode.
    pub curve: Vec<EpisodeStats>,
}

/// A policy pre-trained with a personality's cores.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PersonalPolicy {
    /// The personality's condition.
    pub condition: String,
    /// Its file, beside the main policy's.
    pub file: String,
    /// DDPG updates done.
    pub updates: usize,
    /// Its figures, evaluated on the main policy's evaluation episodes
    /// with its own cores in the robot.
    pub figures: Replication,
    /// The same personality's policy pre-trained on each replication's
    /// seed (in the order of `replications` after the main policy).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub replications: Vec<Replication>,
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

/// The report section.
pub fn report_section(r: &PretrainResults, episodes: usize) -> String {
    use std::fmt::Write as _;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Pre-training the negotiation policy\n\n\
         DDPG (actor 4-50-1, critic 4-50 + 1-50 -> 10 -> 1) on {episodes} offline episodes \
         of the paper's stochastic acceptance model, start states from {} perceived \
         Perception-GWR winners and {} random samples, {} learning updates. Evaluation on \
         fresh episodes without exploration noise; the baseline raises the participant's \
         share by {:.0} points after every rejection, on the same episodes.\n",
        r.start_states[0],
        r.start_states[1],
        r.updates,
        100.0 * r.baseline_step
    );
    let _ = writeln!(
        md,
        "| policy | mean final offer (participant share) | mean rounds | acceptance rate | mean robot payoff |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for (name, e) in [("trained", &r.final_), ("baseline", &r.baseline)] {
        let _ = writeln!(
            md,
            "| {name} | {:.3} | {:.2} | {:.3} | {:.3} |",
            e.mean_offer, e.mean_rounds, e.acceptance_rate, e.mean_payoff
        );
    }
    if let Some(s) = &r.sessions {
        let _ = writeln!(
            md,
            "| trained, in {} sessions in the World | {:.3} | {:.2} | {:.3} | {:.3} |",
            s.sessions, s.mean_offer, s.mean_rounds, s.acceptance_rate, s.mean_payoff
        );
        let _ = writeln!(
            md,
            "\nThe last row: the saved policy loaded back from `policy.safetensors` and \
             negotiating with simulated participants in the World, its state the robot's \
             mood as perception, memory and mood made it from each participant's reaction \
             ({} offers as entities).",
            s.offers
        );
    }
    if r.replications.len() > 1 {
        replications_section(&mut md, &r.replications);
    }
    if !r.personalities.is_empty() {
        personalities_section(&mut md, r);
    }
    let v = &r.sensitivity;
    let _ = writeln!(
        md,
        "\nOn the {} states the trained policy meets in evaluation its offer update averages \
         {:+.2} points; it changes by {:+.2} points per unit of mood arousal, {:+.2} per unit \
         of mood valence and {:+.2} per unit of the participant's share already offered \
         (mean slopes by central differences).",
        v.states, v.mean_update, v.arousal, v.valence, v.offer
    );
    let _ = writeln!(
        md,
        "\nThe paper's model converged to offering 40-60 % of the points in about 10 \
         rounds. Here the trained policy's final offers average {:.0} % ({}), in {:.1} \
         rounds ({}). `learning.png` shows the average number of negotiation rounds and the \
         average reward per episode (moving averages over {} episodes).",
        100.0 * r.final_.mean_offer,
        if (0.4..=0.6).contains(&r.final_.mean_offer) {
            "inside the paper's range"
        } else {
            "outside the paper's range"
        },
        r.final_.mean_rounds,
        if r.final_.mean_rounds <= 10.0 {
            "no more than the paper's"
        } else {
            "more than the paper's"
        },
        smoothing(episodes)
    );
    md
}

fn personalities_section(md: &mut String, r: &PretrainResults) {
    use std::fmt::Write as _;
    let _ = writeln!(
        md,
        "\nOne policy per personality: each pre-trained from the main policy's seed (the same \
         start states, episodes, initial weights and noise), the robot in every episode \
         carrying that personality's cores, so its mood and the mood's reward are the \
         personality's; evaluated on the same episodes with the same robot.\n"
    );
    let _ = writeln!(
        md,
        "| policy | final offer | final rounds | acceptance | rounds, last training episodes | \
         points per unit of arousal | per unit of valence | file |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    let main = r.replications.first();
    let rows = main
        .map(|m| ("no-core (the main policy)", m, "policy.safetensors"))
        .into_iter()
        .chain(
            r.personalities
                .iter()
                .map(|p| (p.condition.as_str(), &p.figures, p.file.as_str())),
        );
    for (name, f, file) in rows {
        let _ = writeln!(
            md,
            "| {name} | {:.3} | {:.2} | {:.3} | {:.2} | {:+.2} | {:+.2} | `{file}` |",
            f.final_.mean_offer,
            f.final_.mean_rounds,
            f.final_.acceptance_rate,
            f.rounds_last,
            f.sensitivity.arousal,
            f.sensitivity.valence
        );
    }
    let seeds = r.replications.len();
    if seeds < 2
        || r.personalities
            .iter()
            .any(|p| p.replications.len() + 1 != seeds)
    {
        return;
    }
    // Each policy's figures on every seed: the main policy's, then each
    // personality's.
    let mut policies: Vec<(&str, Vec<&Replication>)> =
        vec![("no-core", r.replications.iter().collect())];
    for p in &r.personalities {
        policies.push((
            p.condition.as_str(),
            std::iter::once(&p.figures).chain(&p.replications).collect(),
        ));
    }
    let _ = writeln!(
        md,
        "\nThe personalities' policies against each other over the {seeds} pre-training seeds \
         (each pair pre-trained from one seed, so its difference is paired by seed): the \
         second's figure minus the first's, mean [95 % t interval over seeds], and on how many \
         seeds it is positive.\n"
    );
    let _ = writeln!(
        md,
        "| policies | mean update (points) | final offer (points) | final rounds |"
    );
    let _ = writeln!(md, "|---|---|---|---|");
    let figures: [ReplicationFigure; 3] = [
        |f| f.sensitivity.mean_update,
        |f| 100.0 * f.final_.mean_offer,
        |f| f.final_.mean_rounds,
    ];
    for (i, (a, fa)) in policies.iter().enumerate() {
        for (b, fb) in &policies[i + 1..] {
            let cells: Vec<String> = figures
                .iter()
                .map(|figure| {
                    let d: Vec<f64> = fa
                        .iter()
                        .zip(fb)
                        .map(|(x, y)| figure(y) - figure(x))
                        .collect();
                    let up = d.iter().filter(|&&v| v > 0.0).count();
                    match affcore_components::stats::paired_difference(&d) {
                        Ok(p) => format!(
                            "{:+.2} [{:+.2}, {:+.2}], {up} of {}",
                            p.mean,
                            p.low,
                            p.high,
                            d.len()
                        ),
                        Err(_) => "-".to_owned(),
                    }
                })
                .collect();
            let _ = writeln!(md, "| {b} minus {a} | {} |", cells.join(" | "));
        }
    }
}

/// One figure of a replication, for the spread table.
type ReplicationFigure = fn(&Replication) -> f64;

fn replications_section(md: &mut String, reps: &[Replication]) {
    use std::fmt::Write as _;
    let spread = |f: ReplicationFigure| {
        let mut v: Vec<f64> = reps.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        (v[0], v[v.len() / 2], v[v.len() - 1])
    };
    let _ = writeln!(
        md,
        "\nAcross {} seeds (this policy and {} more, each with its own start states, \
         episodes and initial weights):\n",
        reps.len(),
        reps.len() - 1
    );
    let _ = writeln!(md, "| figure | min | median | max |");
    let _ = writeln!(md, "|---|---|---|---|");
    let rows: [(&str, ReplicationFigure); 7] = [
        ("final offer (participant share)", |r| r.final_.mean_offer),
        ("final rounds", |r| r.final_.mean_rounds),
        ("rounds, first training episodes", |r| r.rounds_first),
        ("rounds, last training episodes", |r| r.rounds_last),
        ("update per unit of arousal (points)", |r| {
            r.sensitivity.arousal
        }),
        ("update per unit of valence (points)", |r| {
            r.sensitivity.valence
        }),
        ("update per unit of the share offered (points)", |r| {
            r.sensitivity.offer
        }),
    ];
    for (name, f) in rows {
        let (lo, mid, hi) = spread(f);
        let _ = writeln!(md, "| {name} | {lo:.3} | {mid:.3} | {hi:.3} |");
    }
    let _ = writeln!(
        md,
        "\n{} of {} learn what the paper describes (negotiations per episode falling, to at \
         most 11 rounds, final offers of 40-60 %).",
        reps.iter().filter(|r| r.as_the_paper()).count(),
        reps.len()
    );
}

/// Writes the pre-training outputs into `out`: `policy.safetensors`,
/// `results.json`, `learning.png`.
pub fn write_outputs(
    out: &std::path::Path,
    r: &PretrainResults,
    ddpg: &Ddpg,
    max_step: f64,
) -> Result<()> {
    use crate::io::plots::{Line, figure, line_chart};
    crate::learning::policy_file::save(&ddpg.actor, max_step, &out.join("policy.safetensors"))?;
    let path = out.join("results.json");
    crate::io::output::write_json(&path, r)?;
    let width = smoothing(r.curve.len());
    figure(&out.join("learning.png"), (1200, 520), |root| {
        let areas = root.split_evenly((1, 2));
        line_chart(
            &areas[0],
            "Average negotiations per episode",
            ("episode", "rounds"),
            &[Line {
                label: "rounds (moving average)",
                points: moving_average(&r.curve, width, |e| e.rounds as f64),
                colour: 5,
            }],
            &[],
            None,
        )?;
        line_chart(
            &areas[1],
            "Average reward per episode",
            ("episode", "reward"),
            &[Line {
                label: "reward (moving average)",
                points: moving_average(&r.curve, width, |e| e.reward),
                colour: 4,
            }],
            &[],
            None,
        )
    })
}
