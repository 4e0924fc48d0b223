//! The user study behind the [`Experiment`] interface: the study with the
//! frozen policy, NICO's commands to the sink and the sessions to the
//! recording when asked for, then its replications with new participants.

use std::path::Path;
use std::sync::Arc;

use affcore_components::perception::FeatureSpace;
use affcore_components::synth::derive_seed;
use anyhow::{Context as _, Result};
use serde::{Deserialize, Serialize};

use super::findings::StudyFindings;
use super::{
    Conditions, EffectSizes, StudyReplication, StudyResults, paper_directions, write_outputs,
};
use super::{NicoCounts, StudyIo, StudySpec, report_section, results_of, run_study};
use crate::engine::experiment::{Context, Experiment, ExperimentError, Plan, RobotUse};
use crate::engine::sessions::LoadedPolicy;
use crate::experiments::mood::ExperimentNetworks;
use crate::experiments::pretrain::policies;
use crate::io::nico::CommandSink;
use crate::io::recording::{Recorder, RecordingSummary, RunInfo};
use crate::learning::policy_file::PolicyFile;
use affcore_components::affective_core::CoreCondition;
use affcore_components::negotiation::RewardConfig;
use affcore_systems::negotiation::Policy;

/// The user study as one of a scenario's experiments.
pub struct Study;

/// A study run: its results and its findings beside its replications'.
pub struct StudyRun {
    /// Everything its `results.json` holds.
    pub results: StudyResults,
    /// Its findings and its replications', for a sensitivity table.
    pub findings: StudyFindings,
}

/// The user study's figures as `summary.json` keeps them.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StudySummary {
    /// Participants.
    pub participants: usize,
    /// The paper's table's figures per condition.
    pub conditions: Conditions,
    /// Hedges' g between the conditions.
    pub hedges_g: EffectSizes,
    /// NICO commands made.
    pub nico: NicoCounts,
    /// The recording, if the run made one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording: Option<RecordingSummary>,
}

impl Experiment for Study {
    const SECTION: &'static str = "study";
    const ROBOT: RobotUse = RobotUse::Features;
    const FOLDER: &'static str = "study";
    const VARIES: bool = true;
    const SERVES: bool = true;
    const READS: &'static [&'static str] = &["pretrain", "media"];
    type Spec = StudySpec;
    type Output = StudyRun;
    type Summary = StudySummary;
    type Findings = StudyFindings;

    fn named_folder(spec: &StudySpec) -> Option<&str> {
        spec.folder.as_deref()
    }

    fn check(spec: &StudySpec, plan: &Plan<'_>) -> Result<(), ExperimentError> {
        let source = plan.source.display();
        spec.validate()
            .with_context(|| format!("{source}: section `study`"))?;
        policies::check_policy(plan, "study", spec.policy.as_deref())?;
        if spec.live_perception == super::LivePerception::Mccnn
            && plan.spec::<crate::experiments::media::Media>().is_none()
        {
            return Err(crate::error::SettingError::invalid(
                "study.live-perception",
                format!(
                    "{source}: field `study.live-perception` = \"mccnn\": the scenario has no \
                     `[media]` whose MCCNN the live study could perceive with"
                ),
            )
            .into());
        }
        if spec.personal_policies {
            policies::check_personal_policies(
                plan,
                "study",
                spec.policy.as_deref(),
                &super::personality_names(),
            )?;
        }
        Ok(())
    }

    fn run(spec: &StudySpec, cx: &Context<'_>) -> Result<StudyRun, ExperimentError> {
        let policy = policies::policy(cx, spec.policy.as_deref(), "study")?;
        if let Some(serve) = &cx.options.serve {
            return Ok(live_study(spec, cx, &policy, serve).context("the live study")?);
        }
        Ok(user_study(spec, cx, &policy).context("the user study")?)
    }

    fn summary(output: &StudyRun) -> StudySummary {
        let r = &output.results;
        StudySummary {
            participants: r.participants,
            conditions: r.conditions,
            hedges_g: r.hedges_g,
            nico: r.nico,
            recording: r.recording.clone(),
        }
    }

    fn report(output: &StudyRun) -> String {
        report_section(&output.results)
    }

    fn findings(output: &StudyRun) -> Option<StudyFindings> {
        Some(output.findings.clone())
    }

    fn headline(summary: &StudySummary) -> Option<String> {
        use super::analysis::PAPER_TABLE;
        let c = &summary.conditions;
        let rows = [
            &c.baseline,
            &c.patient_high_arousal,
            &c.impatient_low_arousal,
        ];
        let join = |cells: Vec<String>| cells.join(" / ");
        let mean = |m: Option<f64>| m.map_or_else(|| "-".to_owned(), |m| format!("{m:.2}"));
        let percent = |f: f64| format!("{:.0} %", 100.0 * f);
        Some(format!(
            "{} participants; rejections before an acceptance {} (paper {}), negotiations \
             accepted {} (paper {}); no core / patient-excitatory / impatient-inhibitory",
            summary.participants,
            join(rows.iter().map(|r| mean(r.interactions.mean)).collect()),
            join(PAPER_TABLE.iter().map(|p| mean(Some(p.0[0].0))).collect()),
            join(rows.iter().map(|r| percent(r.success_rate)).collect()),
            join(PAPER_TABLE.iter().map(|p| percent(p.2)).collect()),
        ))
    }
}

/// The study's policies from the file at `policy` (and the
/// personalities' own beside it, where the spec asks for them).
fn load_policies(spec: &StudySpec, policy: &Path) -> Result<StudyPolicies> {
    let device = crate::learning::ddpg::learning_device();
    let shared = crate::learning::policy_file::load(policy, &device)?;
    let personal = if spec.personal_policies {
        policies::personal_policies(policy, &super::personality_names(), "study")?
            .into_iter()
            .map(|(condition, _, own)| (condition, own))
            .collect()
    } else {
        Vec::new()
    };
    Ok(StudyPolicies { shared, personal })
}

/// The run's information a recording keeps.
fn run_info(cx: &Context<'_>) -> RunInfo {
    RunInfo {
        seed: cx.seed,
        scenario: cx.scenario.name.clone(),
        source: (
            cx.source.file_name().map_or_else(
                || "scenario.toml".to_owned(),
                |n| n.to_string_lossy().into_owned(),
            ),
            cx.text.to_owned(),
        ),
    }
}

/// Where NICO's commands go: the scenario's `[nico]`, its sink opened
/// in `out` (appended to with `append`); no recording yet.
fn nico_io(cx: &Context<'_>, out: &Path, append: bool) -> Result<StudyIo> {
    let nico = cx.scenario.nico.clone().unwrap_or_default();
    let limits = nico.load_limits(cx.dir)?;
    Ok(StudyIo {
        nico: nico.config(),
        limits,
        sink: match &nico.sink {
            Some(target) if append => Some(CommandSink::open_appending(target, out)?),
            Some(target) => Some(CommandSink::open(target, out)?),
            None => None,
        },
        recorder: None,
    })
}

/// The scenario's `[recording]` with the run's `--record-encoding`.
fn recording_spec(cx: &Context<'_>) -> crate::io::recording::RecordingSpec {
    let mut recording = cx.scenario.recording.clone().unwrap_or_default();
    if let Some(encoding) = cx.options.record_encoding {
        recording.encoding = encoding;
    }
    recording
}

/// Runs the user study with the policy saved at `policy` and writes its
/// outputs (NICO's commands to the sink and the sessions to the recording
/// when asked for).
fn user_study(spec: &StudySpec, cx: &Context<'_>, policy: &Path) -> Result<StudyRun> {
    let (seed, out) = (cx.seed, &cx.folder);
    let networks = crate::experiments::mood::robot_networks(cx, Study::SECTION)?;
    let space = Arc::new(FeatureSpace::new(derive_seed(seed, "feature-space")));
    let policies = load_policies(spec, policy)?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let recording = recording_spec(cx);
    let mut io = nico_io(cx, out, false)?;
    let record_to = match (&cx.options.record, &cx.scenario.recording) {
        (Some(path), _) => Some(cx.outputs.place(path)),
        (None, Some(r)) => Some(out.join(&r.file)),
        (None, None) => None,
    };
    let live = cx.live.cloned();
    io.recorder = match (&record_to, live) {
        (None, None) => None,
        (path, live) => Some(Recorder::new(
            path.as_deref(),
            live,
            &run_info(cx),
            &recording,
            io.limits.clone(),
        )?),
    };
    let run = run_study(
        spec,
        &networks,
        &space,
        policies.frozen(),
        derive_seed(seed, "study"),
        &mut io,
    );
    // The recording is finished whether or not the study succeeded.
    let recording = match io.recorder.take() {
        Some(r) => r.finish(out, |p| cx.outputs.shown(p))?,
        None => None,
    };
    let run = run?;
    let mut results = results_of(spec, &run);
    let bare_io = || StudyIo {
        nico: io.nico.clone(),
        limits: io.limits.clone(),
        sink: None,
        recorder: None,
    };
    results.replications = replications(spec, &networks, &space, &policies, seed, bare_io)?;
    results.recording = recording;
    results.command_sink = io.sink.as_ref().map(|s| s.lines());
    write_outputs(out, &results)?;
    let findings = StudyFindings::of(
        &StudyReplication {
            seed: derive_seed(seed, "study"),
            directions: paper_directions(&results.conditions),
            conditions: results.conditions,
            hedges_g: results.hedges_g,
        },
        &results.replications,
    );
    Ok(StudyRun { results, findings })
}

/// Serves the study to real participants (`affcore study serve`), with
/// the policy saved at `policy`, until the experimenter ends it; the
/// participants' data go to the serve's data folder as the study goes, and
/// the run's study folder gets the same results when it ends.
#[cfg(feature = "serve")]
fn live_study(
    spec: &StudySpec,
    cx: &Context<'_>,
    policy: &Path,
    serve: &crate::engine::runner::ServeSpec,
) -> Result<StudyRun> {
    let policies = load_policies(spec, policy)?;
    std::fs::create_dir_all(&serve.data)
        .with_context(|| format!("{}: cannot create the data folder", serve.data.display()))?;
    let mut io = nico_io(cx, &serve.data, true)?;
    let file = cx.scenario.recording.is_some() || cx.options.record.is_some();
    // Real people's sessions are stamped with real time: the epoch is the
    // moment the server starts unless the scenario names one.
    let mut spec_of_recording = recording_spec(cx);
    spec_of_recording.epoch = spec_of_recording
        .epoch
        .or_else(|| Some(crate::io::recording::Epoch::now()));
    let recording = (file || cx.live.is_some()).then(|| super::live::engine::RecordingSetup {
        spec: spec_of_recording,
        info: run_info(cx),
        file,
    });
    let served = super::live::serve(spec, cx, serve, policies.frozen(), &mut io, recording)?;
    let mut results = results_of(spec, &served.run);
    results.command_sink = io.sink.as_ref().map(|s| s.lines());
    write_outputs(&cx.folder, &results)?;
    let findings = StudyFindings::of(
        &StudyReplication {
            seed: cx.seed,
            directions: paper_directions(&results.conditions),
            conditions: results.conditions,
            hedges_g: results.hedges_g,
        },
        &[],
    );
    Ok(StudyRun { results, findings })
}

/// Without the web server, a serve is refused.
#[cfg(not(feature = "serve"))]
fn live_study(
    _spec: &StudySpec,
    _cx: &Context<'_>,
    _policy: &Path,
    _serve: &crate::engine::runner::ServeSpec,
) -> Result<StudyRun> {
    anyhow::bail!("this affcore was built without the `serve` feature: `study serve` needs it")
}

/// The policy files a study plays: the main one, and the personalities'
/// own where `personal-policies = true`.
struct StudyPolicies {
    shared: PolicyFile,
    personal: Vec<(CoreCondition, PolicyFile)>,
}

impl StudyPolicies {
    /// A fresh, frozen copy of each, as the World's policy.
    fn frozen(&self) -> Policy {
        let frozen = |p: &PolicyFile| Box::new(LoadedPolicy::frozen(p.actor.clone(), p.max_step));
        self.personal.iter().fold(
            Policy::new(frozen(&self.shared), RewardConfig::default()),
            |policy, (c, p)| policy.with_personal(*c, frozen(p)),
        )
    }
}

/// The study's further runs with new participants (seeds derived from
/// `seed`), each with the same networks and a fresh copy of the policy,
/// NICO's commands going to a fresh `io()` (no sink, no recording).
fn replications(
    spec: &StudySpec,
    networks: &ExperimentNetworks<f32>,
    space: &Arc<FeatureSpace>,
    policies: &StudyPolicies,
    seed: u64,
    io: impl Fn() -> StudyIo,
) -> Result<Vec<StudyReplication>> {
    (0..spec.replications)
        .map(|i| {
            let seed = derive_seed(seed, &format!("study-replication-{i}"));
            let run = run_study(spec, networks, space, policies.frozen(), seed, &mut io())?;
            let r = results_of(spec, &run);
            Ok(StudyReplication {
                seed,
                directions: paper_directions(&r.conditions),
                conditions: r.conditions,
                hedges_g: r.hedges_g,
            })
        })
        .collect()
}
