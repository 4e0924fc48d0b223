//! The pre-training behind the [`Experiment`] interface: start states
//! perceived through the scenario's Perception-GWR, the policy trained and
//! assessed beside its replications, and the saved policy negotiating in
//! sessions.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use affcore_components::affective_core::Plasticity;
use affcore_components::negotiation::EpisodeMoodSource;
use affcore_components::perception::{FeatureSpace, PerceptionModel};
use affcore_components::synth::derive_seed;
use anyhow::{Context as _, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::findings::PretrainFindings;
use super::{
    Evaluation, PersonalPolicy, Personality, PretrainResults, PretrainSpec, Pretrained,
    Replication, RobotMoodMaker, assess, evaluate_baseline, personal_policy_file, pretrain,
    replicate, report_section, start_states, write_outputs,
};
use crate::engine::experiment::{Context, Experiment, ExperimentError, Plan, Provided};
use crate::engine::sessions::{LoadedPolicy, SessionSettings, run_negotiations};
use crate::learning::ddpg::Ddpg;

/// The pre-training as one of a scenario's experiments.
pub struct Pretrain;

/// A pre-training run: its results, and the policy it saved.
pub struct PretrainRun {
    /// Everything `results.json` holds.
    pub results: PretrainResults,
    /// Training episodes (the report's smoothing depends on them).
    pub episodes: usize,
    /// The saved policy.
    pub policy_file: PathBuf,
}

/// The pre-trained policy's figures as `summary.json` keeps them.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PretrainSummary {
    /// The trained policy without noise.
    #[serde(rename = "final")]
    pub final_: Evaluation,
    /// The fixed-increment baseline on the same episodes.
    pub baseline: Evaluation,
}

impl Experiment for Pretrain {
    const SECTION: &'static str = "pretrain";
    const FOLDER: &'static str = "pretrain";
    const IN_SHARD: bool = true;
    const VARIES: bool = true;
    type Spec = PretrainSpec;
    type Output = PretrainRun;
    type Summary = PretrainSummary;
    type Findings = PretrainFindings;

    fn networks(spec: &PretrainSpec) -> Vec<(&'static str, &str)> {
        vec![("perception", &spec.perception)]
    }

    fn check(spec: &PretrainSpec, plan: &Plan<'_>) -> Result<(), ExperimentError> {
        let source = plan.source.display();
        spec.validate()
            .with_context(|| format!("{source}: section `pretrain`"))?;
        if !spec.personalities.is_empty() {
            plan.check_robot(Self::SECTION, false)?;
        }
        let labelled = plan
            .planned
            .iter()
            .any(|p| p.name == spec.perception && p.readout.is_some());
        if !labelled {
            return Err(anyhow::anyhow!(
                "{source}: field `pretrain.perception` = {:?}: must name a network trained \
                 on `features`",
                spec.perception
            )
            .into());
        }
        Ok(())
    }

    fn run(spec: &PretrainSpec, cx: &Context<'_>) -> Result<PretrainRun, ExperimentError> {
        Ok(pretrain_policy(spec, cx).context("pre-training the negotiation policy")?)
    }

    fn summary(output: &PretrainRun) -> PretrainSummary {
        PretrainSummary {
            final_: output.results.final_,
            baseline: output.results.baseline,
        }
    }

    fn report(output: &PretrainRun) -> String {
        report_section(&output.results, output.episodes)
    }

    fn findings(output: &PretrainRun) -> Option<PretrainFindings> {
        PretrainFindings::of(&output.results.replications)
    }

    fn headline(summary: &PretrainSummary) -> Option<String> {
        let said = |e: &super::run::Evaluation| {
            format!(
                "{:.0} % of negotiations accepted at {:.1} offers each, the robot keeping {:.0} %",
                100.0 * e.acceptance_rate,
                e.mean_rounds,
                100.0 * e.mean_payoff
            )
        };
        Some(format!(
            "the trained policy: {} (the fixed-increment baseline: {})",
            said(&summary.final_),
            said(&summary.baseline)
        ))
    }

    fn provide(output: PretrainRun, provided: &mut Provided) {
        provided.insert(super::policies::PretrainedPolicy(output.policy_file));
    }
}

/// Pre-trains the policy on start states perceived through the scenario's
/// Perception-GWR, and writes its outputs.
fn pretrain_policy(spec: &PretrainSpec, cx: &Context<'_>) -> Result<PretrainRun> {
    let out = &cx.folder;
    let trained_perception = cx.networks.get(&spec.perception)?;
    let perception = &trained_perception.trained.network;
    let space = Arc::new(FeatureSpace::new(derive_seed(cx.seed, "feature-space")));
    let seed = derive_seed(cx.seed, "pretrain");
    let spec = &with_robot_mood(spec, cx, &space)?;
    let starts = start_states(spec, perception, &space, seed);
    // Each replication draws from its own seed, so the thread count does
    // not change them.
    let further: Vec<Replication> = (0..spec.replications)
        .into_par_iter()
        .map(|i| {
            replicate(
                spec,
                perception,
                &space,
                derive_seed(seed, &format!("replication-{i}")),
            )
        })
        .collect::<Result<_>>()?;
    let bar = crate::engine::progress::bar(cx.options.progress, "episodes");
    bar.set_length(spec.episodes as u64);
    let trained = pretrain(spec, &starts, seed, |done| bar.set_position(done as u64))
        .map_err(ExperimentError::into_anyhow)?;
    bar.finish_and_clear();
    let main = assess(spec, &starts, seed, &trained);
    let mut results = PretrainResults {
        sensitivity: main.sensitivity,
        replications: std::iter::once(main).chain(further).collect(),
        final_: main.final_,
        baseline: evaluate_baseline(spec, &starts, seed),
        baseline_step: spec.baseline_step,
        start_states: [starts.len() - spec.random, spec.random],
        updates: trained.ddpg.updates,
        sessions: None,
        personalities: Vec::new(),
        curve: trained.curve,
    };
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    diverged(&trained.ddpg, spec, "")?;
    let policy_file = out.join("policy.safetensors");
    results.personalities = personal_policies(spec, cx, &space, &starts, seed, &policy_file)?;
    write_outputs(out, &results, &trained.ddpg, spec.env.max_step)?;
    if spec.sessions > 0 {
        let model = Arc::new(cx.networks.perception(&spec.perception)?);
        let device = crate::learning::ddpg::learning_device();
        let loaded = crate::learning::policy_file::load(&policy_file, &device)?;
        let policy: Box<dyn affcore_systems::negotiation::NegotiationPolicy> = if spec.online {
            Box::new(LoadedPolicy::learning(trained.ddpg, loaded.max_step))
        } else {
            Box::new(LoadedPolicy::frozen(loaded.actor, loaded.max_step))
        };
        let picks: Vec<[f64; 2]> = (0..spec.sessions)
            .map(|i| {
                starts[(derive_seed(seed, &format!("session-{i}")) % starts.len() as u64) as usize]
            })
            .collect();
        results.sessions = Some(
            run_negotiations(
                &model,
                &space,
                policy,
                SessionSettings {
                    rewards: spec.rewards,
                    reaction: spec.env,
                    watch: spec.watch,
                    participants: None,
                },
                &picks,
                derive_seed(seed, "sessions"),
            )
            .map_err(ExperimentError::into_anyhow)?,
        );
        // The results now include the sessions.
        let path = out.join("results.json");
        crate::io::output::write_json(&path, &results)?;
    }
    Ok(PretrainRun {
        results,
        episodes: spec.episodes,
        policy_file,
    })
}

/// `spec`, with the robot's pipeline on its Perception-GWR wired in where
/// `env.mood = "robot"` asks for it.
fn with_robot_mood(
    spec: &PretrainSpec,
    cx: &Context<'_>,
    space: &Arc<FeatureSpace>,
) -> Result<PretrainSpec> {
    let mut spec = spec.clone();
    if spec.env.mood == EpisodeMoodSource::Robot {
        let model: PerceptionModel<f32> = cx.networks.perception(&spec.perception)?;
        spec.robot_mood = Some(Arc::new(RobotMoodMaker {
            model: Arc::new(model),
            space: space.clone(),
            watch: spec.watch,
            personality: None,
        }));
    }
    Ok(spec)
}

/// Pre-trains one policy per personality of `spec` (the main policy's
/// seed and start states, the personality's cores in the robot), saves
/// each beside `policy` and returns their figures, in the spec's order;
/// with replications, each personality's policy is pre-trained again on
/// every replication's seed and start states, as the main policy is.
fn personal_policies(
    spec: &PretrainSpec,
    cx: &Context<'_>,
    space: &Arc<FeatureSpace>,
    starts: &[[f64; 2]],
    seed: u64,
    policy: &Path,
) -> Result<Vec<PersonalPolicy>> {
    if spec.personalities.is_empty() {
        return Ok(Vec::new());
    }
    let networks = crate::experiments::mood::robot_networks(cx, Pretrain::SECTION)?;
    let conditions = spec.personality_conditions()?;
    let model = Arc::new(cx.networks.perception(&spec.perception)?);
    let perception = &cx.networks.get(&spec.perception)?.trained.network;
    let own = |condition| {
        let mut own = spec.clone();
        own.robot_mood = Some(Arc::new(RobotMoodMaker {
            model: model.clone(),
            space: space.clone(),
            watch: spec.watch,
            personality: Some(Personality {
                condition,
                cores: networks.cores(condition, Plasticity::Frozen),
            }),
        }));
        own
    };
    let train = |name: &str, own: &PretrainSpec, starts: &[[f64; 2]], seed: u64| {
        let trained = pretrain(own, starts, seed, |_| {})
            .map_err(ExperimentError::into_anyhow)
            .with_context(|| format!("the policy of personality {name:?}"))?;
        diverged(&trained.ddpg, spec, &format!(" for personality {name:?}"))?;
        let figures = assess(own, starts, seed, &trained);
        Ok::<_, anyhow::Error>((trained, figures))
    };
    // Every (personality, seed) pre-training at once: the main seed, then
    // each replication's, each drawn from its own seed.
    let seeds: Vec<u64> = std::iter::once(seed)
        .chain((0..spec.replications).map(|i| derive_seed(seed, &format!("replication-{i}"))))
        .collect();
    let jobs: Vec<(usize, usize)> = (0..conditions.len())
        .flat_map(|p| (0..seeds.len()).map(move |k| (p, k)))
        .collect();
    let done: Vec<(Pretrained, Replication)> = jobs
        .par_iter()
        .map(|&(p, k)| {
            let own = own(conditions[p]);
            let name = &spec.personalities[p];
            if k == 0 {
                return train(name, &own, starts, seeds[0]);
            }
            let starts = start_states(&own, perception, space, seeds[k]);
            train(name, &own, &starts, seeds[k])
        })
        .collect::<Result<_>>()?;
    // One run per (personality, seed), the personalities in turn.
    let mut runs = done.into_iter();
    let mut out = Vec::with_capacity(conditions.len());
    for name in &spec.personalities {
        let mut seeded = runs.by_ref().take(seeds.len());
        let Some((trained, figures)) = seeded.next() else {
            anyhow::bail!("the policy of personality {name:?} was not pre-trained");
        };
        let file = personal_policy_file(policy, name);
        crate::learning::policy_file::save(&trained.ddpg.actor, spec.env.max_step, &file)?;
        out.push(PersonalPolicy {
            condition: name.clone(),
            file: file
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default(),
            updates: trained.ddpg.updates,
            figures,
            replications: seeded.map(|(_, figures)| figures).collect(),
        });
    }
    Ok(out)
}

/// Refuses a policy whose weights are not finite, naming what to lower.
fn diverged(ddpg: &Ddpg, spec: &PretrainSpec, whose: &str) -> Result<()> {
    if crate::learning::policy_file::is_finite(&ddpg.actor) {
        return Ok(());
    }
    anyhow::bail!(
        "pre-training diverged{whose}: the actor's weights are not finite after {} updates; \
         lower field `pretrain.ddpg.actor-lr` (= {}) or `pretrain.ddpg.critic-lr` (= {}), or \
         the rewards' scale",
        ddpg.updates,
        spec.ddpg.actor_lr,
        spec.ddpg.critic_lr
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::ddpg::DdpgConfig;
    use affcore_components::negotiation::{PretrainEpisode, random_starts};

    /// Learning rates that `check` refuses, set by hand: the actor's
    /// weights stop being finite, and the guard names what to lower.
    #[test]
    fn a_diverged_policy_is_refused_naming_the_learning_rates() {
        let spec: PretrainSpec = toml::from_str("perception = \"p\"").expect("spec");
        let mut ddpg = Ddpg::new(DdpgConfig {
            actor_lr: 1e30,
            critic_lr: 1e30,
            ..DdpgConfig::default()
        });
        let starts = random_starts(20, 1);
        let mut seed = 0;
        while crate::learning::policy_file::is_finite(&ddpg.actor) && seed < 2_000 {
            let mut e = PretrainEpisode::new(spec.env, starts[seed as usize % 20], seed);
            while e.outcome.is_none() {
                let a = ddpg.random_action();
                ddpg.observe(e.step(a, &spec.rewards));
            }
            seed += 1;
        }
        let err = diverged(&ddpg, &spec, "").expect_err("diverged");
        let text = err.to_string();
        assert!(
            text.contains("pre-training diverged") && text.contains("`pretrain.ddpg.actor-lr`"),
            "{text}"
        );
        // A policy that learned sensibly passes.
        assert!(diverged(&Ddpg::new(DdpgConfig::default()), &spec, "").is_ok());
    }
}
