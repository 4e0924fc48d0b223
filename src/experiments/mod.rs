//! The experiments a scenario runs on its trained networks, one module
//! each, in the order of the paper.
//!
//! - [`media`]: recorded clips through the MCCNN (the `[media]` section).
//! - [`mood`]: the robot's mood under each affective core (Section 4).
//! - [`pretrain`]: offline pre-training of the negotiation policy.
//! - [`study`]: the user study with simulated participants (Section 6).
//! - [`crowd`]: thousands of concurrent sessions, sharded across machines.
//! - [`large_gwr`]: a GWR grown to 100,000 neurons with the batched search.
//! - [`sensitivity`]: the experiments again under other readings of the
//!   paper's open choices.

pub mod crowd;
pub mod large_gwr;
pub mod media;
pub mod mood;
pub mod pretrain;
pub mod sensitivity;
pub mod study;

use std::path::{Path, PathBuf};

use affcore_components::affective_core::CoreCondition;
use anyhow::Result;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::engine::networks::Networks;
use crate::engine::runner::RunOptions;
use crate::engine::scenario::{LoadedScenario, PlannedNetwork, Robot, Scenario};
use crate::experiments::media::MediaPerception;
use crate::experiments::sensitivity::Findings;
use crate::learning::policy_file::PolicyFile;

/// When an experiment runs: before the networks are trained (its output is
/// their data) or on the trained networks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Before training: the media perception, whose features networks train on.
    BeforeNetworks,
    /// On the trained networks.
    OnNetworks,
}

/// One experiment of a scenario: its section, how it is checked, what it
/// reads, what it makes, and how it is reported.
///
/// The runner, `affcore check` and the report go through [`each`], so an
/// experiment is added by implementing this trait and registering it
/// there. An experiment writes its own files (into [`Context::folder`])
/// while it runs; `summary.json` keeps its [`Experiment::Summary`] under
/// the key of its section.
pub trait Experiment {
    /// Its section in a scenario file (`study`, `mood-experiment`, ...).
    const SECTION: &'static str;
    /// Its folder inside the output folder when a scenario runs several
    /// experiments.
    const FOLDER: &'static str;
    /// When it runs.
    const STAGE: Stage = Stage::OnNetworks;
    /// Whether a shard of a crowd (`--shard`) plays it: only what the
    /// crowd needs does.
    const IN_SHARD: bool = false;
    /// Whether it runs the scenario's robot (its `[robot]` networks), and
    /// on which Perception-GWRs.
    const ROBOT: RobotUse = RobotUse::None;
    /// Its section's type.
    type Spec;
    /// What a run of it leaves in memory: its results and whatever the
    /// report and later experiments read.
    type Output;
    /// What `summary.json` keeps of it.
    type Summary: Serialize + DeserializeOwned;

    /// Its section of `scenario`, if the scenario has one.
    fn spec(scenario: &Scenario) -> Option<&Self::Spec>;
    /// The networks its section names, each with the field that names it
    /// (the robot's are checked by [`RobotUse`]).
    fn networks(_spec: &Self::Spec) -> Vec<(&'static str, &str)> {
        Vec::new()
    }
    /// The folder, inside the run's output folder, that it writes into.
    fn folder(loaded: &LoadedScenario) -> PathBuf {
        loaded.experiment_folder(Self::FOLDER)
    }
    /// Checks its section without running anything: ranges, the networks'
    /// roles, the files it names. Errors name the field and the value.
    fn check(spec: &Self::Spec, plan: &Plan<'_>) -> Result<()>;
    /// Runs it and writes its files.
    fn run(spec: &Self::Spec, cx: &Context<'_>) -> Result<Self::Output>;
    /// What `summary.json` keeps of a run.
    fn summary(output: &Self::Output) -> Self::Summary;
    /// Where in a run's summary its figures go.
    fn slot(summaries: &mut Summaries) -> &mut Option<Self::Summary>;
    /// Its section of the report.
    fn report(output: &Self::Output) -> String;
    /// Its findings, for the sensitivity table (experiments a variant may
    /// change).
    fn findings(_output: &Self::Output, _findings: &mut Findings) {}
    /// What it leaves for the experiments after it.
    fn provide(_output: Self::Output, _provided: &mut Provided) {}
}

/// Whether an experiment runs the scenario's robot, the Perception-GWR and
/// the four cores its `[robot]` section names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotUse {
    /// It does not.
    None,
    /// It does, with simulated participants rendered through the synthetic
    /// feature space: the Perception-GWR must be trained on `features`.
    Features,
    /// It does, on clips: a Perception-GWR trained on `features` or `media`.
    FeaturesOrMedia,
}

/// What a scenario's check reads: the scenario and its planned networks.
pub struct Plan<'a> {
    /// The scenario.
    pub loaded: &'a LoadedScenario,
    /// Its networks, validated and with their data, not trained.
    pub planned: &'a [PlannedNetwork],
    /// The part of the crowd the run plays (the whole crowd but for
    /// `--shard`).
    pub shard: crowd::Shard,
}

/// What an experiment reads while it runs.
pub struct Context<'a> {
    /// The scenario (for a variant, the scenario with its changes).
    pub loaded: &'a LoadedScenario,
    /// The trained networks (none before training).
    pub networks: &'a Networks,
    /// The media perception's clips and model, if the scenario has them.
    pub media: Option<&'a MediaPerception>,
    /// The policy the pre-training saved (for a variant, the scenario's
    /// own run's until the variant pre-trains again).
    pub policy: Option<&'a Path>,
    /// The run's seed.
    pub seed: u64,
    /// The run's options.
    pub options: &'a RunOptions,
    /// The live view, if the run serves one.
    pub live: Option<&'a std::sync::Arc<crate::io::live::Live>>,
    /// The run's outputs on their way into place: paths the user named map
    /// into the stage the run writes into, and back for display.
    pub outputs: &'a crate::io::output::Staging,
    /// The folder this experiment writes into (inside the stage).
    pub folder: PathBuf,
}

/// What experiments leave for those after them.
#[derive(Default)]
pub struct Provided {
    /// The media perception's clips and model, for networks on media
    /// features and a mood experiment on recorded clips.
    pub media: Option<MediaPerception>,
    /// The policy the pre-training saved.
    pub policy: Option<PathBuf>,
}

impl Context<'_> {
    /// The robot's trained networks, for the experiment of `section`.
    pub fn robot(&self, section: &str) -> Result<mood::ExperimentNetworks<f32>> {
        self.networks.for_robot(self.loaded.robot(section)?)
    }

    /// The policy file an experiment plays: the one its section names
    /// (relative to the scenario's folder), else the pre-training's.
    pub fn policy(&self, named: Option<&Path>, what: &str) -> Result<PathBuf> {
        match (named, self.policy) {
            (Some(file), _) => Ok(self.loaded.dir.join(file)),
            (None, Some(policy)) => Ok(policy.to_owned()),
            (None, None) => anyhow::bail!("the {what} has no policy to play"),
        }
    }

    /// The personalities' own policies beside `policy`, for the conditions
    /// among `conditions` that play one: each condition, its file and the
    /// policy loaded from it.
    pub fn personal_policies(
        &self,
        policy: &Path,
        conditions: &[String],
        what: &str,
    ) -> Result<Vec<(CoreCondition, PathBuf, PolicyFile)>> {
        let device = crate::learning::ddpg::learning_device();
        personal_conditions(conditions)
            .into_iter()
            .map(|name| {
                let file = pretrain::personal_policy_file(policy, name);
                if !file.is_file() {
                    anyhow::bail!(
                        "the {what}'s condition {name:?} has no policy of its own ({}: no such \
                         file)",
                        file.display()
                    );
                }
                let condition = crowd::condition(name)
                    .ok_or_else(|| anyhow::anyhow!("unknown condition {name:?}"))?;
                let loaded = crate::learning::policy_file::load(&file, &device)?;
                Ok((condition, file, loaded))
            })
            .collect()
    }
}

/// Every experiment's figures in a run, as `summary.json` keeps them.
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize)]
pub struct Summaries {
    /// The mood-under-cores experiment (also its `results.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mood_experiment: Option<<mood::Mood as Experiment>::Summary>,
    /// The pre-trained policy's figures (its curve is in its `results.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pretrain: Option<<pretrain::Pretrain as Experiment>::Summary>,
    /// The user study's figures per condition (every negotiation is in its
    /// `results.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub study: Option<<study::Study as Experiment>::Summary>,
    /// The crowd's figures (every session is in its `sessions.csv`), or,
    /// for a shard, which shard it played.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crowd: Option<<crowd::Crowd as Experiment>::Summary>,
    /// The large-scale GWR experiment's results (also its `results.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub large_gwr: Option<<large_gwr::LargeGwr as Experiment>::Summary>,
    /// The MCCNN's figures (also `media/mccnn.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub media: Option<<media::Media as Experiment>::Summary>,
}

/// Something done with each registered experiment in turn.
pub trait Visit {
    /// Does it with experiment `E`.
    fn visit<E: Experiment>(&mut self) -> Result<()>;
}

/// Visits every registered experiment, in the order they run and are
/// reported.
///
/// ```
/// use affcore::experiments::{Experiment, Visit, each};
///
/// struct Sections(Vec<&'static str>);
/// impl Visit for Sections {
///     fn visit<E: Experiment>(&mut self) -> anyhow::Result<()> {
///         self.0.push(E::SECTION);
///         Ok(())
///     }
/// }
/// let mut sections = Sections(Vec::new());
/// each(&mut sections).unwrap();
/// assert_eq!(
///     sections.0,
///     ["media", "mood-experiment", "pretrain", "study", "crowd", "large-gwr"]
/// );
/// ```
pub fn each(v: &mut impl Visit) -> Result<()> {
    v.visit::<media::Media>()?;
    v.visit::<mood::Mood>()?;
    v.visit::<pretrain::Pretrain>()?;
    v.visit::<study::Study>()?;
    v.visit::<crowd::Crowd>()?;
    v.visit::<large_gwr::LargeGwr>()
}

/// Checks every experiment section `loaded` has.
pub fn check_all(plan: &Plan<'_>) -> Result<()> {
    struct Check<'p, 'a>(&'p Plan<'a>);
    impl Visit for Check<'_, '_> {
        fn visit<E: Experiment>(&mut self) -> Result<()> {
            if let Some(spec) = E::spec(&self.0.loaded.scenario) {
                let source = self.0.loaded.source.display();
                for (field, name) in E::networks(spec) {
                    if !self.0.planned.iter().any(|p| p.name == name) {
                        anyhow::bail!(
                            "{source}: field `{}.{field}` = {name:?}: no such network",
                            E::SECTION
                        );
                    }
                }
                if E::ROBOT != RobotUse::None {
                    let robot = self.0.loaded.robot(E::SECTION)?;
                    self.0
                        .check_roles(robot, E::ROBOT == RobotUse::FeaturesOrMedia)?;
                }
                E::check(spec, self.0)?;
            }
            Ok(())
        }
    }
    each(&mut Check(plan))
}

/// How many experiments on the networks `scenario` declares (with more
/// than one, each writes into a folder of its own).
pub fn count(scenario: &Scenario) -> usize {
    struct Count<'a>(&'a Scenario, usize);
    impl Visit for Count<'_> {
        fn visit<E: Experiment>(&mut self) -> Result<()> {
            if E::STAGE == Stage::OnNetworks && E::spec(self.0).is_some() {
                self.1 += 1;
            }
            Ok(())
        }
    }
    let mut c = Count(scenario, 0);
    let _ = each(&mut c);
    c.1
}

impl Plan<'_> {
    /// Checks that each network an experiment section names fits its role:
    /// the Perception-GWR must be trained on synthetic features (or, where
    /// `media` allows it, on MCCNN features), the cores on 2-d
    /// arousal-valence. Sections whose simulated participants are rendered
    /// through the synthetic feature space need a Perception-GWR of that
    /// space.
    fn check_roles(&self, robot: &Robot, media: bool) -> Result<()> {
        use crate::engine::scenario::PlannedData;
        let source = self.loaded.source.display();
        for (field, name) in robot.refs() {
            let Some(network) = self.planned.iter().find(|p| p.name == name) else {
                anyhow::bail!("{source}: field `{field}` = {name:?}: no such network");
            };
            let role = field.trim_start_matches("robot.");
            let fits = match (role, &network.data) {
                ("perception", _) => network.readout.is_some() || (media && network.labelled()),
                (_, PlannedData::Samples(data)) => data.dim() == 2,
                (_, PlannedData::Saved(network, _)) => network.dim() == 2,
                (_, PlannedData::Perceived(_)) => true,
                (_, PlannedData::Media(_)) => false,
            };
            if !fits {
                anyhow::bail!(
                    "{source}: field `{field}` = {name:?}: {}",
                    if role == "perception" && media {
                        "must be a network trained on `features` or `media`"
                    } else if role == "perception" {
                        "must be a network trained on `features` (simulated participants are \
                         rendered through the synthetic feature space)"
                    } else {
                        "must be a network of 2-d arousal-valence data"
                    }
                );
            }
        }
        Ok(())
    }

    /// Checks the policy a section plays: the saved file its `policy` field
    /// names, opened and checked as the run will load it (names, shapes,
    /// values, its step), or else the scenario's `[pretrain]`.
    pub fn check_policy(&self, section: &str, named: Option<&Path>) -> Result<()> {
        use anyhow::Context as _;
        let source = self.loaded.source.display();
        match named {
            Some(file) => {
                let path = self.loaded.dir.join(file);
                if !path.is_file() {
                    anyhow::bail!(
                        "{source}: field `{section}.policy` = {:?}: no such file ({})",
                        file.display().to_string(),
                        path.display()
                    );
                }
                let device = crate::learning::ddpg::learning_device();
                crate::learning::policy_file::load(&path, &device)
                    .map(|_| ())
                    .with_context(|| format!("field `{section}.policy`"))
                    .with_context(|| format!("{source}: section `{section}`"))
            }
            None if self.loaded.scenario.pretrain.is_none() => anyhow::bail!(
                "{source}: section `{section}`: no policy; name a saved one in \
                 `{section}.policy` or add a `[pretrain]` section"
            ),
            None => Ok(()),
        }
    }

    /// Checks the personalities' own policies a section with
    /// `personal-policies = true` plays: beside a named policy, each
    /// condition's file (opened as the run will load it); else each
    /// condition in `pretrain.personalities`.
    pub fn check_personal_policies(
        &self,
        section: &str,
        named: Option<&Path>,
        conditions: &[String],
    ) -> Result<()> {
        use anyhow::Context as _;
        let source = self.loaded.source.display();
        let field = format!("field `{section}.personal-policies` = true");
        for name in personal_conditions(conditions) {
            match named {
                Some(file) => {
                    let path = pretrain::personal_policy_file(&self.loaded.dir.join(file), name);
                    if !path.is_file() {
                        anyhow::bail!(
                            "{source}: {field}: condition {name:?} has no policy of its own \
                             beside `{section}.policy` (no such file: {})",
                            path.display()
                        );
                    }
                    let device = crate::learning::ddpg::learning_device();
                    crate::learning::policy_file::load(&path, &device)
                        .map(|_| ())
                        .with_context(|| format!("{field}: the policy of {name:?}"))
                        .with_context(|| format!("{source}: section `{section}`"))?;
                }
                None => {
                    let trained = self
                        .loaded
                        .scenario
                        .pretrain
                        .as_ref()
                        .is_some_and(|p| p.personalities.iter().any(|q| q == name));
                    if !trained {
                        anyhow::bail!(
                            "{source}: {field}: condition {name:?} has no policy of its own; \
                             add it to `pretrain.personalities`, or name a saved policy with \
                             one beside it in `{section}.policy`"
                        );
                    }
                }
            }
        }
        Ok(())
    }
}

/// The conditions of `conditions` that play a policy of their own under
/// `personal-policies = true` (all but `no-core`), each once, in order.
pub fn personal_conditions(conditions: &[String]) -> Vec<&str> {
    let mut out: Vec<&str> = Vec::new();
    for c in conditions {
        if c != "no-core" && !out.contains(&c.as_str()) {
            out.push(c);
        }
    }
    out
}
