//! The mood experiment's run: the robot's networks, the clips shown to
//! a robot of each core condition (generated, or recorded through the
//! MCCNN), one session each, and the moods read at every chunk.

use crate::error::ExperimentError;
use std::sync::Arc;

use affcore_components::affective_core::{
    AffectiveCore, AffectiveCores, CoreCondition, Plasticity, SocialConditioning, TimePerception,
};
use affcore_components::clips::{ArousalBand, Clip, generate_clips};
use affcore_components::perception::{
    FeatureSpace, PerceptionModel, PerceptionSource, RecordedSource, SyntheticSource,
};
use affcore_components::session::{
    AffectiveMemory, Engaged, InteractionClock, RobotMood, SessionName,
};
use affcore_components::synth::derive_seed;
use affcore_gwr::Real;
use affcore_gwr::{Network, PaperModel};

use crate::engine::world::{
    renew_mood, run_chunk, session_world, spawn_robot, spawn_user, start_session,
};
use crate::experiments::media::{ClipFeatures, MediaPerception, StimulusSource};
use crate::learning::mccnn::DataSplit;
use anyhow::{Context, Result, bail};
use bevy_ecs::entity::Entity;
use bevy_ecs::world::World;
use serde::Serialize;

use super::{ClipClock, MoodCarryover, MoodExperimentSpec, Sampling};

/// The trained networks the experiment runs on.
pub struct ExperimentNetworks<F: Real> {
    /// The labelled Perception-GWR and its readout.
    pub perception: Arc<PerceptionModel<F>>,
    /// Time-perception cores: patient, impatient.
    pub time: [Network<F>; 2],
    /// Social-conditioning cores: excitatory, inhibitory.
    pub social: [Network<F>; 2],
}

/// The robot's trained networks, as the scenario's `[robot]` section names
/// them, for the experiment of `section`.
pub(crate) fn robot_networks(
    cx: &crate::engine::experiment::Context<'_>,
    section: &str,
) -> Result<ExperimentNetworks<f32>> {
    let robot = cx.robot(section)?;
    let core =
        |name: &str| -> Result<Network<f32>> { Ok(cx.networks.get(name)?.trained.network.clone()) };
    Ok(ExperimentNetworks {
        perception: Arc::new(cx.networks.perception(&robot.perception)?),
        time: [core(&robot.patient)?, core(&robot.impatient)?],
        social: [core(&robot.excitatory)?, core(&robot.inhibitory)?],
    })
}

impl ExperimentNetworks<f32> {
    /// The four cores trained directly on true affect, with the paper's
    /// parameters and 10 epochs: time perception on the decay of (0.5, 0.5),
    /// social conditioning on the true trajectories of 20 generated high- or
    /// low-arousal clips (no Perception-GWR in between). For tests and
    /// benchmarks that need cores without a whole scenario.
    pub fn with_cores_on_truth(
        perception: Arc<PerceptionModel<f32>>,
    ) -> Result<Self, ExperimentError> {
        use crate::engine::training::train_paper_model;
        use affcore_components::decay::{INITIAL_STATE, decay_trajectory};
        let decay = |tau| decay_trajectory(&INITIAL_STATE, tau, 100);
        let clips = |band| -> Vec<f64> {
            generate_clips(20, band, 16, crate::engine::persons::TRUTH_CORES, 3)
                .iter()
                .flat_map(|c| c.chunks.iter().flatten().copied().collect::<Vec<_>>())
                .collect()
        };
        Ok(ExperimentNetworks {
            perception,
            time: [
                train_paper_model(PaperModel::TimePerception, 2, decay(0.01), 10)?,
                train_paper_model(PaperModel::TimePerception, 2, decay(0.08), 10)?,
            ],
            social: [
                train_paper_model(
                    PaperModel::SocialConditioning,
                    2,
                    clips(ArousalBand::High),
                    10,
                )?,
                train_paper_model(
                    PaperModel::SocialConditioning,
                    2,
                    clips(ArousalBand::Low),
                    10,
                )?,
            ],
        })
    }
}

impl<F: Real> ExperimentNetworks<F> {
    pub(super) fn time_core(&self, t: TimePerception) -> &Network<F> {
        &self.time[TimePerception::ALL
            .iter()
            .position(|x| *x == t)
            .unwrap_or(0)]
    }
    pub(super) fn social_core(&self, s: SocialConditioning) -> &Network<F> {
        &self.social[SocialConditioning::ALL
            .iter()
            .position(|x| *x == s)
            .unwrap_or(0)]
    }

    /// The cores of one condition, each the robot's own copy.
    pub fn cores(&self, condition: CoreCondition, plasticity: Plasticity) -> AffectiveCores<F> {
        AffectiveCores {
            time_perception: condition
                .time_perception
                .map(|t| (t, AffectiveCore::new(self.time_core(t).clone(), plasticity))),
            social_conditioning: condition
                .social_conditioning
                .map(|s| AffectiveCore::new(self.social_core(s).clone(), plasticity)),
        }
    }
}

/// One mood reading.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MoodSample {
    /// Index into the conditions.
    pub condition: usize,
    /// The clip.
    pub clip: usize,
    /// The chunk within the clip after which the mood was read.
    pub chunk: usize,
    /// Mood arousal.
    pub arousal: f64,
    /// Mood valence.
    pub valence: f64,
}

/// What the experiment's sessions produced.
#[derive(Clone, Debug)]
pub struct MoodRun {
    /// The conditions, No Core first.
    pub conditions: Vec<CoreCondition>,
    /// The clips shown.
    pub clips: Vec<Clip>,
    /// The mood after every chunk of every clip, for every condition
    /// (condition-major, then clip, then chunk); chunks before the mood had
    /// two inputs are absent.
    pub trajectory: Vec<MoodSample>,
}

impl MoodRun {
    /// The samples the tests use.
    pub fn samples(&self, sampling: Sampling) -> Vec<MoodSample> {
        match sampling {
            Sampling::EveryChunk => self.trajectory.clone(),
            Sampling::ClipEnd => {
                let mut out: Vec<MoodSample> = Vec::new();
                for s in &self.trajectory {
                    match out.last_mut() {
                        Some(last) if last.condition == s.condition && last.clip == s.clip => {
                            *last = *s;
                        }
                        _ => out.push(*s),
                    }
                }
                out
            }
        }
    }
}

/// The source that shows clip `index` of a run: the clip's person, with the
/// noise and gaps of the run's seed.
pub fn clip_source(
    space: &Arc<FeatureSpace>,
    clip: &Clip,
    index: usize,
    seed: u64,
    missing: f64,
) -> SyntheticSource {
    let mut source = SyntheticSource::new(
        space.clone(),
        clip.person,
        derive_seed(seed, &format!("clip-{index}")),
        missing,
    );
    source.express(&clip.chunks);
    source
}

/// Runs the sessions: every clip shown to one robot per condition, in one
/// World. `on_chunk(done, total)` reports progress in chunks. With
/// `source = "media"` the clips are `media`'s held-out clips of the band
/// (up to `clips`, in an order drawn from `seed`), each a new user.
pub fn run_sessions<F: Real>(
    spec: &MoodExperimentSpec,
    networks: &ExperimentNetworks<F>,
    space: &Arc<FeatureSpace>,
    media: Option<&MediaPerception>,
    seed: u64,
    mut on_chunk: impl FnMut(u64, u64),
) -> Result<MoodRun, ExperimentError> {
    spec.validate()?;
    let conditions = CoreCondition::paper_conditions();
    let (recorded, clips) = stimuli(spec, media, seed)?;
    let mut world = session_world(networks.perception.clone(), spec.winners);
    let affect = spec.affect();
    let mut robots = Vec::with_capacity(conditions.len());
    for &condition in &conditions {
        let cores = networks.cores(condition, spec.cores);
        robots.push(spawn_robot::<F>(
            &mut world,
            condition,
            cores,
            affect,
            spec.mood(),
        )?);
    }
    let total = clips.iter().map(|c| c.chunks.len() as u64).sum();
    let mut played = 0;
    let mut per_condition: Vec<Vec<MoodSample>> = vec![Vec::new(); conditions.len()];
    for (c, clip) in clips.iter().enumerate() {
        let source: Box<dyn PerceptionSource> = match &recorded {
            Some(r) => Box::new(RecordedSource::new(
                r[c].features.clone(),
                derive_seed(seed, &format!("clip-{c}")),
                spec.missing,
            )),
            None => Box::new(clip_source(space, clip, c, seed, spec.missing)),
        };
        let user = spawn_user::<F>(&mut world, source, spec.memory())?;
        let memory = world
            .get::<AffectiveMemory>(user)
            .map(|m| m.network)
            .context("a user without memory")?;
        let sessions = start_clip_sessions::<F>(&mut world, spec, &robots, &conditions, user, c)?;
        if spec.clock == ClipClock::Sequence {
            for &session in &sessions {
                if let Some(mut clock) = world.get_mut::<InteractionClock>(session) {
                    clock.0 = played as usize;
                }
            }
        }
        for chunk in 0..clip.chunks.len() {
            crate::stop::check()?;
            run_chunk(&mut world).with_context(|| format!("clip {c}, chunk {chunk}"))?;
            record_moods(&world, &robots, c, chunk, &mut per_condition);
            played += 1;
            on_chunk(played, total);
        }
        for (&robot, session) in robots.iter().zip(sessions) {
            world.entity_mut(robot).insert(Engaged(None));
            world.despawn(session);
        }
        world.despawn(memory);
        world.despawn(user);
    }
    Ok(MoodRun {
        conditions,
        clips,
        trajectory: per_condition.into_iter().flatten().collect(),
    })
}

/// The clips the sessions show: `media`'s held-out clips of the band for
/// `source = "media"` (with their recorded features), generated
/// trajectories otherwise.
pub(super) fn stimuli<'m>(
    spec: &MoodExperimentSpec,
    media: Option<&'m MediaPerception>,
    seed: u64,
) -> Result<(Option<Vec<&'m ClipFeatures>>, Vec<Clip>)> {
    let recorded: Option<Vec<&ClipFeatures>> = match spec.source {
        StimulusSource::Generated => None,
        StimulusSource::Media => {
            let media = media.context("`source = \"media\"` without a `[media]` section")?;
            let picked = media.pick(
                &[DataSplit::Test],
                spec.arousal,
                spec.clips,
                derive_seed(seed, "clips"),
            );
            if picked.is_empty() {
                bail!(
                    "no held-out media clip has an arousal in the band {:?}",
                    spec.arousal
                );
            }
            Some(picked)
        }
    };
    let clips = match &recorded {
        Some(r) => r
            .iter()
            .enumerate()
            .map(|(i, c)| Clip {
                person: i as u64,
                target: c.label,
                chunks: vec![c.label; c.features.len()],
            })
            .collect(),
        None => generate_clips(
            spec.clips,
            spec.arousal,
            spec.chunks,
            crate::engine::persons::MOOD_CLIPS,
            derive_seed(seed, "clips"),
        ),
    };
    Ok((recorded, clips))
}

/// Starts clip `c`'s session of `user` with every robot (renewing the
/// robots' moods first where each clip starts afresh), each named after
/// the clip and the robot's condition.
pub(super) fn start_clip_sessions<F: Real>(
    world: &mut World,
    spec: &MoodExperimentSpec,
    robots: &[Entity],
    conditions: &[CoreCondition],
    user: Entity,
    c: usize,
) -> Result<Vec<Entity>> {
    let mut sessions = Vec::with_capacity(robots.len());
    for (&robot, condition) in robots.iter().zip(conditions) {
        if c > 0 && spec.mood == MoodCarryover::PerClip {
            renew_mood::<F>(world, robot, spec.mood())?;
        }
        let session = start_session(world, robot, user);
        world
            .entity_mut(session)
            .insert(SessionName(format!("clip{c}-{}", condition.name())));
        sessions.push(session);
    }
    Ok(sessions)
}

/// Each robot's mood after chunk `chunk` of clip `c`, once it has one.
pub(super) fn record_moods(
    world: &World,
    robots: &[Entity],
    c: usize,
    chunk: usize,
    per_condition: &mut [Vec<MoodSample>],
) {
    for (k, &robot) in robots.iter().enumerate() {
        if let Some([arousal, valence]) = world.get::<RobotMood>(robot).and_then(|m| m.affect) {
            per_condition[k].push(MoodSample {
                condition: k,
                clip: c,
                chunk,
                arousal,
                valence,
            });
        }
    }
}
