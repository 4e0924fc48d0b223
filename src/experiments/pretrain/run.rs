//! The pre-training's run: start states perceived through the
//! Perception-GWR, DDPG on the offline environment (with the robot's own
//! mood where `env.mood = "robot"`), evaluation episodes and the
//! fixed-increment baseline on the same episodes, and further policies
//! from other seeds.

use crate::error::ExperimentError;
use std::sync::Arc;

use affcore_components::affective_core::{AffectiveCores, CoreCondition};
use affcore_components::clips::{ArousalBand, generate_clips};
use affcore_components::negotiation::{
    EpisodeMood, EpisodeMoodMaker, EpisodeMoodSource, Outcome, fixed_increment_action,
    random_starts, reaction_chunks,
};
use affcore_components::perception::{FeatureSpace, perceive_clip};
use affcore_components::perception::{PerceptionModel, SyntheticSource};
use affcore_components::session::Stimulus;
use affcore_components::synth::derive_seed;
use affcore_gwr::Real;
use affcore_gwr::{Network, PaperModel};
use anyhow::Result;
use bevy_ecs::prelude::{Entity, World};
use serde::{Deserialize, Serialize};

use crate::engine::world::{
    run_chunk, session_world, spawn_no_core_robot, spawn_paper_robot, spawn_user, start_session,
};
use crate::learning::ddpg::{Ddpg, DdpgConfig};

use super::{PretrainSpec, Replication, assess};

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
pub(super) struct EpisodeSession {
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
pub(super) struct RobotMood {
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

pub(super) fn episode_seed(seed: u64, kind: &str, i: usize) -> u64 {
    derive_seed(seed, &format!("{kind}-{i}"))
}

pub(super) fn start_of(starts: &[[f64; 2]], seed: u64) -> [f64; 2] {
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
pub(super) fn play_evaluation(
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
) -> Result<Pretrained, ExperimentError> {
    spec.validate()?;
    if starts.is_empty() {
        return Err(anyhow::anyhow!("no start states").into());
    }
    if spec.env.mood == EpisodeMoodSource::Robot && spec.robot_mood.is_none() {
        return Err(anyhow::anyhow!(
            "field `pretrain.env.mood` = \"robot\": the robot's mood needs its Perception-GWR \
             (run the pre-training from a scenario)"
        )
        .into());
    }
    let mut ddpg = Ddpg::new(DdpgConfig {
        seed: derive_seed(seed, "ddpg"),
        ..spec.ddpg
    });
    let mut curve = Vec::with_capacity(spec.episodes);
    let last = (spec.episodes - 1).max(1) as f64;
    for i in 0..spec.episodes {
        crate::stop::check()?;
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

/// Pre-trains and evaluates one policy from `seed` (start states perceived
/// through `perception`): what a replication reports.
pub(crate) fn replicate<F: Real>(
    spec: &PretrainSpec,
    perception: &Network<F>,
    space: &Arc<FeatureSpace>,
    seed: u64,
) -> Result<Replication> {
    let starts = start_states(spec, perception, space, seed);
    let trained = pretrain(spec, &starts, seed, |_| {}).map_err(ExperimentError::into_anyhow)?;
    Ok(assess(spec, &starts, seed, &trained))
}
