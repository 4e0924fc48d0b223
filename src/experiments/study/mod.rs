//! The paper's user study ("User Study", its table "Quantitative Analysis")
//! with simulated participants.
//!
//! A between-group study: every participant belongs to one condition group,
//! Patient High-arousal (patient time perception and excitatory social
//! conditioning) or Impatient Low-arousal (impatient and inhibitory). Each
//! participant first does an introduction round: the robot asks how excited
//! they are to take part, and what it perceives builds the participant's
//! affective memory and the robot's mood (a robot with no core, as the
//! paper's baseline). Both sub-conditions start from a copy of that mood.
//! Then the participant negotiates twice, in an order drawn for them: once
//! with the baseline robot (No Core) and once with the group's robot. The
//! participant's memory and history (the offers seen, their anger) carry
//! over from the first negotiation to the second, which is why the order is
//! drawn.
//!
//! All participants are users in one World and negotiate side by side:
//! every chunk runs the affect schedule and then the negotiation schedule,
//! as in any session run. The robots play the pre-trained policy, frozen
//! (the paper used its pre-trained model; its cores are frozen too).

mod experiment;
pub mod findings;
pub mod report;

pub use experiment::{Study, StudySummary};

use std::path::PathBuf;
use std::sync::Arc;

use affcore_components::affect::CoreClock;
use affcore_components::affective_core::{
    CoreCondition, Plasticity, SocialConditioning, TimePerception,
};
use affcore_components::negotiation::{MAX_REJECTIONS, Outcome};
use affcore_components::nico::{JointLimits, NicoCommand, NicoConfig};
use affcore_components::perception::{FeatureSpace, SyntheticSource, unit};
use affcore_components::respondents::{
    AcceptanceModel, Participant, PopulationShare, Style, draw_acceptance,
};
use affcore_components::session::SessionName;
use affcore_components::session::{Engaged, Negotiation, Phase, Respondent, RobotMood};
use affcore_components::synth::derive_seed;
use affcore_gwr::Real;
use affcore_systems::negotiation::Policy;
use affcore_systems::nico::{NicoCues, NicoOutput};
use affcore_systems::{NicoSchedule, nico_schedule};
use anyhow::{Context, Result, bail};
use bevy_ecs::prelude::{Entity, World};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::defaults::count;
use crate::engine::sessions::SessionTiming;
use crate::engine::world::{
    copy_mood, run_chunk, session_world, spawn_paper_robot, spawn_participant, start_negotiation,
    start_session,
};
use crate::experiments::mood::ExperimentNetworks;
use crate::io::nico::CommandSink;
use crate::io::recording::Recorder;

pub use report::{PAPER_TABLE, StudyResults, report_section, results_of, write_outputs};

/// The `[study]` section of a scenario.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct StudySpec {
    /// A saved policy (`policy.safetensors`), relative to the scenario
    /// file; without it the policy the scenario's `[pretrain]` trains.
    #[serde(default)]
    pub policy: Option<PathBuf>,
    /// Participants in the Patient High-arousal group (the paper's 16).
    #[serde(default = "count::<{ StudySpec::PATIENT_HIGH_AROUSAL }>")]
    pub patient_high_arousal: usize,
    /// Participants in the Impatient Low-arousal group (the paper's 15).
    #[serde(default = "count::<{ StudySpec::IMPATIENT_LOW_AROUSAL }>")]
    pub impatient_low_arousal: usize,
    /// Chunks of the introduction round ([`SessionTiming::INTRODUCTION`]).
    #[serde(default = "count::<{ SessionTiming::INTRODUCTION }>")]
    pub introduction: usize,
    /// Chunks the robot watches a participant explain a rejection
    /// ([`SessionTiming::WATCH`]).
    #[serde(default = "count::<{ SessionTiming::WATCH }>")]
    pub watch: usize,
    /// What the time-perception core's clock counts: `chunks` (since the
    /// negotiation began) or the participant's `rejections` so far.
    #[serde(default)]
    pub clock: affcore_components::affect::CoreClock,
    /// Probability that a chunk of a participant is missing (face or voice
    /// lost).
    #[serde(default)]
    pub missing: f64,
    /// Who the participants are: acceptance models and their shares.
    #[serde(default = "default_population")]
    pub population: Vec<PopulationShare>,
    /// How the robot's first offer is drawn: `uniform` (up to 20 points) or
    /// `bonbons` (one to four whole bonbons).
    #[serde(default)]
    pub first_offer: affcore_components::negotiation::FirstOffer,
    /// The folder, inside the run's, for the study's files (default: the
    /// run's own folder when the study is the scenario's only experiment,
    /// `study` otherwise).
    #[serde(default)]
    pub folder: Option<String>,
    /// Further studies of the same size with new participants (drawn from
    /// other seeds; the networks and the policy stay), to show how often
    /// each of the paper's directions appears at its sample size.
    #[serde(default)]
    pub replications: usize,
    /// Whether the two personalities play policies of their own, each
    /// pre-trained with its cores (`pretrain.personalities`, or, beside a
    /// named `policy`, `<stem>-<condition>.safetensors`); the baseline
    /// plays the main policy. `false`: one policy, as in the paper.
    #[serde(default)]
    pub personal_policies: bool,
}

/// The core conditions of the study's personalities, by name: those
/// `personal-policies = true` needs policies for.
pub fn personality_names() -> Vec<String> {
    StudyCondition::ALL
        .iter()
        .map(|c| c.cores().name())
        .filter(|n| n != "no-core")
        .collect()
}

/// The default participants: the respondent specification's models, in
/// shares that stand for people who know they are negotiating with a robot
/// that raises its offers (the paper saw them hold out): 40 % the paper's
/// own rule (nothing under 40 points; 10 % of 40-49; s of 50-69), 30 %
/// reference-dependent (logistic around 40 points, steepness 20, and the
/// best offer seen plus 5 points raises the bar), 20 % the Fehr-Schmidt
/// population (thresholds 0, 25, 33 and 44 points), 10 % who hold out for
/// half of the points and ask for half of every raise on top. The one-shot
/// logistic calibration (half of 10-20 % offers accepted) is left out: it
/// takes the robot's first, low offers, which the paper's participants
/// did not.
pub fn default_population() -> Vec<PopulationShare> {
    vec![
        PopulationShare {
            share: 0.4,
            acceptance: AcceptanceModel::Paper,
        },
        PopulationShare {
            share: 0.3,
            acceptance: AcceptanceModel::ReferenceDependent {
                s50: 0.4,
                k: 20.0,
                margin: 0.05,
            },
        },
        PopulationShare {
            share: 0.2,
            acceptance: AcceptanceModel::FehrSchmidtPopulation,
        },
        PopulationShare {
            share: 0.1,
            acceptance: AcceptanceModel::HoldOut {
                target: 0.5,
                greed: 0.5,
            },
        },
    ]
}

/// Checks a population (`section.population`): at least one kind with a
/// positive share, no negative shares, valid acceptance models; errors name
/// the field and the value.
pub fn validate_population(section: &str, population: &[PopulationShare]) -> Result<()> {
    if population.is_empty() {
        bail!("field `{section}.population` is empty: name at least one kind of participant");
    }
    for (i, p) in population.iter().enumerate() {
        if !(p.share >= 0.0 && p.share.is_finite()) {
            bail!(
                "field `{section}.population[{i}].share` = {}: must be at least 0",
                p.share
            );
        }
        p.acceptance
            .validate()
            .map_err(|e| anyhow::anyhow!("`{section}.population[{i}].acceptance`: {e}"))?;
    }
    if population.iter().map(|p| p.share).sum::<f64>() <= 0.0 {
        bail!("field `{section}.population`: the shares sum to 0");
    }
    Ok(())
}

impl StudySpec {
    /// The paper's Patient High-arousal group.
    pub const PATIENT_HIGH_AROUSAL: usize = 16;
    /// The paper's Impatient Low-arousal group.
    pub const IMPATIENT_LOW_AROUSAL: usize = 15;

    /// How its sessions' time runs.
    pub fn timing(&self) -> SessionTiming {
        SessionTiming {
            introduction: self.introduction,
            watch: self.watch,
            clock: self.clock,
        }
    }

    /// Checks the numbers; errors name the field and the value.
    pub fn validate(&self) -> Result<()> {
        self.timing().validate("study")?;
        if self.replications > 1000 {
            bail!(
                "field `study.replications` = {}: must be at most 1,000",
                self.replications
            );
        }
        if self.patient_high_arousal + self.impatient_low_arousal == 0 {
            bail!(
                "fields `study.patient-high-arousal` and `study.impatient-low-arousal` are \
                 both 0: no participants"
            );
        }
        if !(0.0..1.0).contains(&self.missing) {
            bail!(
                "field `study.missing` = {}: must lie in [0, 1)",
                self.missing
            );
        }
        validate_population("study", &self.population)?;
        Ok(())
    }
}

/// A condition group, and the robot its measured sub-condition uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    /// Patient time perception, excitatory social conditioning.
    PatientHighArousal,
    /// Impatient time perception, inhibitory social conditioning.
    ImpatientLowArousal,
}

impl Group {
    /// The measured robot's cores.
    pub fn condition(self) -> CoreCondition {
        match self {
            Group::PatientHighArousal => CoreCondition {
                time_perception: Some(TimePerception::Patient),
                social_conditioning: Some(SocialConditioning::Excitatory),
            },
            Group::ImpatientLowArousal => CoreCondition {
                time_perception: Some(TimePerception::Impatient),
                social_conditioning: Some(SocialConditioning::Inhibitory),
            },
        }
    }
}

/// What a negotiation's robot was: the baseline or a group's measured one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyCondition {
    /// No Core.
    Baseline,
    /// Patient and excitatory.
    PatientHighArousal,
    /// Impatient and inhibitory.
    ImpatientLowArousal,
}

impl StudyCondition {
    /// The three, in the table's order.
    pub const ALL: [StudyCondition; 3] = [
        StudyCondition::Baseline,
        StudyCondition::PatientHighArousal,
        StudyCondition::ImpatientLowArousal,
    ];

    /// `baseline`, `patient_high_arousal`, `impatient_low_arousal`.
    pub fn key(self) -> &'static str {
        match self {
            StudyCondition::Baseline => "baseline",
            StudyCondition::PatientHighArousal => "patient_high_arousal",
            StudyCondition::ImpatientLowArousal => "impatient_low_arousal",
        }
    }

    /// As the paper's table names it.
    pub fn title(self) -> &'static str {
        match self {
            StudyCondition::Baseline => "Baseline",
            StudyCondition::PatientHighArousal => "Patient High-arousal",
            StudyCondition::ImpatientLowArousal => "Impatient Low-arousal",
        }
    }

    fn cores(self) -> CoreCondition {
        match self {
            StudyCondition::Baseline => CoreCondition::NO_CORE,
            StudyCondition::PatientHighArousal => Group::PatientHighArousal.condition(),
            StudyCondition::ImpatientLowArousal => Group::ImpatientLowArousal.condition(),
        }
    }
}

/// One participant of the study.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ParticipantRecord {
    /// Index.
    pub participant: usize,
    /// Condition group.
    pub group: Group,
    /// Acceptance model (`paper`, `logistic`, ...).
    pub acceptance: String,
    /// Commanding or fawning.
    pub style: Style,
    /// How strongly their affect shows.
    pub expressiveness: f64,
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
struct Ticker<'a> {
    io: &'a mut StudyIo,
    chunk: u64,
    counts: NicoCounts,
}

impl Ticker<'_> {
    fn now(&self) -> u64 {
        self.chunk * CHUNK_NS
    }

    /// Runs one chunk of every session (the session schedule: affect,
    /// negotiation, NICO), then hands NICO's commands and the sessions'
    /// state on.
    fn tick<F: Real>(&mut self, world: &mut World) -> Result<()> {
        self.chunk += 1;
        self.set_clock(world);
        run_chunk(world)?;
        self.hand_on::<F>(world, true)
    }

    /// NICO acts on the sessions as they begin (before their first chunk).
    fn express<F: Real>(&mut self, world: &mut World) -> Result<()> {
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
    fn hand_on<F: Real>(&mut self, world: &mut World, after_chunk: bool) -> Result<()> {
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
            if let Some(sink) = &mut self.io.sink {
                sink.write(&name, event)?;
            }
            if let Some(recorder) = &mut self.io.recorder {
                recorder.nico(&name, event)?;
            }
        }
        if let Some(sink) = &mut self.io.sink {
            sink.flush()?;
        }
        if let Some(recorder) = &mut self.io.recorder {
            if after_chunk {
                recorder.record_tick::<F>(world, now)?;
            }
            recorder.end_chunk()?;
        }
        Ok(())
    }

    /// Names a session (for the sink and the recording), lets NICO act in
    /// it, and records its metadata.
    fn name_session(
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

    fn log(&mut self, message: &str) -> Result<()> {
        let now = self.now();
        match &mut self.io.recorder {
            Some(r) => r.log(now, 2, message),
            None => Ok(()),
        }
    }
}

/// The participants' points of a share.
fn points(share: f64) -> f64 {
    100.0 * share
}

struct Seat {
    user: Entity,
    intro_robot: Entity,
    group: Group,
    order: [StudyCondition; 2],
}

/// Runs the study: `spec`'s participants negotiate with robots of
/// `networks`' cores that play `policy` (each robot its condition's own,
/// where it has one); everything drawn from `seed`.
pub fn run_study<F: Real>(
    spec: &StudySpec,
    networks: &ExperimentNetworks<F>,
    space: &Arc<FeatureSpace>,
    policy: Policy,
    seed: u64,
    io: &mut StudyIo,
) -> Result<StudyRun> {
    spec.validate()?;
    let mut world = session_world(networks.perception.clone(), 2);
    world.insert_resource(policy);
    world.insert_resource(NicoOutput::new(io.nico.clone(), io.limits.clone()));
    world.add_schedule(nico_schedule());
    let mut ticker = Ticker {
        io,
        chunk: 0,
        counts: NicoCounts::default(),
    };
    let (seats, mut participants) =
        seat_participants::<F>(&mut world, &mut ticker, spec, networks, space, seed)?;
    // The introduction round: affect only, no offers.
    ticker.log(&format!("introduction round: {} participants", seats.len()))?;
    ticker.express::<F>(&mut world)?;
    for _ in 0..spec.introduction {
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
fn seat_participants<F: Real>(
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
        let measured = match group {
            Group::PatientHighArousal => StudyCondition::PatientHighArousal,
            Group::ImpatientLowArousal => StudyCondition::ImpatientLowArousal,
        };
        let order = if baseline_first {
            [StudyCondition::Baseline, measured]
        } else {
            [measured, StudyCondition::Baseline]
        };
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
            style: person.style,
            expressiveness: person.expressiveness,
            baseline_first,
            mood_after_introduction: None,
        });
        let user =
            spawn_participant::<F>(world, Box::new(source), Respondent::Participant(person))?;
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
            format!("p{i:02}-introduction"),
            &[
                ("participant", i.to_string()),
                ("group", format!("{group:?}")),
                ("condition", CoreCondition::NO_CORE.name()),
            ],
        )?;
        seats.push(Seat {
            user,
            intro_robot,
            group,
            order,
        });
    }
    Ok((seats, participants))
}

/// Negotiation `stage` (0 or 1) of every participant, with a robot of its
/// condition for that stage that starts from the introduction's mood;
/// returns the negotiations' records.
fn play_stage<F: Real>(
    world: &mut World,
    ticker: &mut Ticker<'_>,
    spec: &StudySpec,
    networks: &ExperimentNetworks<F>,
    seats: &[Seat],
    stage: usize,
    seed: u64,
) -> Result<Vec<NegotiationRecord>> {
    let n = seats.len();
    let mut records = Vec::with_capacity(n);
    let mut open = Vec::with_capacity(n);
    for (i, seat) in seats.iter().enumerate() {
        let condition = seat.order[stage];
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
    let most = MAX_REJECTIONS * (spec.watch + 1) + 2;
    ticker.log(&format!("negotiation {} of 2 begins", stage + 1))?;
    ticker.express::<F>(world)?;
    for _ in 0..most {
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
