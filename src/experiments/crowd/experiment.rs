//! The crowd behind the [`Experiment`] interface: the whole crowd, or one
//! shard of it whose records `affcore merge` combines.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use affcore_components::perception::FeatureSpace;
use affcore_components::synth::derive_seed;
use anyhow::{Context as _, Result};
use serde::{Deserialize, Serialize};

use super::findings::CrowdFindings;
use super::shards::sha256_hex;
use super::{
    CrowdPolicies, CrowdRecord, CrowdResults, CrowdSpec, CrowdStopped, PROGRESS_FILE,
    PROGRESS_FORMAT, SHARD_FORMAT, Shard, ShardFile, build_crowd_without, crowd_results,
    play_crowd, read_progress, report_section, write_outputs, write_shard, write_shard_file,
};
use crate::engine::experiment::{Context, Experiment, ExperimentError, Plan, RobotUse};
use crate::experiments::pretrain::policies;

/// The crowd as one of a scenario's experiments.
pub struct Crowd;

/// What a crowd run made.
pub enum CrowdRun {
    /// The whole crowd's results (its files written).
    Whole(CrowdResults),
    /// One shard's records, written for `affcore merge`.
    Shard {
        /// The shard.
        shard: Shard,
        /// Sessions it played.
        sessions: usize,
        /// Sessions of the whole crowd.
        of: usize,
        /// Its records file.
        records: PathBuf,
    },
}

/// The crowd as `summary.json` keeps it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CrowdSummary {
    /// The figures of the whole crowd (absent for a shard).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub results: Option<CrowdResults>,
    /// The shard this run played, if it was one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
}

impl Experiment for Crowd {
    const SECTION: &'static str = "crowd";
    const ROBOT: RobotUse = RobotUse::Features;
    const FOLDER: &'static str = "crowd";
    const IN_SHARD: bool = true;
    const VARIES: bool = true;
    const READS: &'static [&'static str] = &["pretrain"];
    type Spec = CrowdSpec;
    type Output = CrowdRun;
    type Summary = CrowdSummary;
    type Findings = CrowdFindings;

    fn named_folder(spec: &CrowdSpec) -> Option<&str> {
        spec.folder.as_deref()
    }

    fn check(spec: &CrowdSpec, plan: &Plan<'_>) -> Result<(), ExperimentError> {
        let source = plan.source.display();
        spec.validate()
            .and_then(|()| spec.check_memory(plan.shard))
            .with_context(|| format!("{source}: section `crowd`"))?;
        policies::check_policy(plan, "crowd", spec.policy.as_deref())?;
        if spec.personal_policies {
            policies::check_personal_policies(
                plan,
                "crowd",
                spec.policy.as_deref(),
                &spec.conditions,
            )?;
        }
        Ok(())
    }

    fn run(spec: &CrowdSpec, cx: &Context<'_>) -> Result<CrowdRun, ExperimentError> {
        let policy = policies::policy(cx, spec.policy.as_deref(), "crowd")?;
        Ok(play(spec, cx, policy).context("the crowd")?)
    }

    fn summary(output: &CrowdRun) -> CrowdSummary {
        match output {
            CrowdRun::Whole(results) => CrowdSummary {
                results: Some(results.clone()),
                shard: None,
            },
            CrowdRun::Shard { shard, .. } => CrowdSummary {
                results: None,
                shard: Some(*shard),
            },
        }
    }

    fn report(output: &CrowdRun) -> String {
        match output {
            CrowdRun::Whole(results) => report_section(results),
            CrowdRun::Shard {
                shard,
                sessions,
                of,
                records,
            } => format!(
                "\n## Crowd: shard {}/{}\n\n{sessions} of the crowd's {of} sessions, their \
                 records in `{}`; `affcore merge` combines the shards into the crowd's \
                 results.\n",
                shard.part,
                shard.count,
                records.display()
            ),
        }
    }

    fn findings(output: &CrowdRun) -> Option<CrowdFindings> {
        match output {
            CrowdRun::Whole(results) => CrowdFindings::of(results),
            CrowdRun::Shard { .. } => None,
        }
    }
}

/// Plays the crowd (or this run's shard of it) with the policy saved at
/// `policy` and writes its outputs (or the shard's records).
fn play(spec: &CrowdSpec, cx: &Context<'_>, policy: PathBuf) -> Result<CrowdRun> {
    let (seed, out) = (cx.seed, &cx.folder);
    let networks = crate::experiments::mood::robot_networks(cx, Crowd::SECTION)?;
    let space = Arc::new(FeatureSpace::new(derive_seed(seed, "feature-space")));
    let device = crate::learning::ddpg::learning_device();
    let actor = crate::learning::policy_file::load(&policy, &device)?.plain;
    // The files the robots play, the main policy's first.
    let mut files = vec![policy.clone()];
    let mut policies = CrowdPolicies::from(actor);
    if spec.personal_policies {
        for (condition, file, own) in
            policies::personal_policies(&policy, &spec.conditions, "crowd")?
        {
            policies.personal.push((condition, own.plain));
            files.push(file);
        }
    }
    let shard = cx.options.shard.unwrap_or(Shard::WHOLE);
    let name = &cx.scenario.name;
    // What this run's shard file, and a stopped run's progress, say of it.
    let this = ShardFile {
        format: SHARD_FORMAT.to_owned(),
        scenario: name.clone(),
        seed,
        shard,
        crowd: spec.clone(),
        version: env!("CARGO_PKG_VERSION").to_owned(),
        scenario_text: cx.text.to_owned(),
        policy_digest: sha256_hex(&policy_bytes(&files)?),
        records: Vec::new(),
    };
    let progress_path = cx.outputs.shown(out).join(PROGRESS_FILE);
    let resumed = resumed_records(cx, &this, &progress_path)?;
    let finished: BTreeSet<usize> = resumed.iter().map(|r| r.index).collect();
    let bar = crate::engine::progress::bar(cx.options.progress, "sessions");
    let live = cx
        .live
        .map(|live| CrowdView::new(live, cx.options.record_encoding.unwrap_or_default()))
        .transpose()?;
    let mut failed = None;
    let mut world = build_crowd_without(
        spec,
        &networks,
        &space,
        &policies,
        derive_seed(seed, "crowd"),
        shard,
        &finished,
    )
    .map_err(ExperimentError::into_anyhow)?;
    let played = play_crowd::<f32>(&mut world, spec, |tick| {
        bar.set_length((tick.sessions + finished.len()) as u64);
        bar.set_position((tick.done + finished.len()) as u64);
        if let Some(view) = &live
            && failed.is_none()
        {
            failed = view.publish(tick).err();
        }
    });
    let (played, timing) = match played {
        Ok(played) => played,
        Err(error) => return Err(keep_progress(error, resumed, &this, &progress_path)),
    };
    if let Some(e) = failed {
        return Err(e);
    }
    bar.finish_and_clear();
    eprintln!(
        "crowd: {} sessions, {} session-chunks in {:.2} s ({:.0} session-chunks/s on {} \
         thread(s)){}",
        timing.sessions,
        timing.session_chunks,
        timing.seconds,
        timing.session_chunks as f64 / timing.seconds.max(1e-9),
        rayon::current_num_threads(),
        match resumed.len() {
            0 => String::new(),
            n => format!("; {n} more finished before the run was stopped"),
        }
    );
    // A finished crowd makes a stopped run's progress obsolete.
    cx.outputs.remove_on_commit(&progress_path);
    let mut records = resumed;
    records.extend(played);
    records.sort_by_key(|r| r.index);
    if shard.count > 1 {
        let sessions = records.len();
        let path = write_shard(out, &ShardFile { records, ..this })?;
        return Ok(CrowdRun::Shard {
            shard,
            sessions,
            of: spec.sessions,
            records: path,
        });
    }
    let mut results = crowd_results(spec, name, seed, &records);
    if spec.paired {
        results.chain = super::chain_links(spec, &records, &policies);
    }
    write_outputs(out, &results, &records)?;
    Ok(CrowdRun::Whole(results))
}

/// With `--resume`, the finished sessions of a stopped run of this crowd
/// (its progress file at `path`, checked against `this`); none without
/// one, or without `--resume` (then said, and the crowd starts over).
fn resumed_records(cx: &Context<'_>, this: &ShardFile, path: &Path) -> Result<Vec<CrowdRecord>> {
    if !path.exists() {
        if cx.options.resume {
            eprintln!(
                "crowd: no stopped run to resume ({} is absent); playing every session",
                path.display()
            );
        }
        return Ok(Vec::new());
    }
    if !cx.options.resume {
        eprintln!(
            "note: {} holds the finished sessions of a stopped run; this run starts over \
             (`--resume` would continue from them)",
            path.display()
        );
        return Ok(Vec::new());
    }
    let records = read_progress(path, this).context("--resume")?;
    eprintln!(
        "crowd: resuming from {}: {} sessions finished before the run was stopped",
        path.display(),
        records.len()
    );
    Ok(records)
}

/// A crowd stopped at a chunk boundary keeps its finished sessions (with
/// those it resumed) in its progress file at `path`; the error says so and
/// carries the [`crate::stop::Stopped`] (the exit code). Any other error
/// is returned as it is.
fn keep_progress(
    error: ExperimentError,
    resumed: Vec<CrowdRecord>,
    this: &ShardFile,
    path: &Path,
) -> anyhow::Error {
    let stopped = match error.into_boxed().downcast::<CrowdStopped>() {
        Ok(stopped) => *stopped,
        Err(other) => return anyhow::Error::from_boxed(other),
    };
    let of = stopped.sessions + resumed.len();
    let mut records = resumed;
    records.extend(stopped.finished);
    records.sort_by_key(|r| r.index);
    let finished = records.len();
    let file = ShardFile {
        format: PROGRESS_FORMAT.to_owned(),
        records,
        ..this.clone()
    };
    let kept = match write_shard_file(path, &file) {
        Ok(()) => format!(
            "{finished} of its {of} sessions finished, kept in {}; the same command with \
             `--resume` continues from them",
            path.display()
        ),
        Err(e) => format!("{finished} of its {of} sessions finished, but could not be kept: {e}"),
    };
    anyhow::Error::new(stopped.stopped).context(kept)
}

/// The bytes of the policy files a crowd played, one after another (the
/// main policy's alone without personal policies).
fn policy_bytes(files: &[PathBuf]) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    for file in files {
        bytes.extend(
            crate::resources::read_whole(file)
                .with_context(|| format!("{}: cannot read the policy", file.display()))?,
        );
    }
    Ok(bytes)
}

/// The crowd's progress in the live view: `/crowd/progress` after every
/// chunk, stamped with the simulated clock from the recordings' default
/// epoch.
struct CrowdView<'a> {
    live: &'a crate::io::live::Live,
    encoding: crate::io::recording::Encoding,
    schema: (&'static str, Vec<u8>),
}

impl<'a> CrowdView<'a> {
    const TYPE: &'static str = "affcore_msgs/msg/CrowdProgress";

    fn new(
        live: &'a crate::io::live::Live,
        encoding: crate::io::recording::Encoding,
    ) -> Result<Self> {
        live.begin();
        Ok(CrowdView {
            live,
            encoding,
            schema: encoding.schema(Self::TYPE)?,
        })
    }

    fn publish(&self, tick: &crate::experiments::crowd::CrowdTick) -> Result<()> {
        use crate::io::ros2::{CrowdProgress, Header, Time, count};
        // The simulated clock from the recordings' default epoch.
        let t_ns = crate::io::recording::Epoch::DEFAULT
            .unix_ns()
            .saturating_add((tick.chunk as u64 + 1) * crate::experiments::study::CHUNK_NS);
        let message = CrowdProgress {
            header: Header {
                stamp: Time::from_ns(t_ns),
                frame_id: "crowd".to_owned(),
            },
            chunk: count(tick.chunk),
            sessions: count(tick.sessions),
            done: count(tick.done),
            accepted: count(tick.accepted),
            faulted: count(tick.faulted),
        };
        let data = self
            .encoding
            .encode(&message)
            .map_err(anyhow::Error::from_boxed)?;
        let (encoding, text) = (&self.schema.0, &self.schema.1);
        self.live.publish(
            "/crowd/progress",
            Some((Self::TYPE, encoding, text)),
            self.encoding.message_encoding(),
            t_ns,
            &data,
        )?;
        self.live.tick(t_ns);
        Ok(())
    }
}
