//! `affcore run`: a scenario's networks and experiments, and its outputs.

use std::path::PathBuf;

use affcore::engine::runner::{RunOptions, run};
use affcore::engine::threads;
use affcore::experiments::{default_scenario, load_scenario};
use anyhow::{Context as _, Result};
use clap::Args;

/// `affcore run`'s arguments.
#[derive(Args)]
pub struct RunArgs {
    /// The scenario file.
    pub scenario: Option<PathBuf>,
    /// Output folder (default runs/<scenario name>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed replacing the scenario's.
    #[arg(long, value_parser = crate::cli::whole::<u64>)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = crate::cli::thread_count)]
    pub threads: Option<usize>,
    /// Record the study's sessions to this MCAP file.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// The recording's encoding: `ros2` (CDR, the default) or `json`
    /// (default: the scenario's `[recording] encoding`).
    #[arg(long, value_enum, value_name = "ENCODING")]
    pub record_encoding: Option<affcore::io::recording::Encoding>,
    /// Serve the study's sessions live to Foxglove (the Foxglove WebSocket
    /// protocol) on PORT or HOST:PORT (loopback unless a host is named; 0
    /// for any free port). Off by default: no port is opened without it.
    #[arg(long, value_name = "ADDR")]
    pub live: Option<affcore::io::live::LiveAddr>,
    /// With --live: the access token clients must give (?token=...);
    /// default: none on a loopback address, a fresh one (printed) on any
    /// other.
    #[arg(
        long,
        value_name = "TOKEN",
        value_parser = crate::cli::access_token,
        requires = "live",
        env = "AFFCORE_LIVE_TOKEN"
    )]
    pub live_token: Option<String>,
    /// With --live: simulated seconds a wall second (1 plays sessions in
    /// real time; 0 runs as fast as it can).
    #[arg(long, value_name = "PACE", default_value_t = 1.0, requires = "live")]
    pub live_pace: f64,
    /// Play only part I of N of the crowd's sessions (0 <= I < N) and
    /// write its records for `affcore merge`.
    #[arg(long, value_parser = affcore::experiments::crowd::Shard::parse, allow_hyphen_values = true)]
    pub shard: Option<affcore::experiments::crowd::Shard>,
    /// Continue a crowd that SIGTERM or SIGINT stopped from the sessions it
    /// finished (kept in its output folder's crowd-progress.json); without
    /// one, run from the start. A requeued job can always pass it.
    #[arg(long)]
    pub resume: bool,
    /// The batched BMU search's back-end for the large-scale GWR
    /// experiment (default: the scenario's, else auto).
    #[arg(long, value_enum)]
    pub backend: Option<affcore::backends::bmu::BackendChoice>,
}

/// Runs the scenario (the default one without a path) and prints each
/// network's figures and where the outputs went.
pub fn command(args: RunArgs) -> Result<()> {
    let RunArgs {
        scenario,
        out,
        seed,
        threads,
        record,
        record_encoding,
        live,
        live_pace,
        live_token,
        shard,
        resume,
        backend,
    } = args;
    // SIGTERM and SIGINT stop the run at its next chunk boundary.
    affcore::stop::install_handlers().context("installing the signal handlers")?;
    let used = threads::init_threads(threads);
    let loaded = match scenario {
        Some(path) => load_scenario(&path)?,
        None => default_scenario()?,
    };
    eprintln!(
        "running scenario `{}` from {} on {used} thread(s)",
        loaded.scenario.name,
        loaded.source.display()
    );
    let options = RunOptions {
        out,
        seed,
        // A bar on a terminal, plain lines in a log.
        progress: true,
        record,
        record_encoding,
        live: live.map(|addr| affcore::io::live::LiveSpec {
            addr,
            pace: live_pace,
            token: live_token,
        }),
        shard,
        resume,
        backend,
        serve: None,
    };
    let (summary, dir) = run(&loaded, &options)?;
    // With NICO's commands on standard output, the summary goes to
    // standard error so that the output stays JSON lines.
    let commands_on_stdout = loaded
        .scenario
        .nico
        .as_ref()
        .and_then(|n| n.sink.as_deref())
        == Some("-");
    let say = |line: String| -> Result<()> {
        if commands_on_stdout {
            eprintln!("{line}");
        } else {
            out!("{line}");
        }
        Ok(())
    };
    for n in &summary.networks {
        let errors = match (n.qe_train, n.qe, &n.loaded) {
            (Some(qe_train), Some(qe), _) => format!("qe_train {qe_train:.6}  qe {qe:.6}"),
            (_, _, Some(file)) => format!("loaded from {file}"),
            _ => String::new(),
        };
        say(format!(
            "{:<28} neurons {:>6}  edges {:>6}  {errors}",
            n.name, n.neurons, n.edges
        ))?;
    }
    // What each experiment found, beside the paper, and where to read more.
    for (section, line) in loaded.registry.headlines(&summary.experiments)? {
        say(format!("{section}: {line}"))?;
    }
    let report = dir.join("report.md");
    if report.is_file() {
        say(format!("report: {}", report.display()))?;
    }
    say(format!("outputs in {}", dir.display()))?;
    Ok(())
}
