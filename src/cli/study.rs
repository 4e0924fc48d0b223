//! `affcore study`: the paper's user study with real participants.

use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;

use affcore::engine::runner::{RunOptions, ServeSpec, run};
use affcore::engine::threads;
use affcore::experiments::{default_scenario, load_scenario};
use anyhow::{Context, Result};
use clap::{Args, Subcommand};

/// `affcore study`'s subcommands.
#[derive(Subcommand)]
pub enum StudyCommand {
    /// Serve the scenario's study to real participants in a web browser
    /// (one at a time), until the experimenter ends it.
    Serve(ServeArgs),
    /// Remove a participant's data from a study's data folder: their
    /// record, their rows of every table, their recording.
    Withdraw(WithdrawArgs),
    /// Write the chunks the participants' recordings hold (a face and a
    /// voice, labelled with the face's arousal-valence) as a folder that
    /// `affcore mccnn train` reads.
    Export(ExportArgs),
}

/// `affcore study export`'s arguments.
#[derive(Args)]
pub struct ExportArgs {
    /// The study's data folder.
    #[arg(long)]
    pub data: PathBuf,
    /// The folder to write (`labels.csv` and `clips/`).
    #[arg(long)]
    pub out: PathBuf,
}

/// `affcore study serve`'s arguments.
#[derive(Args)]
pub struct ServeArgs {
    /// The scenario file (default: scenarios/paper.toml); its networks and
    /// pre-training are trained first, then its `[study]` is served.
    pub scenario: Option<PathBuf>,
    /// Where to listen: PORT or HOST:PORT (loopback unless a host is named;
    /// port 0: any free one). Another address needs the access token.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8080")]
    pub addr: String,
    /// The participant's access token (default: none on loopback, a fresh
    /// one on any other address): at least 16 letters, digits, `-`, `_`,
    /// `.` or `~`.
    #[arg(long, value_parser = crate::cli::access_token)]
    pub token: Option<String>,
    /// The study's data folder (default studies/<scenario name>/), written
    /// as the study goes; a folder with a study of this scenario in it
    /// goes on with it.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// The training run's output folder (default runs/<scenario name>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed replacing the scenario's.
    #[arg(long, value_parser = crate::cli::whole::<u64>)]
    pub seed: Option<u64>,
    /// Worker threads for the training (default: all cores).
    #[arg(long, value_parser = crate::cli::thread_count)]
    pub threads: Option<usize>,
    /// Write the pages' addresses (with their keys) to this JSON file once
    /// the server listens.
    #[arg(long, value_name = "FILE")]
    pub urls: Option<PathBuf>,
    /// Serve the sessions live to Foxglove too, on PORT or HOST:PORT.
    #[arg(long, value_name = "ADDR")]
    pub live: Option<affcore::io::live::LiveAddr>,
    /// With --live: the access token Foxglove must give (default: none on
    /// loopback, a fresh one, printed, on any other address).
    #[arg(
        long,
        value_name = "TOKEN",
        value_parser = crate::cli::access_token,
        requires = "live",
        env = "AFFCORE_LIVE_TOKEN"
    )]
    pub live_token: Option<String>,
}

/// `affcore study withdraw`'s arguments.
#[derive(Args)]
pub struct WithdrawArgs {
    /// The participant's pseudonym (shown to them at the debriefing).
    pub id: String,
    /// The study's data folder.
    #[arg(long)]
    pub data: PathBuf,
}

/// Runs a `study` subcommand.
pub fn command(command: StudyCommand) -> Result<()> {
    match command {
        StudyCommand::Serve(args) => serve(args),
        StudyCommand::Withdraw(args) => {
            let gone = affcore::experiments::study::live::withdraw(&args.data, &args.id)?;
            out!(
                "withdrew {} (participant {}, {} negotiations, {} questionnaires) from {}",
                gone.id,
                gone.number,
                gone.negotiations.len(),
                gone.questionnaires.len(),
                args.data.display()
            );
            Ok(())
        }
        StudyCommand::Export(args) => {
            let e = affcore::experiments::study::live::export::export(&args.data, &args.out)?;
            for unread in &e.unread {
                eprintln!("not read: {unread}");
            }
            out!(
                "{} clips from {} participants ({} chunks without a face or a voice left out): {}",
                e.clips,
                e.participants,
                e.left_out,
                e.labels.display()
            );
            Ok(())
        }
    }
}

/// `PORT` or `HOST:PORT` as a socket address (loopback for a bare port).
fn socket_addr(text: &str) -> Result<SocketAddr> {
    let addr: affcore::io::live::LiveAddr = text
        .parse()
        .map_err(|e| anyhow::anyhow!("--addr {text}: {e}"))?;
    (addr.host.as_str(), addr.port)
        .to_socket_addrs()
        .with_context(|| format!("--addr {text}: cannot resolve {:?}", addr.host))?
        .next()
        .with_context(|| format!("--addr {text}: {:?} has no address", addr.host))
}

fn serve(args: ServeArgs) -> Result<()> {
    let addr = socket_addr(&args.addr)?;
    let used = threads::init_threads(args.threads);
    let loaded = match &args.scenario {
        Some(path) => load_scenario(path)?,
        None => default_scenario()?,
    };
    let data = args
        .data
        .clone()
        .unwrap_or_else(|| PathBuf::from("studies").join(&loaded.scenario.name));
    eprintln!(
        "training scenario `{}` from {} on {used} thread(s), then serving its study",
        loaded.scenario.name,
        loaded.source.display()
    );
    let options = RunOptions {
        out: args.out,
        seed: args.seed,
        progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        live: args.live.map(|addr| affcore::io::live::LiveSpec {
            addr,
            pace: 1.0,
            token: args.live_token,
        }),
        serve: Some(ServeSpec {
            addr,
            token: args.token,
            data: data.clone(),
            urls: args.urls,
        }),
        ..RunOptions::default()
    };
    let (_, dir) = run(&loaded, &options)?;
    out!(
        "study ended: participants' data in {}, the run's outputs in {}",
        data.display(),
        dir.display()
    );
    Ok(())
}
