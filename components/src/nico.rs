//! NICO's actuator vocabulary and what the robot does at each moment of an
//! interaction, modelled 1:1 on the NICO software's interfaces so that a
//! bridge to the robot only serialises:
//!
//! - **motion**: `setAngle(joint, angle_deg, fraction_max_speed)`, ROS topic
//!   `/nico/motion/setAngle`, message `nicomsg/sff` (`param1` joint,
//!   `param2` degrees, `param3` fraction of maximum speed in [0, 1]);
//! - **face**: a preset of `nico/faceExpression/sendFaceExpression`,
//!   message `nicomsg/s` (`param1`);
//! - **speech**: the service `nico/text_to_speech/say`, request
//!   `nicomsg/SayText` (`text`, `language`, `pitch` in octaves, `speed` as a
//!   factor, `blocking`).
//!
//! Joint limits come from a configuration ([`JointLimits`]); every angle is
//! clamped into them and every speed into [0, 1], whatever the mood, so no
//! command ever leaves them.
//!
//! What the robot does (the paper's robot, with its defaults): it greets
//! the participant in the introduction round; it says each offer ("I offer
//! you N points"), looking at the participant; after a rejection it asks
//! for the reasons; at the end it nods (accepted) or shakes its head
//! (aborted) and says a closing line. Its face is the same preset in every
//! condition, as in the paper; optionally the face follows the mood
//! ([`face_for_mood`]) and the head gestures are modulated by it
//! ([`Gestures::Mood`]).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// Head pitch (head_y, degrees) of NICO's recorded "look at the middle"
/// pose: towards a participant across the table. Positive pitches down.
pub const HEAD_Y_MIDDLE: f64 = 11.9;
/// Amplitude of a nod or a head shake (NICO's own examples: 20 degrees).
pub const GESTURE_AMPLITUDE: f64 = 20.0;
/// Speed of gestures as a fraction of the maximum (NICO's examples: 0.05).
pub const GESTURE_SPEED: f64 = 0.05;
/// One swing of a gesture (about 1.5 s at 0.05 in NICO's examples).
pub const SWING_NS: u64 = 1_500_000_000;

/// A face preset of `sendFaceExpression`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FacePreset {
    /// Smile.
    Happiness,
    /// Frown.
    Sadness,
    /// Angry brows.
    Anger,
    /// Disgust.
    Disgust,
    /// Raised brows, open mouth.
    Surprise,
    /// Fear.
    Fear,
    /// Neutral.
    Neutral,
    /// All LEDs off.
    Clear,
}

impl FacePreset {
    /// Every preset.
    pub const ALL: [FacePreset; 8] = [
        FacePreset::Happiness,
        FacePreset::Sadness,
        FacePreset::Anger,
        FacePreset::Disgust,
        FacePreset::Surprise,
        FacePreset::Fear,
        FacePreset::Neutral,
        FacePreset::Clear,
    ];

    /// The preset's name as NICO's face node expects it.
    pub fn name(self) -> &'static str {
        match self {
            FacePreset::Happiness => "happiness",
            FacePreset::Sadness => "sadness",
            FacePreset::Anger => "anger",
            FacePreset::Disgust => "disgust",
            FacePreset::Surprise => "surprise",
            FacePreset::Fear => "fear",
            FacePreset::Neutral => "neutral",
            FacePreset::Clear => "clear",
        }
    }
}

/// `nicomsg/sff`: a joint, an angle in degrees, a fraction of maximum speed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SetAngle {
    /// Joint name.
    pub param1: String,
    /// Angle in degrees.
    pub param2: f64,
    /// Fraction of maximum speed, [0, 1].
    pub param3: f64,
}

/// `nicomsg/s`: the face preset's name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaceExpression {
    /// Preset name.
    pub param1: String,
}

/// `nicomsg/SayText` request.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SayText {
    /// What to say.
    pub text: String,
    /// Language (gTTS, the paper's voice: `en-GB`).
    pub language: String,
    /// Pitch shift in octaves.
    pub pitch: f64,
    /// Speed factor.
    pub speed: f64,
    /// Whether the call waits until the robot has spoken.
    pub blocking: bool,
}

/// One actuator command.
#[derive(Clone, Debug, PartialEq)]
pub enum NicoCommand {
    /// Move a joint.
    SetAngle(SetAngle),
    /// Show a face preset.
    Face(FaceExpression),
    /// Say something.
    Say(SayText),
}

impl NicoCommand {
    /// The ROS topic or service the command goes to.
    pub fn topic(&self) -> &'static str {
        match self {
            NicoCommand::SetAngle(_) => "/nico/motion/setAngle",
            NicoCommand::Face(_) => "/nico/faceExpression/sendFaceExpression",
            NicoCommand::Say(_) => "/nico/text_to_speech/say",
        }
    }

    /// The ROS message or service type.
    pub fn ros_type(&self) -> &'static str {
        match self {
            NicoCommand::SetAngle(_) => "nicomsg/sff",
            NicoCommand::Face(_) => "nicomsg/s",
            NicoCommand::Say(_) => "nicomsg/SayText",
        }
    }
}

/// What goes wrong with a joint configuration.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum NicoError {
    /// A limit is not a finite interval.
    #[error("joint `{joint}`: angle limit [{lo}, {hi}] is not an interval of finite degrees")]
    BadLimit {
        /// The joint.
        joint: String,
        /// Lower limit.
        lo: f64,
        /// Upper limit.
        hi: f64,
    },
    /// A joint the robot moves is not configured.
    #[error("joint `{0}` has no angle limit in the configuration")]
    MissingJoint(String),
}

/// The joints the output system moves.
pub const HEAD_JOINTS: [&str; 2] = ["head_z", "head_y"];

/// Angle limits per joint, in degrees.
#[derive(Clone, Debug, PartialEq)]
pub struct JointLimits {
    joints: BTreeMap<String, (f64, f64)>,
}

impl JointLimits {
    /// Limits from (joint, lower, upper) in degrees; each must be a finite
    /// interval, and the head joints must be there.
    pub fn new(
        limits: impl IntoIterator<Item = (String, f64, f64)>,
    ) -> Result<JointLimits, NicoError> {
        let mut joints = BTreeMap::new();
        for (joint, lo, hi) in limits {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(NicoError::BadLimit { joint, lo, hi });
            }
            joints.insert(joint, (lo, hi));
        }
        for joint in HEAD_JOINTS {
            if !joints.contains_key(joint) {
                return Err(NicoError::MissingJoint(joint.to_owned()));
            }
        }
        Ok(JointLimits { joints })
    }

    /// The limit of `joint`.
    pub fn limit(&self, joint: &str) -> Option<(f64, f64)> {
        self.joints.get(joint).copied()
    }

    /// Every configured joint and its limit.
    pub fn iter(&self) -> impl Iterator<Item = (&str, (f64, f64))> {
        self.joints.iter().map(|(j, l)| (j.as_str(), *l))
    }

    /// A `setAngle` for `joint`, its angle clamped into the joint's limit
    /// (a non-finite angle becomes 0, then clamped) and its
    /// speed into [0, 1] (a non-finite speed becomes the gesture speed).
    pub fn set_angle(&self, joint: &str, angle: f64, fraction: f64) -> Result<SetAngle, NicoError> {
        let (lo, hi) = self
            .limit(joint)
            .ok_or_else(|| NicoError::MissingJoint(joint.to_owned()))?;
        let angle = if angle.is_finite() { angle } else { 0.0 };
        let fraction = if fraction.is_finite() {
            fraction
        } else {
            GESTURE_SPEED
        };
        Ok(SetAngle {
            param1: joint.to_owned(),
            param2: angle.clamp(lo, hi),
            param3: fraction.clamp(0.0, 1.0),
        })
    }
}

/// How the face is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "mode", deny_unknown_fields)]
pub enum Face {
    /// One preset in every condition (the paper).
    Fixed {
        /// The preset.
        preset: FacePreset,
    },
    /// The preset of the robot's mood ([`face_for_mood`]).
    Mood,
}

/// How head gestures are made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Gestures {
    /// The same in every condition (the paper).
    Fixed,
    /// Modulated by the mood: speed and amplitude grow with arousal, the
    /// head drops with displeasure.
    Mood,
}

/// The output system's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct NicoConfig {
    /// The face.
    pub face: Face,
    /// The head gestures.
    pub gestures: Gestures,
    /// Speech language.
    pub language: String,
    /// Speech pitch shift, octaves.
    pub pitch: f64,
    /// Speech speed factor.
    pub speed: f64,
}

impl Default for NicoConfig {
    /// Every field a scenario leaves out: the happy face and the same
    /// gestures in every condition (the paper), British English at its
    /// own pitch and speed.
    fn default() -> Self {
        NicoConfig {
            face: Face::Fixed {
                preset: FacePreset::Happiness,
            },
            gestures: Gestures::Fixed,
            language: "en-GB".to_owned(),
            pitch: 0.0,
            speed: 1.0,
        }
    }
}

/// The face preset of a mood (arousal, valence), on the circumplex:
///
/// | mood | preset |
/// |---|---|
/// | within 0.15 of neutral, or not finite | neutral |
/// | valence >= 0, arousal >= 0.5 | surprise |
/// | valence >= 0, arousal < 0.5 | happiness |
/// | valence < 0, arousal >= 0.3 | anger |
/// | valence < 0, 0 <= arousal < 0.3 | disgust |
/// | valence < 0, arousal < 0 | sadness |
pub fn face_for_mood(mood: [f64; 2]) -> FacePreset {
    let [a, v] = mood;
    if !(a.is_finite() && v.is_finite()) || a.hypot(v) < 0.15 {
        return FacePreset::Neutral;
    }
    match (v >= 0.0, a) {
        (true, a) if a >= 0.5 => FacePreset::Surprise,
        (true, _) => FacePreset::Happiness,
        (false, a) if a >= 0.3 => FacePreset::Anger,
        (false, a) if a >= 0.0 => FacePreset::Disgust,
        (false, _) => FacePreset::Sadness,
    }
}

/// A moment of the interaction that the robot acts on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cue {
    /// The introduction round begins.
    Greeting,
    /// An offer: the participant's and the robot's points.
    Offer {
        /// The participant's points.
        participant: u32,
        /// The robot's points.
        robot: u32,
    },
    /// The participant rejected; the robot asks why.
    AskReasons,
    /// The participant accepted.
    Accepted {
        /// The participant's points.
        participant: u32,
        /// The robot's points.
        robot: u32,
    },
    /// Twenty rejections: nobody gets anything.
    Aborted,
}

/// What the robot says at a cue.
pub fn line(cue: Cue) -> String {
    match cue {
        Cue::Greeting => "Hello, I am NICO. Today we will share 100 points; every 5 points \
                          buy one bonbon. I will make you offers, and you can accept or reject \
                          them. How excited are you to take part?"
            .to_owned(),
        Cue::Offer { participant, .. } => format!(
            "I offer you {participant} points, that is {} bonbons. Do you accept?",
            participant / 5
        ),
        Cue::AskReasons => "Why do you reject my offer? Please tell me your reasons.".to_owned(),
        Cue::Accepted { participant, robot } => {
            format!("Thank you! We have a deal: you get {participant} points and I keep {robot}.")
        }
        Cue::Aborted => {
            "We could not agree, so nobody gets any points this time. Thank you for playing."
                .to_owned()
        }
    }
}

/// One command and when it is due (nanoseconds of the simulated clock).
#[derive(Clone, Debug, PartialEq)]
pub struct Timed {
    /// When.
    pub t_ns: u64,
    /// What.
    pub command: NicoCommand,
}

/// The head gestures' speed, amplitude and pitch offset for a mood.
fn gesture_shape(config: &NicoConfig, mood: Option<[f64; 2]>) -> (f64, f64, f64) {
    match (config.gestures, mood) {
        (Gestures::Mood, Some([a, v])) if a.is_finite() && v.is_finite() => {
            let (a, v) = (a.clamp(-1.0, 1.0), v.clamp(-1.0, 1.0));
            (
                GESTURE_SPEED * (1.0 + 0.5 * a),
                GESTURE_AMPLITUDE * (1.0 + 0.25 * a),
                10.0 * (-v).max(0.0),
            )
        }
        _ => (GESTURE_SPEED, GESTURE_AMPLITUDE, 0.0),
    }
}

/// The commands for `cue` at `t_ns`, with the robot's current `mood`: the
/// speech, and the head gesture (swings one [`SWING_NS`] apart). Every
/// angle is within `limits`.
pub fn commands_for(
    cue: Cue,
    mood: Option<[f64; 2]>,
    config: &NicoConfig,
    limits: &JointLimits,
    t_ns: u64,
) -> Result<Vec<Timed>, NicoError> {
    let (speed, amplitude, drop) = gesture_shape(config, mood);
    let pitch = HEAD_Y_MIDDLE + drop;
    let mut out = vec![Timed {
        t_ns,
        command: NicoCommand::Say(SayText {
            text: line(cue),
            language: config.language.clone(),
            pitch: config.pitch,
            speed: config.speed,
            blocking: false,
        }),
    }];
    let mut at = |k: u64, joint: &str, angle: f64| -> Result<(), NicoError> {
        out.push(Timed {
            t_ns: t_ns + k * SWING_NS,
            command: NicoCommand::SetAngle(limits.set_angle(joint, angle, speed)?),
        });
        Ok(())
    };
    match cue {
        // Look at the participant.
        Cue::Greeting | Cue::Offer { .. } | Cue::AskReasons => {
            at(0, "head_z", 0.0)?;
            at(0, "head_y", pitch)?;
        }
        // Nod: down, up, back.
        Cue::Accepted { .. } => {
            at(0, "head_y", pitch + amplitude)?;
            at(1, "head_y", pitch - amplitude)?;
            at(2, "head_y", pitch)?;
        }
        // Shake: one side, the other, back.
        Cue::Aborted => {
            at(0, "head_z", amplitude)?;
            at(1, "head_z", -amplitude)?;
            at(2, "head_z", 0.0)?;
        }
    }
    Ok(out)
}

/// The face command for a preset.
pub fn face_command(preset: FacePreset) -> NicoCommand {
    NicoCommand::Face(FaceExpression {
        param1: preset.name().to_owned(),
    })
}

/// The three LED matrices of a preset, drawn into one mono8 image: the two
/// 8 x 8 eyebrows side by side on top, an empty row, the 8 x 16 mouth
/// below; each LED `scale` x `scale` pixels. Returns (width, height, pixels).
pub fn face_image(preset: FacePreset, scale: usize) -> (usize, usize, Vec<u8>) {
    let (cols, rows) = (16, 17);
    let mut leds = vec![false; cols * rows];
    let mut on = |r: usize, c: usize| {
        if r < rows && c < cols {
            leds[r * cols + c] = true;
        }
    };
    // Eyebrows: a row per column, tilted by the preset (rows 0-7).
    let brow = |c: usize, left: bool| -> Option<usize> {
        let inner = if left { c } else { 7 - c };
        match preset {
            FacePreset::Clear => None,
            FacePreset::Neutral | FacePreset::Happiness | FacePreset::Disgust => Some(4),
            FacePreset::Surprise | FacePreset::Fear => Some(2),
            FacePreset::Anger => Some(2 + inner * 4 / 7),
            FacePreset::Sadness => Some(6 - inner * 4 / 7),
        }
    };
    for c in 0..8 {
        if let Some(r) = brow(c, true) {
            on(r, c);
        }
        if let Some(r) = brow(c, false) {
            on(r, 8 + c);
        }
    }
    // Mouth (rows 9-16): a curve per column, or an open oval.
    for c in 2..14 {
        let x = (c as f64 - 7.5) / 5.5;
        let curve = |depth: f64| 12.5 + depth * (1.0 - x * x);
        match preset {
            FacePreset::Clear => {}
            FacePreset::Neutral => on(13, c),
            FacePreset::Happiness => on(curve(3.0).round() as usize - 2, c),
            FacePreset::Sadness | FacePreset::Disgust => on(curve(-2.5).round() as usize + 2, c),
            FacePreset::Anger => on(15 - usize::from(c % 2 == 0), c),
            FacePreset::Surprise | FacePreset::Fear => {
                let half = 3.0 * (1.0 - x * x).max(0.0).sqrt();
                on((12.5 - half).round() as usize, c);
                on((12.5 + half).round() as usize, c);
            }
        }
    }
    let (w, h) = (cols * scale, rows * scale);
    let mut pixels = vec![0u8; w * h];
    for r in 0..rows {
        for c in 0..cols {
            if leds[r * cols + c] {
                for dy in 0..scale {
                    let row = (r * scale + dy) * w;
                    pixels[row + c * scale..row + (c + 1) * scale].fill(255);
                }
            }
        }
    }
    (w, h, pixels)
}
