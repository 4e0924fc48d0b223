//! The paper's user study with real participants (`affcore study serve`):
//! the scenario's networks and policy, trained as for the simulated study,
//! play real people one after another through a web page, with the
//! scenario's `[study]` timing, first offers and NICO, its `[recording]`
//! for each participant's session, and its command sink for the robot.
//!
//! - [`engine`]: the World and the protocol, one chunk every 500 ms;
//! - [`export`]: the recorded chunks as an MCCNN training folder;
//! - [`http`]: the pages and their requests;
//! - [`perception`]: what the participant's camera and microphone give,
//!   checked, placed on the circumplex and in the robot's feature space;
//! - [`questionnaires`]: the three questionnaires and their analysis;
//! - [`records`]: the data folder, written as the study goes, and
//!   withdrawal.

#[cfg(feature = "serve")]
pub mod engine;
pub mod export;
#[cfg(feature = "serve")]
pub mod http;
pub mod perception;
pub mod questionnaires;
pub mod records;

#[cfg(feature = "serve")]
use anyhow::{Context as _, Result};
#[cfg(feature = "serve")]
use std::net::SocketAddr;
#[cfg(feature = "serve")]
use std::path::PathBuf;

#[cfg(feature = "serve")]
use crate::engine::experiment::Context;
#[cfg(feature = "serve")]
use crate::experiments::study::StudyIo;
#[cfg(feature = "serve")]
use crate::experiments::study::StudySpec;

/// What a live study left when it ended.
#[cfg(feature = "serve")]
pub struct Served {
    /// The participants as a study run.
    pub run: crate::experiments::study::StudyRun,
    /// The data folder.
    pub data: PathBuf,
}

/// Serves the study: builds the robot's World on the scenario's trained
/// networks and `policy`, listens, prints the pages' addresses, and runs
/// participants until the experimenter ends the study.
#[cfg(feature = "serve")]
pub(crate) fn serve(
    spec: &StudySpec,
    cx: &Context<'_>,
    serve: &crate::engine::runner::ServeSpec,
    policy: affcore_systems::negotiation::Policy,
    io: &mut StudyIo,
    recording: Option<engine::RecordingSetup>,
) -> Result<Served> {
    spec.validate()?;
    let networks = crate::experiments::mood::robot_networks(cx, "study")?;
    let data = records::DataFolder::open(&serve.data, &cx.scenario.name)?;
    let shared = engine::Shared::new();
    let (commands, inbox) = std::sync::mpsc::channel();
    let server = http::Server::start(serve.addr, serve.token.clone(), commands, shared.clone())
        .with_context(|| format!("{}: cannot listen", serve.addr))?;
    let (addr, access) = (server.addr(), server.access().clone());
    let shown = if addr.ip().is_unspecified() {
        SocketAddr::new(std::net::Ipv4Addr::LOCALHOST.into(), addr.port())
    } else {
        addr
    };
    let participant = match &access.token {
        Some(t) => format!("http://{shown}/?token={t}"),
        None => format!("http://{shown}/"),
    };
    let experimenter = format!("http://{shown}/experimenter?token={}", access.key);
    if !addr.ip().is_loopback() {
        eprintln!(
            "warning: the study listens on {addr}, beyond this machine: anyone who can reach \
             it and has the token can take part (plain HTTP: use it on a network you trust)"
        );
    }
    eprintln!("participant's page: {participant}");
    eprintln!("experimenter's page: {experimenter}");
    eprintln!("data: {}", serve.data.display());
    if let Some(path) = &serve.urls {
        let text = serde_json::json!({"participant": participant, "experimenter": experimenter});
        crate::io::output::write_atomic(path, text.to_string().as_bytes())
            .with_context(|| format!("{}: cannot write", path.display()))?;
    }
    let seed = affcore_components::synth::derive_seed(cx.seed, "live-study");
    let perceiver = match spec.live_perception {
        crate::experiments::study::LivePerception::Expressions => {
            perception::Perceiver::Expressions
        }
        crate::experiments::study::LivePerception::Mccnn => {
            let media = cx
                .provided::<crate::learning::mccnn::perception::MediaPerception>()
                .context("field `study.live-perception` = \"mccnn\": the run has no MCCNN")?;
            perception::Perceiver::Mccnn(Box::new(perception::MccnnPerceiver::new(
                media.model.clone(),
            )))
        }
    };
    let setup = engine::Setup {
        spec,
        networks: &networks,
        policy,
        seed,
        data,
        shared,
        recording,
        live: cx.live.cloned(),
        perceiver,
    };
    let mut engine = engine::Engine::new(setup, io);
    let served = engine.serve(&inbox);
    let counts = engine.nico_counts();
    let run = engine.data().study_run(counts);
    drop(engine);
    server.stop();
    served?;
    Ok(Served {
        run,
        data: serve.data.clone(),
    })
}

/// Withdraws participant `id` from the study in `data`: their record,
/// their rows and their recording are removed.
pub fn withdraw(
    data: &std::path::Path,
    id: &str,
) -> Result<records::LiveParticipant, records::RecordsError> {
    let mut folder = records::DataFolder::open_any(data)?;
    folder.withdraw(id)
}
