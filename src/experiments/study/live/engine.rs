//! The live study's engine: one real participant at a time, in a World
//! whose sessions run the same schedules as the simulated study's (affect,
//! negotiation, NICO). The participant's page drives the protocol
//! (consent, the rules, the introduction round, two negotiations, a
//! questionnaire after each, the debriefing); the clock runs one 500 ms
//! chunk at a time while the participant is with the robot (the
//! introduction and the negotiations) and the page is connected, and stops
//! while the experimenter pauses. Everything the page shows comes from
//! here, as a numbered event log it replays when it reconnects.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use affcore_components::negotiation::Outcome;
use affcore_components::nico::NicoCommand;
use affcore_components::perception::{Chunk, FEATURE_DIM, PerceptionSource, unit};
use affcore_components::session::{
    AffectiveMemory, Engaged, Negotiation, Phase, Respondent, RobotMood,
};
use affcore_components::synth::derive_seed;
use affcore_systems::nico::NicoEvent;
use anyhow::{Context as _, Result};
use bevy_ecs::prelude::{Entity, World};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::questionnaires::{self, Ratings};
use super::records::{DataFolder, LiveParticipant, Status};
use crate::experiments::mood::ExperimentNetworks;
use crate::experiments::study::run::{
    CHUNK_NS, Seat, Ticker, open_sessions, points, seat, study_world,
};
use crate::experiments::study::{Group, NegotiationRecord, StudyCondition, StudySpec};
use crate::io::recording::{Recorder, RecordingSpec, RunInfo};

/// What a participant's page asks of the engine.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Action {
    /// The consent form: whether their face and voice may be recorded and
    /// perceived (without, the robot runs on the answers alone).
    Consent {
        /// Consent to the camera and the microphone.
        recording: bool,
        /// The camera and the microphone the page could open (with
        /// consent).
        #[serde(default)]
        devices: Option<Devices>,
    },
    /// The page's camera or microphone changed (unplugged, denied, back).
    Devices(Devices),
    /// The rules are read: the introduction round begins.
    Ready,
    /// The answer to offer `round`.
    Answer {
        /// The offer's round (1 for the first).
        round: usize,
        /// Accepted.
        accept: bool,
    },
    /// A filled-in questionnaire, after negotiation `order`.
    Questionnaire {
        /// 1 or 2.
        order: usize,
        /// Every item's rating, by key.
        ratings: BTreeMap<String, i64>,
    },
    /// The debriefing is read: the participant's session is complete.
    Finish,
}

/// The camera and the microphone a participant's page could open.
#[derive(Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Devices {
    /// Whether the page has a camera.
    pub camera: bool,
    /// Whether it has a microphone.
    pub microphone: bool,
    /// Why it has not, as the browser said.
    #[serde(default)]
    pub error: Option<String>,
}

/// What the experimenter asks of the engine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(tag = "action", rename_all = "snake_case", deny_unknown_fields)]
pub enum Control {
    /// Stops the clock (and refuses new participants).
    Pause,
    /// Starts it again.
    Resume,
    /// Ends the current participant's session, kept as interrupted.
    Abort,
    /// Ends the study: the server stops once the current participant's
    /// session is kept as interrupted.
    End,
}

/// A request the engine did not carry out, with the HTTP status it maps to.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Refusal {
    /// 409: not now (another participant, another stage); 400: malformed;
    /// 503: the study is paused or ended.
    pub status: u16,
    /// What was wrong.
    pub error: String,
}

impl Refusal {
    fn conflict(error: impl Into<String>) -> Refusal {
        Refusal {
            status: 409,
            error: error.into(),
        }
    }
}

/// The answer to a request.
pub type Reply<T> = tokio::sync::oneshot::Sender<Result<T, Refusal>>;

/// A request to the engine.
#[derive(Debug)]
pub enum Command {
    /// A participant's page opens (or reopens) with its page id.
    Join {
        /// The page's id (kept by the page across reloads).
        page: String,
        /// The answer.
        reply: Reply<()>,
    },
    /// A participant's page acts.
    Act {
        /// The page's id.
        page: String,
        /// What it does.
        action: Action,
        /// The answer.
        reply: Reply<()>,
    },
    /// A participant's page sends a chunk of its camera and microphone.
    Sense {
        /// The chunk (its page id inside).
        chunk: Box<super::perception::PageChunk>,
        /// The answer.
        reply: Reply<()>,
    },
    /// The experimenter acts.
    Control {
        /// What they do.
        control: Control,
        /// The answer.
        reply: Reply<()>,
    },
    /// A page's last event stream closed: the clock stops until it is
    /// back.
    Left {
        /// The page's id.
        page: String,
    },
    /// A page's event stream opened again.
    Back {
        /// The page's id.
        page: String,
    },
}

/// What the pages read: the current participant's events and the
/// experimenter's view, with a version that grows with every change.
#[derive(Debug, Default)]
pub struct Board {
    /// The page that holds the current participant.
    pub page: Option<String>,
    /// The current participant's events, numbered from `first`.
    pub events: Vec<Value>,
    /// The number of the first of `events`.
    pub first: u64,
    /// The experimenter's view.
    pub view: Value,
    /// Whether the engine has stopped.
    pub closed: bool,
}

/// The board the engine writes and the server reads, and the version
/// every change bumps (what the event streams wait on).
#[derive(Clone)]
pub struct Shared {
    /// The board.
    pub board: Arc<Mutex<Board>>,
    /// Bumped on every change.
    pub version: Arc<tokio::sync::watch::Sender<u64>>,
}

impl Shared {
    /// An empty board.
    pub fn new() -> Shared {
        Shared {
            board: Arc::new(Mutex::new(Board::default())),
            version: Arc::new(tokio::sync::watch::channel(0).0),
        }
    }

    /// Changes the board and tells the streams.
    pub fn update<T>(&self, f: impl FnOnce(&mut Board) -> T) -> T {
        let t = f(&mut self.board.lock().unwrap_or_else(PoisonError::into_inner));
        self.version.send_modify(|v| *v += 1);
        t
    }
}

impl Default for Shared {
    fn default() -> Self {
        Shared::new()
    }
}

/// A live participant's perception: the feature of the newest chunk their
/// page sent since the robot's last chunk (a page that runs ahead or
/// behind the engine's clock neither piles chunks up nor replays them); a
/// chunk with none is missing (no face in view, no consent, the page
/// late).
#[derive(Clone, Debug, Default)]
pub struct LiveSource {
    feed: Arc<Mutex<Option<Vec<f64>>>>,
}

impl LiveSource {
    /// Sets the next chunk's feature (in place of one not yet taken).
    pub fn push(&self, feature: Vec<f64>) {
        *self.feed.lock().unwrap_or_else(PoisonError::into_inner) = Some(feature);
    }
}

impl PerceptionSource for LiveSource {
    fn next_chunk(&mut self, out: &mut [f64]) -> Chunk {
        let next = self
            .feed
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        match next {
            Some(f) if f.len() == FEATURE_DIM && out.len() == FEATURE_DIM => {
                out.copy_from_slice(&f);
                Chunk::Feature
            }
            _ => Chunk::Missing,
        }
    }

    fn pending(&self) -> usize {
        usize::from(
            self.feed
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .is_some(),
        )
    }
}

/// Where the current participant is.
#[derive(Debug)]
enum Stage {
    Consent,
    Rules,
    Introduction {
        left: usize,
    },
    Negotiation {
        number: usize,
        session: Entity,
        robot: Entity,
        record: NegotiationRecord,
    },
    Questionnaire {
        number: usize,
    },
    Debriefing,
}

impl Stage {
    fn name(&self) -> &'static str {
        match self {
            Stage::Consent => "consent",
            Stage::Rules => "rules",
            Stage::Introduction { .. } => "introduction",
            Stage::Negotiation { .. } => "negotiation",
            Stage::Questionnaire { .. } => "questionnaire",
            Stage::Debriefing => "debriefing",
        }
    }
}

struct Current {
    id: String,
    page: String,
    connected: bool,
    /// Consent given and a camera open: the robot perceives the face.
    perceiving: bool,
    /// The participant's perception, as the robot reads it.
    feed: LiveSource,
    /// The last chunk the page sent: a face's arousal-valence, the audio's
    /// RMS.
    last: Option<(Option<[f64; 2]>, Option<f32>)>,
    group: Group,
    order: [StudyCondition; 2],
    number: usize,
    seat: Option<Seat>,
    stage: Stage,
}

/// How each participant's session is recorded (one MCAP file each, in the
/// data folder's `recordings/`, and the live view where the run serves
/// one).
pub struct RecordingSetup {
    /// The scenario's `[recording]`.
    pub spec: RecordingSpec,
    /// The run's seed, scenario and file.
    pub info: RunInfo,
    /// Whether each session goes to a file (`false`: to the live view
    /// only).
    pub file: bool,
}

/// What an engine runs on.
pub struct Setup<'a> {
    /// The scenario's `[study]`.
    pub spec: &'a StudySpec,
    /// The robot's networks.
    pub networks: &'a ExperimentNetworks<f32>,
    /// The policy the robots play.
    pub policy: affcore_systems::negotiation::Policy,
    /// The study's seed (groups, orders, first offers).
    pub seed: u64,
    /// Where the participants' data go.
    pub data: DataFolder,
    /// What the pages read.
    pub shared: Shared,
    /// How each participant's session is recorded, if it is.
    pub recording: Option<RecordingSetup>,
    /// The Foxglove live view, if the run serves one.
    pub live: Option<Arc<crate::io::live::Live>>,
    /// How the robot perceives a consenting participant's face and voice.
    pub perceiver: super::perception::Perceiver,
}

/// The engine: the World, the data folder, the current participant.
pub struct Engine<'a, 'io> {
    spec: &'a StudySpec,
    networks: &'a ExperimentNetworks<f32>,
    world: World,
    ticker: Ticker<'io>,
    seed: u64,
    data: DataFolder,
    shared: Shared,
    recording: Option<RecordingSetup>,
    live: Option<Arc<crate::io::live::Live>>,
    perceiver: super::perception::Perceiver,
    current: Option<Current>,
    paused: bool,
    ended: bool,
    started: Instant,
}

impl<'a, 'io> Engine<'a, 'io> {
    /// An engine for `setup`, NICO's commands going to `io`.
    pub fn new(
        setup: Setup<'a>,
        io: &'io mut crate::experiments::study::StudyIo,
    ) -> Engine<'a, 'io> {
        let Setup {
            spec,
            networks,
            policy,
            seed,
            data,
            shared,
            recording,
            live,
            perceiver,
        } = setup;
        let world = study_world(networks, io, policy);
        let engine = Engine {
            spec,
            networks,
            world,
            ticker: Ticker {
                io,
                chunk: 0,
                counts: crate::experiments::study::NicoCounts::default(),
                // The robot's bridge may go; the study goes on with the
                // page as the robot.
                outlive_sink: true,
                sink_lost: None,
            },
            seed,
            data,
            shared,
            recording,
            live,
            perceiver,
            current: None,
            paused: false,
            ended: false,
            started: Instant::now(),
        };
        engine.publish();
        engine
    }

    /// The study's data.
    pub fn data(&self) -> &DataFolder {
        &self.data
    }

    /// NICO's commands so far.
    pub fn nico_counts(&self) -> crate::experiments::study::NicoCounts {
        self.ticker.counts
    }

    /// Whether the clock runs: a participant is with the robot, their page
    /// is connected, and the study is not paused.
    pub fn ticking(&self) -> bool {
        !self.paused
            && self.current.as_ref().is_some_and(|c| {
                c.connected
                    && matches!(
                        c.stage,
                        Stage::Introduction { .. } | Stage::Negotiation { .. }
                    )
            })
    }

    /// Whether the study has ended.
    pub fn ended(&self) -> bool {
        self.ended
    }

    /// Serves `commands` until the study ends, ticking every 500 ms while
    /// [`Engine::ticking`].
    pub fn serve(&mut self, commands: &std::sync::mpsc::Receiver<Command>) -> Result<()> {
        let served = self.serve_until_ended(commands);
        // Closed whether or not a fault stopped it: the participant is kept
        // as interrupted and the pages' streams end.
        let closed = self.close();
        served.and(closed)
    }

    fn serve_until_ended(&mut self, commands: &std::sync::mpsc::Receiver<Command>) -> Result<()> {
        let chunk = Duration::from_nanos(CHUNK_NS);
        let mut next = Instant::now() + chunk;
        while !self.ended {
            let was_ticking = self.ticking();
            let wait = if was_ticking {
                next.saturating_duration_since(Instant::now())
            } else {
                Duration::from_millis(250)
            };
            match commands.recv_timeout(wait) {
                Ok(command) => self.handle(command)?,
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
            }
            if !self.ticking() {
                continue;
            }
            if !was_ticking {
                // The clock starts a whole chunk after it was stopped.
                next = Instant::now() + chunk;
            } else if Instant::now() >= next {
                self.tick()?;
                next += chunk;
            }
        }
        Ok(())
    }

    /// Carries out one request.
    pub fn handle(&mut self, command: Command) -> Result<()> {
        let (result, reply) = match command {
            Command::Join { page, reply } => (self.join(&page), reply),
            Command::Act {
                page,
                action,
                reply,
            } => (self.act(&page, action), reply),
            Command::Control { control, reply } => (self.control(control), reply),
            Command::Sense { chunk, reply } => (self.sense(&chunk), reply),
            Command::Left { page } => {
                self.connected(&page, false);
                return Ok(());
            }
            Command::Back { page } => {
                self.connected(&page, true);
                return Ok(());
            }
        };
        let result = match result {
            Ok(r) => r,
            Err(e) => {
                let _ = reply.send(Err(Refusal {
                    status: 500,
                    error: format!("{e:#}"),
                }));
                return Err(e);
            }
        };
        // The view shows the change before the request is answered.
        self.publish();
        let _ = reply.send(result);
        Ok(())
    }

    /// Whether the current participant's page is connected (their clock
    /// waits while it is not).
    fn connected(&mut self, page: &str, connected: bool) {
        if let Some(c) = self.current.as_mut().filter(|c| c.page == page) {
            c.connected = connected;
            self.publish();
        }
    }

    fn join(&mut self, page: &str) -> Answered {
        if let Some(c) = &mut self.current {
            if c.page == page {
                c.connected = true;
                return Ok(Ok(()));
            }
            return Ok(Err(Refusal::conflict(
                "another participant's session is running on this study; wait until it ends",
            )));
        }
        if self.ended || self.paused {
            return Ok(Err(Refusal {
                status: 503,
                error: if self.ended {
                    "the study has ended".into()
                } else {
                    "the study is paused; the experimenter resumes it".into()
                },
            }));
        }
        let number = self
            .data
            .records
            .participants
            .iter()
            .map(|p| p.number + 1)
            .max()
            .unwrap_or(0);
        let mut draws =
            ChaCha8Rng::seed_from_u64(derive_seed(self.seed, &format!("participant-{number}")));
        // Balanced assignment: the group with fewer participants so far,
        // a fair draw between them when they have as many.
        let [ph, il] = self.data.group_counts();
        let coin = unit(&mut draws) < 0.5;
        let group = match ph.cmp(&il) {
            std::cmp::Ordering::Less => Group::PatientHighArousal,
            std::cmp::Ordering::Greater => Group::ImpatientLowArousal,
            std::cmp::Ordering::Equal if coin => Group::PatientHighArousal,
            std::cmp::Ordering::Equal => Group::ImpatientLowArousal,
        };
        let baseline_first = unit(&mut draws) < 0.5;
        let order = group.order(baseline_first);
        let id = self.pseudonym(number);
        self.data.records.participants.push(LiveParticipant {
            id: id.clone(),
            number,
            group,
            baseline_first,
            consent_recording: false,
            status: Status::Running,
            mood_after_introduction: None,
            negotiations: Vec::new(),
            questionnaires: Vec::new(),
            recording: None,
            perception: Default::default(),
        });
        self.save()?;
        self.current = Some(Current {
            id,
            page: page.to_owned(),
            connected: true,
            perceiving: false,
            feed: LiveSource::default(),
            last: None,
            group,
            order,
            number,
            seat: None,
            stage: Stage::Consent,
        });
        self.shared.update(|b| {
            b.page = Some(page.to_owned());
            b.first += b.events.len() as u64;
            b.events.clear();
        });
        self.event(json!({"type": "stage", "stage": "consent"}));
        Ok(Ok(()))
    }

    /// A fresh pseudonym: six characters of an unambiguous alphabet, from
    /// the clock and the participant's number (not from the seed: two
    /// studies with one seed must not share pseudonyms).
    fn pseudonym(&self, number: usize) -> String {
        const ALPHABET: &[u8] = b"ABCDEFGHJKLMNPQRSTUVWXYZ23456789";
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let mut salt = 0u64;
        loop {
            let mut h = derive_seed(
                nanos ^ u64::from(std::process::id()).rotate_left(32),
                &format!("pseudonym-{number}-{salt}"),
            );
            let id: String = std::iter::once("P-".to_owned())
                .chain((0..6).map(|_| {
                    let c = ALPHABET[(h % ALPHABET.len() as u64) as usize] as char;
                    h /= ALPHABET.len() as u64;
                    c.to_string()
                }))
                .collect();
            if !self.data.records.participants.iter().any(|p| p.id == id) {
                return id;
            }
            salt += 1;
        }
    }

    fn act(&mut self, page: &str, action: Action) -> Answered {
        let Some(current) = self.current.as_ref() else {
            return Ok(Err(Refusal::conflict(
                "no participant's session is running",
            )));
        };
        if current.page != page {
            return Ok(Err(Refusal::conflict(
                "this page does not hold the running session",
            )));
        }
        let (due, want) = match (&action, &current.stage) {
            (Action::Consent { .. }, stage) => (matches!(stage, Stage::Consent), "consent"),
            (Action::Devices { .. }, stage) => (!matches!(stage, Stage::Consent), "after consent"),
            (Action::Ready, stage) => (matches!(stage, Stage::Rules), "the rules"),
            (Action::Answer { .. }, stage) => {
                (matches!(stage, Stage::Negotiation { .. }), "a negotiation")
            }
            (Action::Questionnaire { .. }, stage) => (
                matches!(stage, Stage::Questionnaire { .. }),
                "a questionnaire",
            ),
            (Action::Finish, stage) => (matches!(stage, Stage::Debriefing), "the debriefing"),
        };
        if !due {
            return Ok(Err(Refusal::conflict(format!(
                "the session is at its {} stage, not {want}",
                current.stage.name()
            ))));
        }
        match action {
            Action::Consent { recording, devices } => self.consent(recording, devices),
            Action::Devices(devices) => self.devices(devices),
            Action::Ready => self.ready(),
            Action::Answer { round, accept } => self.answer(round, accept),
            Action::Questionnaire { order, ratings } => self.questionnaire(order, &ratings),
            Action::Finish => self.end_participant(Status::Complete).map(Ok),
        }
    }

    /// The consent form: the participant is seated (NICO greets them with
    /// the rules). With consent, the devices the page could open decide
    /// whether the robot perceives them.
    fn consent(&mut self, recording: bool, devices: Option<Devices>) -> Answered {
        if let Some(p) = self.current_record() {
            p.consent_recording = recording;
        }
        if recording {
            self.set_devices(devices.unwrap_or_default());
        }
        // Seating saves the consent with the rest.
        self.seat()?;
        let mut detail = self.devices_detail();
        if let Value::Object(d) = &mut detail {
            d.insert("recording".into(), json!(recording));
        }
        self.set_stage(Stage::Rules, detail);
        Ok(Ok(()))
    }

    /// The page's camera or microphone changed.
    fn devices(&mut self, devices: Devices) -> Answered {
        if !self.current_record().is_some_and(|p| p.consent_recording) {
            return Ok(Err(Refusal::conflict(
                "the participant did not consent to the camera and the microphone",
            )));
        }
        self.set_devices(devices);
        self.save()?;
        let mut detail = self.devices_detail();
        if let Value::Object(d) = &mut detail {
            d.insert("type".into(), json!("devices"));
        }
        self.event(detail);
        Ok(Ok(()))
    }

    fn set_devices(&mut self, devices: Devices) {
        // What the browser said, kept short.
        let error = devices
            .error
            .map(|e| e.chars().take(200).collect::<String>());
        if let Some(p) = self.current_record() {
            p.perception.camera = devices.camera;
            p.perception.microphone = devices.microphone;
            p.perception.device_error = error;
        }
        if let Some(c) = self.current.as_mut() {
            c.perceiving = devices.camera;
        }
    }

    fn devices_detail(&mut self) -> Value {
        let perceiving = self.current.as_ref().is_some_and(|c| c.perceiving);
        let p = self
            .current_record()
            .map(|p| p.perception.clone())
            .unwrap_or_default();
        json!({
            "perceiving": perceiving,
            "camera": p.camera,
            "microphone": p.microphone,
            "device_error": p.device_error,
        })
    }

    /// A chunk of the participant's camera and microphone: checked,
    /// counted, recorded, and (a face found, the camera consented to) the
    /// robot's next chunk perceives it.
    fn sense(&mut self, chunk: &super::perception::PageChunk) -> Answered {
        let Some(current) = self.current.as_ref() else {
            return Ok(Err(Refusal::conflict(
                "no participant's session is running",
            )));
        };
        if current.page != chunk.page {
            return Ok(Err(Refusal::conflict(
                "this page does not hold the running session",
            )));
        }
        if !current.perceiving {
            return Ok(Err(Refusal::conflict(
                "the robot does not perceive this participant (no consent or no camera): \
                 nothing is taken",
            )));
        }
        if !matches!(
            current.stage,
            Stage::Introduction { .. } | Stage::Negotiation { .. }
        ) {
            return Ok(Err(Refusal::conflict(format!(
                "the participant is not with the robot (the {} stage)",
                current.stage.name()
            ))));
        }
        let sensed = match super::perception::check(chunk) {
            Ok(s) => s,
            Err(error) => {
                if let Some(p) = self.current_record() {
                    p.perception.refused += 1;
                }
                return Ok(Err(Refusal { status: 400, error }));
            }
        };
        let feature = self.perceiver.feature(&self.networks.perception, &sensed);
        if let Some(c) = self.current.as_mut() {
            if let Some(f) = feature {
                c.feed.push(f);
            }
            c.last = Some((
                sensed.face.as_ref().map(|f| f.affect),
                sensed.audio.as_ref().map(|a| a.rms),
            ));
        }
        if let Some(p) = self.current_record() {
            p.perception.chunks += 1;
            p.perception.faces += u64::from(sensed.face.is_some());
            p.perception.voiced += u64::from(sensed.audio.as_ref().is_some_and(|a| a.voiced()));
        }
        let now = self.ticker.now();
        if let Some(recorder) = self.ticker.io.recorder.as_mut() {
            let message = sensed_message(&sensed);
            let crop = sensed
                .face
                .as_ref()
                .map(|f| (affcore_components::media::FACE_SIDE, f.crop.as_slice()));
            recorder.sensed(now, message, sensed.frame.as_deref(), crop)?;
        }
        Ok(Ok(()))
    }

    /// The rules are read: the introduction round's clock starts.
    fn ready(&mut self) -> Answered {
        let left = self.spec.introduction;
        self.set_stage(Stage::Introduction { left }, json!({"chunks": left}));
        if left == 0 {
            self.end_introduction()?;
        }
        Ok(Ok(()))
    }

    /// The answer to offer `round`, taken by the next chunk.
    fn answer(&mut self, round: usize, accept: bool) -> Answered {
        let Some(current) = self.current.as_ref() else {
            return Ok(Err(Refusal::conflict(
                "no participant's session is running",
            )));
        };
        let Stage::Negotiation { session, .. } = current.stage else {
            return Ok(Err(Refusal::conflict("no negotiation is running")));
        };
        let user = current.seat.as_ref().map(|s| s.user);
        // An answer given and not yet taken by the next chunk.
        let pending = user
            .and_then(|u| self.world.get::<Respondent>(u))
            .is_some_and(|r| matches!(r, Respondent::Live { answer: Some(_) }));
        let game = self.world.get::<Negotiation>(session);
        let waiting = !pending && game.is_some_and(|g| g.phase == Phase::Proposing);
        let out = game.map_or(0, |g| g.rounds);
        if !waiting || round != out {
            return Ok(Err(Refusal::conflict(format!(
                "offer {round} is not waiting for an answer (offer {out} is {})",
                if waiting { "out" } else { "answered" }
            ))));
        }
        if let Some(mut respondent) = user.and_then(|u| self.world.get_mut::<Respondent>(u)) {
            *respondent = Respondent::Live {
                answer: Some(accept),
            };
        }
        self.event(json!({"type": "answered", "round": round, "accepted": accept}));
        Ok(Ok(()))
    }

    /// A filled-in questionnaire after negotiation `order`: checked and
    /// kept; then the next negotiation, or the debriefing.
    fn questionnaire(&mut self, order: usize, ratings: &BTreeMap<String, i64>) -> Answered {
        let Some(current) = self.current.as_ref() else {
            return Ok(Err(Refusal::conflict(
                "no participant's session is running",
            )));
        };
        let Stage::Questionnaire { number } = current.stage else {
            return Ok(Err(Refusal::conflict("no questionnaire is due")));
        };
        if order != number + 1 {
            return Ok(Err(Refusal::conflict(format!(
                "the questionnaire due is the one after negotiation {}, not {order}",
                number + 1
            ))));
        }
        let ratings = match questionnaires::check(ratings) {
            Ok(r) => r,
            Err(e) => {
                return Ok(Err(Refusal {
                    status: 400,
                    error: e.to_string(),
                }));
            }
        };
        let condition = current.order[number];
        if let Some(p) = self.current_record() {
            p.questionnaires.push(Ratings {
                order,
                condition,
                ratings,
            });
        }
        if number == 0 {
            // Starting the negotiation saves the questionnaire with it.
            self.start_negotiation(1)?;
        } else {
            self.save()?;
            self.debrief();
        }
        Ok(Ok(()))
    }

    /// The current participant's record in the data folder.
    fn current_record(&mut self) -> Option<&mut LiveParticipant> {
        let id = self.current.as_ref()?.id.clone();
        self.data.participant_mut(&id)
    }

    fn control(&mut self, control: Control) -> Answered {
        match control {
            Control::Pause => {
                self.paused = true;
                self.event(json!({"type": "paused", "paused": true}));
            }
            Control::Resume => {
                self.paused = false;
                self.event(json!({"type": "paused", "paused": false}));
            }
            Control::Abort => {
                if self.current.is_none() {
                    return Ok(Err(Refusal::conflict(
                        "no participant's session is running",
                    )));
                }
                self.end_participant(Status::Interrupted)?;
            }
            Control::End => {
                if self.current.is_some() {
                    self.end_participant(Status::Interrupted)?;
                }
                self.ended = true;
            }
        }
        Ok(Ok(()))
    }

    /// Seats the current participant: a user perceived live, answering
    /// from the page, in an introduction session with a No Core robot; the
    /// participant's recording begins; NICO greets them (the rules).
    fn seat(&mut self) -> Result<()> {
        let Some(current) = self.current.as_mut() else {
            return Ok(());
        };
        if let Some(setup) = &self.recording {
            // A file of the participant's own, and the live view if the
            // run serves one.
            let rel = setup
                .file
                .then(|| format!("recordings/{}.mcap", current.id));
            let path = rel.as_ref().map(|rel| self.data.dir().join(rel));
            if let Some(parent) = path.as_deref().and_then(std::path::Path::parent) {
                std::fs::create_dir_all(parent)
                    .with_context(|| format!("{}: cannot create", parent.display()))?;
            }
            self.ticker.io.recorder = Some(Recorder::new(
                path.as_deref(),
                self.live.clone(),
                &setup.info,
                &setup.spec,
                self.ticker.io.limits.clone(),
            )?);
            let id = current.id.clone();
            if let Some(p) = self.data.participant_mut(&id) {
                p.recording = rel;
            }
        }
        // The clock is not reset: NICO's time stamps grow over the whole
        // study, as a bridge to the robot orders them.
        let current = self.current.as_mut().context("the participant is gone")?;
        current.seat = Some(seat(
            &mut self.world,
            &mut self.ticker,
            self.networks,
            Box::new(current.feed.clone()),
            Respondent::Live { answer: None },
            (current.number, current.group, current.order),
        )?);
        let events = self.ticker.express::<f32>(&mut self.world)?;
        self.forward(events);
        self.save()
    }

    /// One chunk of the participant's session.
    pub fn tick(&mut self) -> Result<()> {
        let perceived = self
            .current
            .as_ref()
            .is_some_and(|c| c.seat.is_some() && c.feed.pending() > 0);
        if perceived && let Some(p) = self.current_record() {
            p.perception.perceived += 1;
        }
        let events = self.ticker.tick::<f32>(&mut self.world)?;
        self.forward(events);
        let Some(current) = self.current.as_mut() else {
            return Ok(());
        };
        match &mut current.stage {
            Stage::Introduction { left } => {
                *left = left.saturating_sub(1);
                if *left == 0 {
                    self.end_introduction()?;
                }
            }
            Stage::Negotiation {
                session,
                robot,
                record,
                ..
            } => {
                let (session, robot) = (*session, *robot);
                let Some(game) = self.world.get::<Negotiation>(session) else {
                    anyhow::bail!("the negotiation's session is gone");
                };
                let (rounds, phase, offer, rejections) =
                    (game.rounds, game.phase, game.offer, game.rejections);
                let outcome = game.outcome;
                let mood = self.world.get::<RobotMood>(robot).and_then(|m| m.affect);
                let mut news = Vec::new();
                if rejections > record.rejections && matches!(phase, Phase::Watching(_)) {
                    news.push(json!({"type": "watching", "chunks": self.spec.watch}));
                }
                record.rejections = rejections;
                if rounds > record.offers.len() {
                    record.offers.push(points(offer.participant));
                    record.moods.push(mood);
                    news.push(offer_event(rounds, offer.participant));
                }
                let done = phase == Phase::Done;
                if done {
                    record.outcome = outcome.unwrap_or(Outcome::Aborted);
                    news.push(json!({
                        "type": "outcome",
                        "accepted": record.outcome == Outcome::Accepted,
                        "points": offer.participant_points(),
                        "rejections": rejections,
                    }));
                }
                for e in news {
                    self.event(e);
                }
                if done {
                    self.end_negotiation()?;
                }
            }
            _ => {}
        }
        self.publish();
        Ok(())
    }

    fn end_introduction(&mut self) -> Result<()> {
        let Some(current) = self.current.as_mut() else {
            return Ok(());
        };
        let Some(seat) = &current.seat else {
            return Ok(());
        };
        let mood = self
            .world
            .get::<RobotMood>(seat.intro_robot)
            .and_then(|m| m.affect);
        if let Some(mut engaged) = self.world.get_mut::<Engaged>(seat.intro_robot) {
            engaged.0 = None;
        }
        let id = current.id.clone();
        if let Some(p) = self.data.participant_mut(&id) {
            p.mood_after_introduction = mood;
        }
        self.start_negotiation(0)
    }

    fn start_negotiation(&mut self, number: usize) -> Result<()> {
        let Some(current) = self.current.as_mut() else {
            return Ok(());
        };
        let seat = current
            .seat
            .as_ref()
            .context("the participant has no seat")?;
        let mut open = open_sessions::<f32>(
            &mut self.world,
            &mut self.ticker,
            self.spec,
            self.networks,
            std::slice::from_ref(seat),
            number,
            self.seed,
        )?;
        let (session, robot, record) = open.pop().context("no session opened")?;
        self.ticker.log(&format!(
            "{}: negotiation {} of 2 begins",
            current.id,
            number + 1
        ))?;
        let first = record.offers.first().copied().unwrap_or(0.0) / 100.0;
        current.stage = Stage::Negotiation {
            number,
            session,
            robot,
            record,
        };
        self.save()?;
        self.event(json!({"type": "stage", "stage": "negotiation", "number": number + 1}));
        let events = self.ticker.express::<f32>(&mut self.world)?;
        self.forward(events);
        self.event(offer_event(1, first));
        Ok(())
    }

    fn end_negotiation(&mut self) -> Result<()> {
        let Some(current) = self.current.as_mut() else {
            return Ok(());
        };
        let Stage::Negotiation {
            number,
            record,
            session,
            ..
        } = std::mem::replace(&mut current.stage, Stage::Consent)
        else {
            return Ok(());
        };
        if let Some(mut engaged) = self
            .world
            .get::<affcore_components::session::Session>(session)
            .map(|s| s.robot)
            .and_then(|r| self.world.get_mut::<Engaged>(r))
        {
            engaged.0 = None;
        }
        let id = current.id.clone();
        if let Some(p) = self.data.participant_mut(&id) {
            p.negotiations.push(record);
        }
        self.save()?;
        self.set_stage(
            Stage::Questionnaire { number },
            json!({"number": number + 1}),
        );
        Ok(())
    }

    fn debrief(&mut self) {
        let Some(current) = self.current.as_ref() else {
            return;
        };
        let detail = json!({
            "id": current.id,
            "group": current.group,
            "order": current.order.map(StudyCondition::title),
        });
        self.set_stage(Stage::Debriefing, detail);
    }

    /// Ends the current participant's session as `status`: their record
    /// saved, their recording finished, the page told.
    fn end_participant(&mut self, status: Status) -> Result<()> {
        let Some(current) = self.current.take() else {
            return Ok(());
        };
        if let Stage::Negotiation { record, .. } = current.stage {
            // A negotiation cut short is kept, as it stood, with its offers.
            if let Some(p) = self.data.participant_mut(&current.id) {
                p.negotiations.push(NegotiationRecord {
                    outcome: Outcome::Aborted,
                    ..record
                });
            }
        }
        // The next participant meets robots of their own in a World of
        // their own; the policy goes over to it.
        self.renew_world();
        if let Some(recorder) = self.ticker.io.recorder.take() {
            recorder.finish(self.data.dir(), std::path::Path::to_path_buf)?;
        }
        if let Some(p) = self.data.participant_mut(&current.id) {
            p.status = status;
        }
        self.save()?;
        self.event(json!({"type": "stage", "stage": match status {
            Status::Complete => "done",
            _ => "interrupted",
        }}));
        self.shared.update(|b| b.page = None);
        Ok(())
    }

    fn renew_world(&mut self) {
        let policy = self
            .world
            .remove_resource::<affcore_systems::negotiation::Policy>();
        if let Some(policy) = policy {
            self.world = study_world(self.networks, self.ticker.io, policy);
        }
    }

    /// Stops: a participant still running is kept as interrupted.
    fn close(&mut self) -> Result<()> {
        // Ending a participant saves; otherwise the last counts are saved.
        if self.current.is_some() {
            self.end_participant(Status::Interrupted)?;
        } else {
            self.save()?;
        }
        self.shared.update(|b| b.closed = true);
        self.publish();
        Ok(())
    }

    fn set_stage(&mut self, stage: Stage, detail: Value) {
        let name = stage.name();
        if let Some(c) = self.current.as_mut() {
            c.stage = stage;
        }
        let mut event = json!({"type": "stage", "stage": name});
        if let (Some(e), Value::Object(more)) = (event.as_object_mut(), detail) {
            e.extend(more);
        }
        self.event(event);
    }

    /// NICO's commands to the page (speech and face; the head's motion is
    /// the robot's own).
    fn forward(&self, events: Vec<NicoEvent>) {
        for e in events {
            match e.command {
                NicoCommand::Say(s) => self.event(json!({
                    "type": "say",
                    "text": s.text,
                    "language": s.language,
                    "pitch": s.pitch,
                    "speed": s.speed,
                })),
                NicoCommand::Face(f) => self.event(json!({"type": "face", "preset": f.param1})),
                NicoCommand::SetAngle(_) => {}
            }
        }
    }

    /// An event for the page, stamped with the wall clock (milliseconds
    /// since the Unix epoch, `t_ms`: the page measures how long after it
    /// was made it showed it).
    fn event(&self, mut event: Value) {
        if let Value::Object(e) = &mut event {
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_millis() as u64);
            e.insert("t_ms".into(), json!(now));
        }
        self.shared.update(|b| b.events.push(event));
    }

    fn save(&self) -> Result<()> {
        Ok(self.data.save(self.ticker.counts)?)
    }

    /// Writes the experimenter's view onto the board.
    fn publish(&self) {
        let current = self.current.as_ref().map(|c| {
            let (robot, offers, rejections) = match &c.stage {
                Stage::Negotiation { robot, record, .. } => {
                    (Some(*robot), record.offers.clone(), record.rejections)
                }
                _ => (c.seat.as_ref().map(|s| s.intro_robot), Vec::new(), 0),
            };
            let mood = robot
                .and_then(|r| self.world.get::<RobotMood>(r))
                .and_then(|m| m.affect);
            let memory = c
                .seat
                .as_ref()
                .and_then(|s| self.world.get::<AffectiveMemory>(s.user))
                .and_then(|m| m.affect);
            let negotiation = match &c.stage {
                Stage::Negotiation { number, .. } => Some(c.order[*number].title()),
                _ => None,
            };
            let none = super::records::PerceptionCounts::default();
            let perception = self
                .data
                .records
                .participants
                .iter()
                .find(|p| p.id == c.id)
                .map_or(&none, |p| &p.perception);
            json!({
                "id": c.id,
                "number": c.number,
                "perceiving": c.perceiving,
                "perception": {
                    "camera": perception.camera,
                    "microphone": perception.microphone,
                    "device_error": perception.device_error,
                    "chunks": perception.chunks,
                    "faces": perception.faces,
                    "voiced": perception.voiced,
                    "perceived": perception.perceived,
                    "refused": perception.refused,
                    "face_affect": c.last.and_then(|l| l.0),
                    "rms": c.last.and_then(|l| l.1),
                },
                "group": c.group,
                "order": c.order.map(StudyCondition::title),
                "stage": c.stage.name(),
                "robot": negotiation,
                "connected": c.connected,
                "mood": mood,
                "memory": memory,
                "offers": offers,
                "rejections": rejections,
            })
        });
        let participants: Vec<Value> = self
            .data
            .records
            .participants
            .iter()
            .map(|p| {
                json!({
                    "id": p.id,
                    "number": p.number,
                    "group": p.group,
                    "status": p.status,
                    "negotiations": p.negotiations.len(),
                    "questionnaires": p.questionnaires.len(),
                })
            })
            .collect();
        let sink = self.ticker.io.sink.as_ref().map(|s| s.lines());
        let view = json!({
            "scenario": self.data.records.scenario,
            "perception": self.perceiver.name(),
            "paused": self.paused,
            "ended": self.ended,
            "ticking": self.ticking(),
            "chunk": self.ticker.chunk,
            "uptime_s": self.started.elapsed().as_secs(),
            "groups": self.data.group_counts(),
            "planned": [self.spec.patient_high_arousal, self.spec.impatient_low_arousal],
            "current": current,
            "participants": participants,
            "robot": {
                "sink": self.ticker.io.sink.is_some(),
                "sink_lost": self.ticker.sink_lost,
                "commands": sink,
                "speech": self.ticker.counts.speech,
                "face": self.ticker.counts.face,
                "motion": self.ticker.counts.motion,
            },
        });
        self.shared.update(|b| b.view = view);
    }
}

/// A checked chunk as the recording keeps it.
fn sensed_message(sensed: &super::perception::Sensed) -> crate::io::ros2::Sensed {
    use crate::io::ros2::{Affect, Sensed};
    let face = sensed.face.as_ref();
    let audio = sensed.audio.as_ref();
    Sensed {
        // The recorder stamps it.
        header: Default::default(),
        chunk: sensed.chunk,
        face: face.is_some(),
        score: face.map_or(0.0, |f| f.score),
        bounds: face.map_or_else(Vec::new, |f| f.bounds.to_vec()),
        categories: face.map_or_else(Vec::new, |_| {
            super::perception::CATEGORIES
                .iter()
                .map(|c| (*c).to_owned())
                .collect()
        }),
        probabilities: face.map_or_else(Vec::new, |f| f.probabilities.to_vec()),
        affect: Affect::of(face.map(|f| f.affect)),
        sample_rate: audio.map_or(0, |a| a.rate),
        rms: audio.map_or(f32::NAN, |a| a.rms),
        samples: audio.map_or_else(Vec::new, |a| a.samples.clone()),
    }
}

/// An offer as the page shows it: as NICO says it, in whole bonbons (the
/// share rounded to 5 points), for each side.
fn offer_event(round: usize, share: f64) -> Value {
    use affcore_components::negotiation::{POINTS, POINTS_PER_BONBON, Split};
    let participant = Split::offering(share).participant_points();
    json!({
        "type": "offer",
        "round": round,
        "participant": participant,
        "robot": POINTS - participant,
        "bonbons": participant / POINTS_PER_BONBON,
        "robot_bonbons": (POINTS - participant) / POINTS_PER_BONBON,
        "share": share,
    })
}

/// A request's result: carried out or refused (the answer says why); an
/// error is a fault that stops the study.
type Answered = Result<Result<(), Refusal>>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_live_source_gives_the_newest_feature_once_and_a_missing_chunk_otherwise() {
        let mut source = LiveSource::default();
        let mut out = vec![0.0; FEATURE_DIM];
        assert_eq!(source.next_chunk(&mut out), Chunk::Missing);
        let feed = source.clone();
        feed.push(vec![0.5; FEATURE_DIM]);
        feed.push(vec![0.25; FEATURE_DIM]);
        // The newer replaces the one not yet taken.
        assert_eq!(source.pending(), 1);
        assert_eq!(source.next_chunk(&mut out), Chunk::Feature);
        assert!(out.iter().all(|&v| v == 0.25));
        // Taken once: the next chunk, with nothing new, is missing.
        assert_eq!(source.next_chunk(&mut out), Chunk::Missing);
        // A feature of the wrong size is a missing chunk, not a panic.
        feed.push(vec![1.0; 3]);
        assert_eq!(source.next_chunk(&mut out), Chunk::Missing);
        // A live person never ends.
        assert_eq!(source.next_chunk(&mut out), Chunk::Missing);
    }

    #[test]
    fn a_page_says_its_devices_as_the_page_script_sends_them() {
        let a: Action = serde_json::from_value(json!({
            "type": "devices", "camera": false, "microphone": true, "error": "video ended"
        }))
        .expect("parses");
        assert_eq!(
            a,
            Action::Devices(Devices {
                camera: false,
                microphone: true,
                error: Some("video ended".into()),
            })
        );
        assert!(
            serde_json::from_value::<Action>(
                json!({"type": "devices", "camera": true, "microphone": true, "video": 1})
            )
            .is_err()
        );
    }

    #[test]
    fn offers_show_as_nico_says_them() {
        let e = offer_event(3, 0.1093);
        assert_eq!(
            (e["participant"].as_u64(), e["robot"].as_u64()),
            (Some(10), Some(90))
        );
        assert_eq!(
            (e["bonbons"].as_u64(), e["robot_bonbons"].as_u64()),
            (Some(2), Some(18))
        );
        assert_eq!(e["round"], 3);
    }
}
