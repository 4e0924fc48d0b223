//! NICO output as a system: after every chunk it turns each session's
//! state into NICO's actuator commands (speech, face, head), stamped with
//! the simulated clock, into an outbox that the runner drains to the
//! recording and the command sink.
//!
//! Per session it acts once per cue: the greeting when an introduction
//! session (one without a negotiation) begins; each offer when it is out;
//! the request for reasons after each rejection; the closing line and a nod
//! or head shake when the negotiation ends. The face is shown when the
//! session begins (a fixed preset, as in the paper) or, with a mood face,
//! whenever the mood's preset changes. Offers are spoken in whole bonbons
//! (the participant's share rounded to 5 points).

use std::sync::Arc;

use affcore_components::negotiation::{Outcome, POINTS};
use affcore_components::nico::{
    Cue, Face, JointLimits, NicoCommand, NicoConfig, NicoError, Timed, commands_for, face_command,
    face_for_mood,
};
use affcore_components::session::{Negotiation, Phase, RobotMood, Session};
use bevy_ecs::prelude::*;

/// One command of one session.
#[derive(Clone, Debug, PartialEq)]
pub struct NicoEvent {
    /// The session.
    pub session: Entity,
    /// When it is due (simulated nanoseconds).
    pub t_ns: u64,
    /// The command.
    pub command: NicoCommand,
}

/// The output system's settings, the simulated time, and the commands not
/// yet drained.
#[derive(Resource)]
pub struct NicoOutput {
    /// Face, gestures and voice.
    pub config: NicoConfig,
    /// The joint limits no command leaves.
    pub limits: Arc<JointLimits>,
    /// The simulated time of the chunk that just ran, in nanoseconds.
    pub now_ns: u64,
    /// Commands in the order they were made.
    pub outbox: Vec<NicoEvent>,
    /// A joint the configuration lacks (the run stops on it).
    pub error: Option<NicoError>,
}

impl NicoOutput {
    /// An output with an empty outbox at time zero.
    pub fn new(config: NicoConfig, limits: Arc<JointLimits>) -> NicoOutput {
        NicoOutput {
            config,
            limits,
            now_ns: 0,
            outbox: Vec::new(),
            error: None,
        }
    }
}

/// What the robot has already acted on in a session.
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct NicoCues {
    started: bool,
    offers: usize,
    asked: usize,
    closed: bool,
    face: Option<affcore_components::nico::FacePreset>,
}

/// Express: each session's new cues become commands in the outbox.
pub fn express_sessions(
    mut output: ResMut<NicoOutput>,
    mut sessions: Query<(Entity, &Session, Option<&Negotiation>, &mut NicoCues)>,
    robots: Query<&RobotMood>,
) {
    let output = &mut *output;
    let now = output.now_ns;
    for (entity, session, game, mut cues) in &mut sessions {
        let mood = robots.get(session.robot).ok().and_then(|m| m.affect);
        let mut due: Vec<Cue> = Vec::new();
        if !cues.started && game.is_none() {
            due.push(Cue::Greeting);
        }
        if let Some(g) = game {
            if g.rejections > cues.asked && matches!(g.phase, Phase::Watching(_)) {
                due.push(Cue::AskReasons);
                cues.asked = g.rejections;
            }
            if g.rounds > cues.offers && g.phase == Phase::Proposing {
                let participant = g.offer.participant_points();
                due.push(Cue::Offer {
                    participant,
                    robot: POINTS - participant,
                });
                cues.offers = g.rounds;
            }
            if g.phase == Phase::Done && !cues.closed {
                let participant = g.offer.participant_points();
                due.push(match g.outcome {
                    Some(Outcome::Accepted) => Cue::Accepted {
                        participant,
                        robot: POINTS - participant,
                    },
                    _ => Cue::Aborted,
                });
                cues.closed = true;
            }
        }
        let face = match output.config.face {
            Face::Fixed { preset } => (!cues.started).then_some(preset),
            Face::Mood => {
                let preset = face_for_mood(mood.unwrap_or([0.0, 0.0]));
                (cues.face != Some(preset)).then_some(preset)
            }
        };
        if let Some(preset) = face {
            cues.face = Some(preset);
            output.outbox.push(NicoEvent {
                session: entity,
                t_ns: now,
                command: face_command(preset),
            });
        }
        cues.started = true;
        for cue in due {
            match commands_for(cue, mood, &output.config, &output.limits, now) {
                Ok(commands) => {
                    output
                        .outbox
                        .extend(
                            commands
                                .into_iter()
                                .map(|Timed { t_ns, command }| NicoEvent {
                                    session: entity,
                                    t_ns,
                                    command,
                                }),
                        )
                }
                Err(e) => output.error = Some(e),
            }
        }
    }
}
