//! The study's run: every participant's introduction round and two
//! negotiations in one World, NICO's commands and the recording as the
//! sessions go, and each negotiation's record.

use std::sync::Arc;

use affcore_components::affect::CoreClock;
use affcore_components::affective_core::{CoreCondition, Plasticity};
use affcore_components::negotiation::{MAX_REJECTIONS, Outcome};
use affcore_components::nico::{JointLimits, NicoCommand, NicoConfig};
use affcore_components::perception::{FeatureSpace, SyntheticSource, unit};
use affcore_components::respondents::{Participant, Style, draw_acceptance};
use affcore_components::session::SessionName;
use affcore_components::session::{Engaged, Negotiation, Phase, Respondent, RobotMood};
use affcore_components::synth::derive_seed;
use affcore_gwr::Real;
use affcore_systems::negotiation::Policy;
use affcore_systems::nico::{NicoCues, NicoEvent, NicoOutput};
use affcore_systems::{NicoSchedule, nico_schedule};
use anyhow::{Context, Result, bail};
use bevy_ecs::prelude::{Entity, World};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::engine::world::{
    copy_mood, run_chunk, session_world, spawn_paper_robot, spawn_participant, start_negotiation,
    start_session,
};
use crate::experiments::mood::ExperimentNetworks;
use crate::io::nico::CommandSink;
use crate::io::recording::Recorder;

use super::{Group, StudyCondition, StudySpec};

/// One participant of the study.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ParticipantRecord {
    /// Index.
    pub participant: usize,
    /// Condition group.
    pub group: Group,
    /// Acceptance model (`paper`, `logistic`, ...; `person` for a real
    /// participant).
    pub acceptance: String,
    /// Commanding or fawning (a simulated participant's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub style: Option<Style>,
    /// How strongly their affect shows (a simulated participant's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expressiveness: Option<f64>,
    /// Whether the baseline negotiation came first.
    pub baseline_first: bool,
    /// The robot's mood after the introduction round.
    pub mood_after_introduction: Option<[f64; 2]>,
}

/// One negotiation of the study.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct NegotiationRecord {
    /// The participant.
    pub participant: usize,
    /// Their group.
    pub group: Group,
    /// The robot.
    pub condition: StudyCondition,
    /// 1 or 2: which of the participant's negotiations this was.
    pub order: usize,
    /// Accepted or aborted.
    pub outcome: Outcome,
    /// Rejections before it ended.
    pub rejections: usize,
    /// The participant's points of every offer, in order.
    pub offers: Vec<f64>,
    /// The robot's mood (arousal, valence) when it made each offer.
    pub moods: Vec<Option<[f64; 2]>>,
}

impl NegotiationRecord {
    /// The participant's points of the first offer.
    pub fn first_offer(&self) -> f64 {
        self.offers.first().copied().unwrap_or(0.0)
    }
    /// The participant's points of the last offer.
    pub fn final_offer(&self) -> f64 {
        self.offers.last().copied().unwrap_or(0.0)
    }
}

/// What the study's sessions produced.
#[derive(Clone, Debug, Serialize)]
pub struct StudyRun {
    /// Every participant.
    pub participants: Vec<ParticipantRecord>,
    /// Every negotiation, participant by participant, in the order played.
    pub negotiations: Vec<NegotiationRecord>,
    /// The NICO commands the sessions produced.
    pub nico: NicoCounts,
}

/// NICO commands made, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct NicoCounts {
    /// `SayText` requests.
    pub speech: usize,
    /// Face presets.
    pub face: usize,
    /// `setAngle` commands.
    pub motion: usize,
}

/// Where the study's NICO commands and recording go.
pub struct StudyIo {
    /// Face, gestures and voice.
    pub nico: NicoConfig,
    /// The joint limits.
    pub limits: Arc<JointLimits>,
    /// The JSON-lines command sink, if any.
    pub sink: Option<CommandSink>,
    /// The MCAP recording, if any.
    pub recorder: Option<Recorder>,
}

/// 500 ms chunks in nanoseconds of the simulated clock.
pub const CHUNK_NS: u64 = 500_000_000;

/// The simulated clock and the outputs each chunk goes to.
pub(super) struct Ticker<'a> {
    pub(super) io: &'a mut StudyIo,
    pub(super) chunk: u64,
    pub(super) counts: NicoCounts,
    /// What to do when the command sink fails: `false` fails the run (a
    /// simulated study); `true` (a live study, whose robot's bridge may
    /// go away) drops the sink, keeps why in `sink_lost`, and goes on with
    /// the page as the robot.
    pub(super) outlive_sink: bool,
    /// Why the command sink was dropped, if it was.
    pub(super) sink_lost: Option<String>,
}

impl Ticker<'_> {
    /// A command sink that failed: the run's error, or (outliving it)
    /// dropped.
    fn lose_sink(&mut self, error: anyhow::Error) -> Result<()> {
        if !self.outlive_sink {
            return Err(error);
        }
        eprintln!("the robot's command sink failed ({error:#}): the study goes on without it");
        self.sink_lost = Some(format!("{error:#}"));
        self.io.sink = None;
        Ok(())
    }

    pub(super) fn now(&self) -> u64 {
        self.chunk * CHUNK_NS
    }

    /// Runs one chunk of every session (the session schedule: affect,
    /// negotiation, NICO), then hands NICO's commands and the sessions'
    /// state on; returns the commands.
    pub(super) fn tick<F: Real>(&mut self, world: &mut World) -> Result<Vec<NicoEvent>> {
        self.chunk += 1;
        self.set_clock(world);
        run_chunk(world)?;
        self.hand_on::<F>(world, true)
    }

    /// NICO acts on the sessions as they begin (before their first chunk).
    pub(super) fn express<F: Real>(&mut self, world: &mut World) -> Result<Vec<NicoEvent>> {
        self.set_clock(world);
        world.try_run_schedule(NicoSchedule)?;
        self.hand_on::<F>(world, false)
    }

    fn set_clock(&self, world: &mut World) {
        let now = self.now();
        if let Some(mut out) = world.get_resource_mut::<NicoOutput>() {
            out.now_ns = now;
        }
    }

    /// NICO's commands go to the sink and the recording, and (after a
    /// chunk) the sessions' state to the recording.
    fn hand_on<F: Real>(&mut self, world: &mut World, after_chunk: bool) -> Result<Vec<NicoEvent>> {
        let now = self.now();
        let (events, error) = match world.get_resource_mut::<NicoOutput>() {
            Some(mut out) => (std::mem::take(&mut out.outbox), out.error.take()),
            None => (Vec::new(), None),
        };
        if let Some(e) = error {
            bail!("NICO output: {e}");
        }
        for event in &events {
            match event.command {
                NicoCommand::Say(_) => self.counts.speech += 1,
                NicoCommand::Face(_) => self.counts.face += 1,
                NicoCommand::SetAngle(_) => self.counts.motion += 1,
            }
            let name = world
                .get::<SessionName>(event.session)
                .map_or_else(|| format!("{:?}", event.session), |n| n.0.clone());
            if let Some(sink) = &mut self.io.sink
                && let Err(e) = sink.write(&name, event)
            {
                self.lose_sink(e.into())?;
            }
            if let Some(recorder) = &mut self.io.recorder {
                recorder.nico(&name, event)?;
            }
        }
        if let Some(sink) = &mut self.io.sink
            && let Err(e) = sink.flush()
        {
            self.lose_sink(e.into())?;
        }
        if let Some(recorder) = &mut self.io.recorder {
            if after_chunk {
                recorder.record_tick::<F>(world, now)?;
            }
            recorder.end_chunk()?;
        }
        Ok(events)
    }

    /// Names a session (for the sink and the recording), lets NICO act in
    /// it, and records its metadata.
    pub(super) fn name_session(
        &mut self,
        world: &mut World,
        session: Entity,
        name: String,
        fields: &[(&str, String)],
    ) -> Result<()> {
        if let Some(r) = &mut self.io.recorder {
            r.session(&name, fields)?;
        }
        world
            .entity_mut(session)
            .insert((SessionName(name), NicoCues::default()));
        Ok(())
    }

    pub(super) fn log(&mut self, message: &str) -> Result<()> {
        let now = self.now();
        match &mut self.io.recorder {
            Some(r) => Ok(r.log(now, crate::io::recording::LogLevel::Info, message)?),
            None => Ok(()),
        }
    }
}

/// The participants' points of a share.
pub(super) fn points(share: f64) -> f64 {
    100.0 * share
}

pub(super) struct Seat {
    /// The participant's number in the study (names their sessions and
    /// seeds their first offers).
    pub(super) participant: usize,
    pub(super) user: Entity,
    pub(super) intro_robot: Entity,
    pub(super) group: Group,
    pub(super) order: [StudyCondition; 2],
}

/// Runs the study: `spec`'s participants negotiate with robots of
/// `networks`' cores that play `policy` (each robot its condition's own,
/// where it has one); everything drawn from `seed`.
pub(crate) fn run_study<F: Real>(
    spec: &StudySpec,
    networks: &ExperimentNetworks<F>,
    space: &Arc<FeatureSpace>,
    policy: Policy,
    seed: u64,
    io: &mut StudyIo,
) -> Result<StudyRun> {
    spec.validate()?;
    let mut world = study_world(networks, io, policy);
    let mut ticker = Ticker {
        io,
        chunk: 0,
        counts: NicoCounts::default(),
        outlive_sink: false,
        sink_lost: None,
    };
    let (seats, mut participants) =
        seat_participants::<F>(&mut world, &mut ticker, spec, networks, space, seed)?;
    // The introduction round: affect only, no offers.
    ticker.log(&format!("introduction round: {} participants", seats.len()))?;
    ticker.express::<F>(&mut world)?;
    for _ in 0..spec.introduction {
        crate::stop::check()?;
        ticker.tick::<F>(&mut world)?;
    }
    for (seat, record) in seats.iter().zip(&mut participants) {
        record.mood_after_introduction = world
            .get::<RobotMood>(seat.intro_robot)
            .and_then(|m| m.affect);
        if let Some(mut engaged) = world.get_mut::<Engaged>(seat.intro_robot) {
            engaged.0 = None;
        }
    }
    let mut negotiations = Vec::with_capacity(2 * seats.len());
    for stage in 0..2 {
        negotiations.extend(play_stage::<F>(
            &mut world,
            &mut ticker,
            spec,
            networks,
            &seats,
            stage,
            seed,
        )?);
    }
    negotiations.sort_by_key(|r| (r.participant, r.order));
    Ok(StudyRun {
        participants,
        negotiations,
        nico: ticker.counts,
    })
}

/// Seats the participants: each a user with its source and answers, in
/// an introduction session with a No Core robot of its own.
pub(super) fn seat_participants<F: Real>(
    world: &mut World,
    ticker: &mut Ticker<'_>,
    spec: &StudySpec,
    networks: &ExperimentNetworks<F>,
    space: &Arc<FeatureSpace>,
    seed: u64,
) -> Result<(Vec<Seat>, Vec<ParticipantRecord>)> {
    let n = spec.patient_high_arousal + spec.impatient_low_arousal;
    let mut seats = Vec::with_capacity(n);
    let mut participants = Vec::with_capacity(n);
    for i in 0..n {
        let group = if i < spec.patient_high_arousal {
            Group::PatientHighArousal
        } else {
            Group::ImpatientLowArousal
        };
        let mut draws = ChaCha8Rng::seed_from_u64(derive_seed(seed, &format!("participant-{i}")));
        let acceptance = draw_acceptance(&spec.population, &mut draws);
        let baseline_first = unit(&mut draws) < 0.5;
        let order = group.order(baseline_first);
        let mut person =
            Participant::new(acceptance, derive_seed(seed, &format!("respondent-{i}")));
        let mut source = SyntheticSource::new(
            space.clone(),
            crate::engine::persons::STUDY + i as u64,
            derive_seed(seed, &format!("face-and-voice-{i}")),
            spec.missing,
        );
        source.express(&person.introduce(spec.introduction));
        participants.push(ParticipantRecord {
            participant: i,
            group,
            acceptance: person.model.name().to_owned(),
            style: Some(person.style),
            expressiveness: Some(person.expressiveness),
            baseline_first,
            mood_after_introduction: None,
        });
        seats.push(seat(
            world,
            ticker,
            networks,
            Box::new(source),
            Respondent::Participant(person),
            (i, group, order),
        )?);
    }
    Ok((seats, participants))
}

/// Seats participant `number` of `group`, meeting the robots in `order`:
/// a user perceived through `source` and answering as `respondent`, in an
/// introduction session (named, so that NICO acts in it) with a No Core
/// robot of its own.
pub(super) fn seat<F: Real>(
    world: &mut World,
    ticker: &mut Ticker<'_>,
    networks: &ExperimentNetworks<F>,
    source: Box<dyn affcore_components::perception::PerceptionSource>,
    respondent: Respondent,
    (number, group, order): (usize, Group, [StudyCondition; 2]),
) -> Result<Seat> {
    let user = spawn_participant::<F>(world, source, respondent)?;
    let intro_robot = spawn_paper_robot::<F>(
        world,
        CoreCondition::NO_CORE,
        networks.cores(CoreCondition::NO_CORE, Plasticity::Frozen),
        CoreClock::Chunks,
    )?;
    let session = start_session(world, intro_robot, user);
    ticker.name_session(
        world,
        session,
        format!("p{number:02}-introduction"),
        &[
            ("participant", number.to_string()),
            ("group", format!("{group:?}")),
            ("condition", CoreCondition::NO_CORE.name()),
        ],
    )?;
    Ok(Seat {
        participant: number,
        user,
        intro_robot,
        group,
        order,
    })
}

/// A session World on the study's Perception-GWR whose robots play
/// `policy`, NICO's commands made as `io` says.
pub(super) fn study_world<F: Real>(
    networks: &ExperimentNetworks<F>,
    io: &StudyIo,
    policy: Policy,
) -> World {
    let mut world = session_world(networks.perception.clone(), 2);
    world.insert_resource(policy);
    world.insert_resource(NicoOutput::new(io.nico.clone(), io.limits.clone()));
    world.add_schedule(nico_schedule());
    world
}

/// Starts negotiation `stage` of every participant: a robot of its
/// condition for that stage, from the introduction's mood, and the robot's
/// first offer; returns each session, its robot and its record so far.
pub(super) fn open_sessions<F: Real>(
    world: &mut World,
    ticker: &mut Ticker<'_>,
    spec: &StudySpec,
    networks: &ExperimentNetworks<F>,
    seats: &[Seat],
    stage: usize,
    seed: u64,
) -> Result<Vec<(Entity, Entity, NegotiationRecord)>> {
    let mut open = Vec::with_capacity(seats.len());
    for seat in seats {
        let (i, condition) = (seat.participant, seat.order[stage]);
        let robot = spawn_paper_robot::<F>(
            world,
            condition.cores(),
            networks.cores(condition.cores(), Plasticity::Frozen),
            spec.clock,
        )?;
        copy_mood::<F>(world, seat.intro_robot, robot)?;
        let offer = spec
            .first_offer
            .draw(&mut ChaCha8Rng::seed_from_u64(derive_seed(
                seed,
                &format!("first-offer-{i}-{stage}"),
            )));
        let session = start_negotiation(world, robot, seat.user, offer, spec.watch);
        ticker.name_session(
            world,
            session,
            format!("p{i:02}-{}", condition.key()),
            &[
                ("participant", i.to_string()),
                ("group", format!("{:?}", seat.group)),
                ("condition", condition.cores().name()),
                ("order", (stage + 1).to_string()),
            ],
        )?;
        let mood = world.get::<RobotMood>(robot).and_then(|m| m.affect);
        open.push((
            session,
            robot,
            NegotiationRecord {
                participant: i,
                group: seat.group,
                condition,
                order: stage + 1,
                outcome: Outcome::Aborted,
                rejections: 0,
                offers: vec![points(offer.participant)],
                moods: vec![mood],
            },
        ));
    }
    Ok(open)
}

/// Negotiation `stage` (0 or 1) of every participant, with a robot of its
/// condition for that stage that starts from the introduction's mood;
/// returns the negotiations' records.
pub(super) fn play_stage<F: Real>(
    world: &mut World,
    ticker: &mut Ticker<'_>,
    spec: &StudySpec,
    networks: &ExperimentNetworks<F>,
    seats: &[Seat],
    stage: usize,
    seed: u64,
) -> Result<Vec<NegotiationRecord>> {
    let mut open = open_sessions(world, ticker, spec, networks, seats, stage, seed)?;
    let mut records = Vec::with_capacity(open.len());
    let most = MAX_REJECTIONS * (spec.watch + 1) + 2;
    ticker.log(&format!("negotiation {} of 2 begins", stage + 1))?;
    ticker.express::<F>(world)?;
    for _ in 0..most {
        crate::stop::check()?;
        ticker.tick::<F>(world)?;
        let mut running = false;
        for (session, robot, record) in &mut open {
            let Some(game) = world.get::<Negotiation>(*session) else {
                continue;
            };
            if game.rounds > record.offers.len() {
                record.offers.push(points(game.offer.participant));
                record
                    .moods
                    .push(world.get::<RobotMood>(*robot).and_then(|m| m.affect));
            }
            running |= game.phase != Phase::Done;
        }
        if !running {
            break;
        }
    }
    for (session, _, mut record) in open {
        let game = world
            .get::<Negotiation>(session)
            .with_context(|| format!("participant {}: the session is gone", record.participant))?;
        if game.phase != Phase::Done {
            bail!(
                "participant {}: the negotiation did not end in {most} chunks",
                record.participant
            );
        }
        record.outcome = game.outcome.unwrap_or(Outcome::Aborted);
        record.rejections = game.rejections;
        if record.outcome == Outcome::Aborted {
            ticker.log(&format!(
                "p{:02}-{}: aborted after {} rejections",
                record.participant,
                record.condition.key(),
                record.rejections
            ))?;
        }
        records.push(record);
    }
    Ok(records)
}
