//! The experiment "Mood Formation under Affective Core Influence": the same
//! generated clips are shown to nine robots at once, one per core condition
//! (No Core; excitatory; inhibitory; patient; impatient; the four time x
//! social combinations), and each robot's mood is compared with the No Core
//! robot's by a two-sided Mann-Whitney U test, for arousal and for valence.
//!
//! Each clip is a new user (a new person with an empty affective memory)
//! meeting every robot in a session of its own; the robots' moods run side by
//! side in one World, one chunk schedule run per 500 ms. By default a robot's
//! mood carries on from clip to clip (one robot watching a sequence of
//! videos, as in the paper) and is sampled at the end of each clip, so each
//! condition has one mood sample per clip (40, the sample size that the
//! paper's U statistics imply); both are scenario options.

use std::sync::Arc;

use affcore_components::Real;
use affcore_components::affect::AffectConfig;
use affcore_components::affective_core::{
    AffectiveCore, AffectiveCores, CoreCondition, Plasticity, SocialConditioning, TimePerception,
};
use affcore_components::clips::{ArousalBand, Clip, generate_clips};
use affcore_components::ecs::{GwrNetwork, GwrStep, SampleQueue};
use affcore_components::gwr::{GwrParams, Network, PaperModel, ParamOverrides};
use affcore_components::mood::{MoodInputs, MoodOrder};
use affcore_components::perception::{FEATURE_DIM, FeatureSpace, PerceptionModel, SyntheticSource};
use affcore_components::session::{
    AffectiveMemory, Cores, Engaged, InteractionClock, MemoryOf, MoodFusion, MoodOf, Perceiver,
    Perception, RobotMood, Session, Stimulus,
};
use affcore_components::stats::{Alternative, Method, mann_whitney_u, median};
use affcore_components::synth::derive_seed;
use affcore_systems::{AffectChunkSchedule, install_affect_schedules};
use anyhow::{Context, Result, bail};
use bevy_ecs::prelude::{Entity, World};
use serde::{Deserialize, Serialize};

/// Whether a robot's mood carries over from one clip to the next.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MoodCarryover {
    /// One mood for the whole sequence of clips.
    #[default]
    Continuous,
    /// A fresh mood for every clip.
    PerClip,
}

/// Which moods the tests use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Sampling {
    /// The mood at the end of each clip (one sample per clip).
    #[default]
    ClipEnd,
    /// The mood after every chunk.
    EveryChunk,
}

/// The `[mood-experiment]` section of a scenario.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct MoodExperimentSpec {
    /// The Perception-GWR (a network of the scenario trained on `features`).
    pub perception: String,
    /// The patient time-perception core (a network of the scenario).
    pub patient: String,
    /// The impatient time-perception core.
    pub impatient: String,
    /// The excitatory social-conditioning core.
    pub excitatory: String,
    /// The inhibitory social-conditioning core.
    pub inhibitory: String,
    /// Number of clips (the paper's 40).
    #[serde(default = "forty")]
    pub clips: usize,
    /// Chunks of 500 ms per clip.
    #[serde(default = "sixteen")]
    pub chunks: usize,
    /// Where the clips' affective targets lie.
    #[serde(default = "any_band")]
    pub arousal: ArousalBand,
    /// Probability that a chunk has no usable feature.
    #[serde(default)]
    pub missing: f64,
    /// Whether the mood carries over between clips.
    #[serde(default)]
    pub mood: MoodCarryover,
    /// Which moods the tests use.
    #[serde(default)]
    pub sampling: Sampling,
    /// Whether the cores keep learning during the clips.
    #[serde(default)]
    pub cores: Plasticity,
    /// Perception-GWR winners per chunk.
    #[serde(default = "two")]
    pub winners: usize,
    /// Passes over each chunk's mood inputs.
    #[serde(default = "ten")]
    pub mood_epochs: usize,
    /// Order of the mood inputs within a pass.
    #[serde(default)]
    pub order: MoodOrder,
    /// Overrides of the affective memory's parameters.
    #[serde(default)]
    pub memory_params: ParamOverrides,
    /// Overrides of the mood's parameters.
    #[serde(default)]
    pub mood_params: ParamOverrides,
    /// Runs of the whole experiment, each on its own clips (the first is
    /// the main run; the others show how much a result rests on the clips).
    #[serde(default = "one")]
    pub replications: usize,
}

fn one() -> usize {
    1
}
fn forty() -> usize {
    40
}
fn sixteen() -> usize {
    16
}
fn two() -> usize {
    2
}
fn ten() -> usize {
    10
}
fn any_band() -> ArousalBand {
    ArousalBand::Any
}

impl MoodExperimentSpec {
    /// The memory's parameters.
    pub fn memory(&self) -> GwrParams {
        self.memory_params
            .apply(PaperModel::AffectiveMemory.params())
    }
    /// The mood's parameters.
    pub fn mood(&self) -> GwrParams {
        self.mood_params.apply(PaperModel::Mood.params())
    }
    /// The pipeline settings.
    pub fn affect(&self) -> AffectConfig {
        AffectConfig {
            winners: self.winners,
            mood_epochs: self.mood_epochs,
            order: self.order,
        }
    }

    /// Checks every number and the order; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let field = |name: &str, value: usize| -> Result<()> {
            if value == 0 {
                bail!("field `mood-experiment.{name}` = 0: must be at least 1");
            }
            Ok(())
        };
        field("clips", self.clips)?;
        field("chunks", self.chunks)?;
        field("winners", self.winners)?;
        field("mood-epochs", self.mood_epochs)?;
        field("replications", self.replications)?;
        if !(0.0..=1.0).contains(&self.missing) {
            bail!(
                "field `mood-experiment.missing` = {}: must lie in [0, 1]",
                self.missing
            );
        }
        if !self.order.is_permutation() {
            bail!(
                "field `mood-experiment.order` = {:?}: must name each of perception, memory, \
                 social-conditioning and time-perception once",
                self.order.0
            );
        }
        self.memory()
            .validate()
            .context("field `mood-experiment.memory-params`")?;
        self.mood()
            .validate()
            .context("field `mood-experiment.mood-params`")?;
        Ok(())
    }

    /// The names of the networks the experiment needs, with the field that
    /// names each.
    pub fn network_refs(&self) -> [(&'static str, &str); 5] {
        [
            ("perception", &self.perception),
            ("patient", &self.patient),
            ("impatient", &self.impatient),
            ("excitatory", &self.excitatory),
            ("inhibitory", &self.inhibitory),
        ]
    }
}

/// The trained networks the experiment runs on.
pub struct ExperimentNetworks<F: Real> {
    /// The labelled Perception-GWR and its readout.
    pub perception: Arc<PerceptionModel<F>>,
    /// Time-perception cores: patient, impatient.
    pub time: [Network<F>; 2],
    /// Social-conditioning cores: excitatory, inhibitory.
    pub social: [Network<F>; 2],
}

impl<F: Real> ExperimentNetworks<F> {
    fn time_core(&self, t: TimePerception) -> &Network<F> {
        &self.time[TimePerception::ALL
            .iter()
            .position(|x| *x == t)
            .unwrap_or(0)]
    }
    fn social_core(&self, s: SocialConditioning) -> &Network<F> {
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

fn spawn_network<F: Real>(world: &mut World, params: GwrParams, dim: usize) -> Result<Entity> {
    let network = GwrNetwork::<F>::new(params, dim, 0)?;
    Ok(world
        .spawn((
            network,
            SampleQueue::<F>::default(),
            GwrStep::<F>::default(),
        ))
        .id())
}

/// Runs the sessions: every clip shown to one robot per condition, in one
/// World. `on_chunk(done, total)` reports progress in chunks.
pub fn run_sessions<F: Real>(
    spec: &MoodExperimentSpec,
    networks: &ExperimentNetworks<F>,
    space: &Arc<FeatureSpace>,
    seed: u64,
    mut on_chunk: impl FnMut(u64, u64),
) -> Result<MoodRun> {
    spec.validate()?;
    let conditions = CoreCondition::paper_conditions();
    // People 30,000 and up: nobody whose features trained the networks.
    let clips = generate_clips(
        spec.clips,
        spec.arousal,
        spec.chunks,
        30_000,
        derive_seed(seed, "clips"),
    );
    let mut world = World::new();
    world.insert_resource(Perceiver {
        model: networks.perception.clone(),
        winners: spec.winners,
    });
    install_affect_schedules::<F>(&mut world);
    let affect = spec.affect();
    let mut robots = Vec::with_capacity(conditions.len());
    for &condition in &conditions {
        let robot = world
            .spawn((
                Cores {
                    condition,
                    cores: networks.cores(condition, spec.cores),
                },
                MoodFusion {
                    inputs: MoodInputs::default(),
                    order: affect.order,
                    epochs: affect.mood_epochs,
                    error: None,
                },
                Engaged(None),
            ))
            .id();
        let mood = spawn_network::<F>(&mut world, spec.mood(), 2)?;
        world.entity_mut(mood).insert(MoodOf(robot));
        world.entity_mut(robot).insert(RobotMood {
            network: mood,
            affect: None,
        });
        robots.push(robot);
    }
    let total = (clips.len() * spec.chunks) as u64;
    let mut per_condition: Vec<Vec<MoodSample>> = vec![Vec::new(); conditions.len()];
    for (c, clip) in clips.iter().enumerate() {
        let source = clip_source(space, clip, c, seed, spec.missing);
        let user = world
            .spawn((Stimulus(Box::new(source)), Perception::<F>::default()))
            .id();
        let memory = spawn_network::<F>(&mut world, spec.memory(), FEATURE_DIM)?;
        world.entity_mut(memory).insert(MemoryOf(user));
        world.entity_mut(user).insert(AffectiveMemory {
            network: memory,
            affect: None,
        });
        let mut sessions = Vec::with_capacity(robots.len());
        for &robot in &robots {
            if c > 0 && spec.mood == MoodCarryover::PerClip {
                let old = world
                    .get::<RobotMood>(robot)
                    .map(|m| m.network)
                    .context("a robot lost its mood")?;
                world.despawn(old);
                let mood = spawn_network::<F>(&mut world, spec.mood(), 2)?;
                world.entity_mut(mood).insert(MoodOf(robot));
                world.entity_mut(robot).insert(RobotMood {
                    network: mood,
                    affect: None,
                });
            }
            let session = world
                .spawn((Session { robot, user }, InteractionClock(0)))
                .id();
            world.entity_mut(robot).insert(Engaged(Some(session)));
            sessions.push(session);
        }
        for chunk in 0..clip.chunks.len() {
            world.run_schedule(AffectChunkSchedule);
            for (k, &robot) in robots.iter().enumerate() {
                if let Some(e) = world.get::<MoodFusion>(robot).and_then(|f| f.error.clone()) {
                    bail!(
                        "condition `{}`, clip {c}, chunk {chunk}: {e}",
                        conditions[k].name()
                    );
                }
                if let Some([arousal, valence]) =
                    world.get::<RobotMood>(robot).and_then(|m| m.affect)
                {
                    per_condition[k].push(MoodSample {
                        condition: k,
                        clip: c,
                        chunk,
                        arousal,
                        valence,
                    });
                }
            }
            on_chunk((c * spec.chunks + chunk + 1) as u64, total);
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

/// One side of a condition's comparison with No Core.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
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
    pub method: Option<&'static str>,
    /// Mean change over an interaction: the mood at a clip's last chunk
    /// minus the mood at its first, averaged over clips.
    pub change_over_interaction: f64,
}

/// One condition's row of the results.
#[derive(Clone, Debug, Serialize)]
pub struct ConditionResult {
    /// `no-core`, `patient`, `impatient-inhibitory`, ...
    pub name: String,
    /// `none`, `patient` or `impatient`.
    pub time_perception: &'static str,
    /// `none`, `excitatory` or `inhibitory`.
    pub social_conditioning: &'static str,
    /// Samples per variable.
    pub samples: usize,
    /// Arousal against No Core.
    pub arousal: Comparison,
    /// Valence against No Core.
    pub valence: Comparison,
}

/// The per-condition statistics of a run.
pub fn compare(run: &MoodRun, sampling: Sampling) -> Result<Vec<ConditionResult>> {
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
                method: test.map(|t| match t.method {
                    Method::Exact => "exact",
                    _ => "asymptotic",
                }),
                change_over_interaction: change(k, v),
            });
        }
        out.push(ConditionResult {
            name: condition.name(),
            time_perception: condition.time_perception.map_or("none", |t| t.name()),
            social_conditioning: condition.social_conditioning.map_or("none", |s| s.name()),
            samples: column(k, 0).len(),
            arousal: sides[0],
            valence: sides[1],
        });
    }
    Ok(out)
}

/// The paper's table (U as the paper reports it, the smaller of the two U
/// statistics; p, with "<<0.05" as 0.0): arousal U, p, valence U, p.
pub const PAPER_TABLE: [(&str, f64, f64, f64, f64); 8] = [
    ("excitatory", 317.0, 0.0, 793.5, 0.952),
    ("inhibitory", 500.5, 0.0, 709.0, 0.384),
    ("patient", 703.0, 0.352, 559.0, 0.02),
    ("impatient", 186.0, 0.0, 211.0, 0.0),
    ("patient-excitatory", 488.0, 0.0, 766.5, 0.748),
    ("patient-inhibitory", 412.5, 0.0, 694.5, 0.312),
    ("impatient-excitatory", 674.5, 0.23, 251.0, 0.0),
    ("impatient-inhibitory", 57.5, 0.0, 52.5, 0.0),
];

/// `results.json`.
#[derive(Clone, Debug, Serialize)]
pub struct MoodResults {
    /// Samples per condition and variable.
    pub samples_per_condition: usize,
    /// How samples were taken.
    pub sampling: Sampling,
    /// Whether the mood carried over between clips.
    pub mood: MoodCarryover,
    /// Clips and chunks per clip.
    pub clips: usize,
    /// Chunks per clip.
    pub chunks: usize,
    /// The order of the mood inputs.
    pub order: MoodOrder,
    /// One row per condition, No Core first.
    pub conditions: Vec<ConditionResult>,
    /// The paper's findings checked against this run.
    pub findings: Vec<Finding>,
    /// The experiment repeated on other clips, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replications: Option<Replications>,
}

fn p_text(p: f64) -> String {
    if p < 0.001 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

fn paper_p(p: f64) -> String {
    if p == 0.0 {
        "<<0.05".to_owned()
    } else {
        format!("{p}")
    }
}

/// The report section: the table beside the paper's and what it shows.
pub fn report_section(results: &MoodResults) -> String {
    use std::fmt::Write as _;
    let mut md = String::new();
    let n = results.samples_per_condition as f64;
    let _ = writeln!(
        md,
        "\n## Mood formation under affective core influence\n\n\
         {} generated clips of {} chunks (500 ms each), each a new person, shown to nine \
         robots, one per core condition; mood {} and sampled {} ({} samples per condition). \
         Two-sided Mann-Whitney U of each condition's mood against No Core's. `U` is the \
         condition's U (above {:.0} = n1 n2 / 2: the condition's mood tends higher); \
         `U min` is the smaller of the two U statistics, which is what the paper's table \
         reports. Δ is the mean change of the mood over an interaction (last chunk minus \
         first).\n",
        results.clips,
        results.chunks,
        match results.mood {
            MoodCarryover::Continuous => "carried over from clip to clip",
            MoodCarryover::PerClip => "fresh for every clip",
        },
        match results.sampling {
            Sampling::ClipEnd => "at the end of each clip",
            Sampling::EveryChunk => "after every chunk",
        },
        results.samples_per_condition,
        n * n / 2.0,
    );
    let _ = writeln!(
        md,
        "| condition | median A | U A | U min A | p A | paper U A | paper p A | median V | U V | U min V | p V | paper U V | paper p V | Δ A | Δ V |"
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for c in &results.conditions {
        let paper = PAPER_TABLE.iter().find(|p| p.0 == c.name);
        let side = |s: &Comparison| match (s.u, s.p) {
            (Some(u), Some(p)) => (
                format!("{u:.1}"),
                format!("{:.1}", u.min(n * n - u)),
                p_text(p),
            ),
            _ => ("".into(), "".into(), "".into()),
        };
        let (ua, ma, pa) = side(&c.arousal);
        let (uv, mv, pv) = side(&c.valence);
        let (pua, ppa, puv, ppv) = paper.map_or(Default::default(), |p| {
            (
                format!("{}", p.1),
                paper_p(p.2),
                format!("{}", p.3),
                paper_p(p.4),
            )
        });
        let _ = writeln!(
            md,
            "| {} | {:.3} | {ua} | {ma} | {pa} | {pua} | {ppa} | {:.3} | {uv} | {mv} | {pv} | {puv} | {ppv} | {:+.4} | {:+.4} |",
            c.name,
            c.arousal.median,
            c.valence.median,
            c.arousal.change_over_interaction,
            c.valence.change_over_interaction
        );
    }
    let _ = writeln!(md, "\n### What this run shows (alpha = 0.05)\n");
    for f in findings(results) {
        let verdict = if f.holds {
            "reproduced"
        } else {
            "not reproduced"
        };
        let _ = writeln!(
            md,
            "- {}: **{verdict}** ({}).",
            capitalised(&f.claim),
            f.detail
        );
    }
    if let Some(r) = &results.replications {
        let _ = writeln!(
            md,
            "\n### Across {} replications\n\nThe same experiment with {} other sets of \
             clips (other people, targets and noise; the networks unchanged): how often each \
             finding holds, and how often each condition differs from No Core (p < 0.05). \
             A finding that holds in one run but rarely across replications rests on the \
             clips, not on the cores.\n",
            r.count,
            r.count - 1
        );
        let _ = writeln!(md, "| finding | holds in |");
        let _ = writeln!(md, "|---|---|");
        for f in &r.findings {
            let _ = writeln!(md, "| {} | {} of {} |", f.claim, f.holds, r.count);
        }
        let _ = writeln!(md, "\n| condition | arousal differs | valence differs |");
        let _ = writeln!(md, "|---|---|---|");
        for c in &r.conditions {
            let _ = writeln!(
                md,
                "| {} | {} of {} | {} of {} |",
                c.name, c.arousal, r.count, c.valence, r.count
            );
        }
    }
    let _ = writeln!(
        md,
        "\nFigures: `mood_arousal.png`, `mood_valence.png` (box plots per condition, the \
         paper's figures of arousal and valence), `mood_over_interaction.png` (mean mood per \
         chunk of a clip), `time_perception.png` (decay curves and the learned prototypes), \
         `social_conditioning.png` (the learned prototypes). Every mood sample the tests \
         used is in `mood_samples.csv`."
    );
    md
}

fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    chars
        .next()
        .map_or_else(String::new, |c| c.to_uppercase().chain(chars).collect())
}

/// How a finding fared over the replications.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FindingTally {
    /// What the paper found.
    pub claim: String,
    /// In how many replications it holds.
    pub holds: usize,
}

/// How often a condition differed from No Core over the replications.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ConditionTally {
    /// The condition.
    pub name: String,
    /// Replications with arousal p < 0.05.
    pub arousal: usize,
    /// Replications with valence p < 0.05.
    pub valence: usize,
}

/// The experiment repeated on other clips.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Replications {
    /// Runs, the main one included.
    pub count: usize,
    /// Each finding's tally.
    pub findings: Vec<FindingTally>,
    /// Each condition's tally (No Core excluded).
    pub conditions: Vec<ConditionTally>,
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
        }
    }
}

fn find<'a>(results: &'a MoodResults, name: &str) -> Option<&'a ConditionResult> {
    results.conditions.iter().find(|c| c.name == name)
}

fn significant(s: &Comparison) -> bool {
    s.p.is_some_and(|p| p < 0.05)
}

/// One of the paper's findings, checked against a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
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

/// Short labels for figure axes.
fn short(c: &CoreCondition) -> String {
    let t = c.time_perception.map(|t| match t {
        TimePerception::Patient => "pat",
        TimePerception::Impatient => "imp",
    });
    let s = c.social_conditioning.map(|s| match s {
        SocialConditioning::Excitatory => "exc",
        SocialConditioning::Inhibitory => "inh",
    });
    match (t, s) {
        (None, None) => "no core".to_owned(),
        (Some(t), None) => t.to_owned(),
        (None, Some(s)) => s.to_owned(),
        (Some(t), Some(s)) => format!("{t}+{s}"),
    }
}

/// The statistics and findings of one run (without replications).
pub fn results_of(spec: &MoodExperimentSpec, run: &MoodRun) -> Result<MoodResults> {
    let conditions = compare(run, spec.sampling)?;
    let mut results = MoodResults {
        samples_per_condition: conditions.first().map_or(0, |c| c.samples),
        sampling: spec.sampling,
        mood: spec.mood,
        clips: spec.clips,
        chunks: spec.chunks,
        order: spec.order,
        conditions,
        findings: Vec::new(),
        replications: None,
    };
    results.findings = findings(&results);
    Ok(results)
}

/// Writes `results.json`, `mood_samples.csv` and the figures of the main
/// run into `out`.
pub fn write_outputs<F: Real>(
    out: &std::path::Path,
    spec: &MoodExperimentSpec,
    run: &MoodRun,
    results: &MoodResults,
    networks: &ExperimentNetworks<F>,
) -> Result<()> {
    use crate::output::write_atomic;
    use crate::plots::{Line, box_plots, figure, line_chart};
    use std::fmt::Write as _;
    let samples = run.samples(spec.sampling);
    let path = out.join("results.json");
    write_atomic(&path, &serde_json::to_vec_pretty(results)?)
        .with_context(|| format!("{}: cannot write", path.display()))?;
    let mut csv = String::from("condition,clip,chunk,arousal,valence\n");
    for s in &samples {
        let _ = writeln!(
            csv,
            "{},{},{},{},{}",
            run.conditions[s.condition].name(),
            s.clip,
            s.chunk,
            s.arousal,
            s.valence
        );
    }
    let path = out.join("mood_samples.csv");
    write_atomic(&path, csv.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))?;

    let labels: Vec<String> = run.conditions.iter().map(short).collect();
    for (v, (file, name)) in [
        ("mood_arousal.png", "arousal"),
        ("mood_valence.png", "valence"),
    ]
    .into_iter()
    .enumerate()
    {
        let groups: Vec<Vec<f64>> = (0..run.conditions.len())
            .map(|k| {
                samples
                    .iter()
                    .filter(|s| s.condition == k)
                    .map(|s| if v == 0 { s.arousal } else { s.valence })
                    .collect()
            })
            .collect();
        box_plots(
            &out.join(file),
            &format!("Mood {name} per affective core condition"),
            &format!("mood {name}"),
            &labels,
            &groups,
        )?;
    }

    // Mean mood per chunk of a clip, per condition.
    let per_chunk = |k: usize, v: usize| -> Vec<(f64, f64)> {
        (0..spec.chunks)
            .filter_map(|t| {
                let values: Vec<f64> = run
                    .trajectory
                    .iter()
                    .filter(|s| s.condition == k && s.chunk == t)
                    .map(|s| if v == 0 { s.arousal } else { s.valence })
                    .collect();
                (!values.is_empty())
                    .then(|| (t as f64, values.iter().sum::<f64>() / values.len() as f64))
            })
            .collect()
    };
    figure(
        &out.join("mood_over_interaction.png"),
        (1200, 520),
        |root| {
            let areas = root.split_evenly((1, 2));
            for (v, name) in ["arousal", "valence"].into_iter().enumerate() {
                let lines: Vec<Line<'_>> = labels
                    .iter()
                    .enumerate()
                    .map(|(k, l)| Line {
                        label: l,
                        points: per_chunk(k, v),
                        colour: k,
                    })
                    .collect();
                line_chart(
                    &areas[v],
                    &format!("Mean mood {name} over a clip"),
                    ("chunk (500 ms)", name),
                    &lines,
                    &[],
                    None,
                )?;
            }
            Ok(())
        },
    )?;

    // Decay curves and learned time-perception prototypes (paper fig. 2).
    figure(&out.join("time_perception.png"), (1200, 900), |root| {
        let areas = root.split_evenly((2, 2));
        for (i, t) in TimePerception::ALL.into_iter().enumerate() {
            let curve: Vec<(f64, f64)> = (0..100)
                .map(|s| {
                    (
                        s as f64,
                        affcore_components::affective_core::time_query(t.tau(), s)[0],
                    )
                })
                .collect();
            line_chart(
                &areas[i],
                &format!("{} decay, tau = {}", t.name(), t.tau()),
                ("time step t", "0.5 exp(-tau t)"),
                &[Line {
                    label: "arousal = valence",
                    points: curve.clone(),
                    colour: 5,
                }],
                &[],
                Some((0.0..100.0, 0.0..0.55)),
            )?;
            let core = networks.time_core(t);
            let prototypes: Vec<(f64, f64)> = (0..core.len() as u32)
                .map(|n| (core.weight(n)[0].to_f64(), core.weight(n)[1].to_f64()))
                .collect();
            let trajectory: Vec<(f64, f64)> = curve.iter().map(|&(_, y)| (y, y)).collect();
            line_chart(
                &areas[2 + i],
                &format!("{} core: {} prototypes", t.name(), prototypes.len()),
                ("arousal", "valence"),
                &[Line {
                    label: "decay input",
                    points: trajectory,
                    colour: 8,
                }],
                &[Line {
                    label: "prototypes",
                    points: prototypes,
                    colour: 4,
                }],
                Some((0.0..0.55, 0.0..0.55)),
            )?;
        }
        Ok(())
    })?;

    // Learned social-conditioning prototypes (paper fig. 3).
    figure(&out.join("social_conditioning.png"), (1200, 560), |root| {
        let areas = root.split_evenly((1, 2));
        for (i, s) in SocialConditioning::ALL.into_iter().enumerate() {
            let core = networks.social_core(s);
            let prototypes: Vec<(f64, f64)> = (0..core.len() as u32)
                .map(|n| (core.weight(n)[1].to_f64(), core.weight(n)[0].to_f64()))
                .collect();
            let threshold = if i == 0 { 0.3 } else { 0.05 };
            line_chart(
                &areas[i],
                &format!("{} core: {} prototypes", s.name(), prototypes.len()),
                ("valence", "arousal"),
                &[Line {
                    label: if i == 0 { "A = 0.3" } else { "A = 0.05" },
                    points: vec![(-1.0, threshold), (1.0, threshold)],
                    colour: 8,
                }],
                &[Line {
                    label: "prototypes",
                    points: prototypes,
                    colour: 1 + i,
                }],
                Some((-1.05..1.05, -1.05..1.05)),
            )?;
        }
        Ok(())
    })?;
    Ok(())
}
