//! Who the simulated people are. A person's id fixes how they look and
//! sound in the synthetic feature space, so each use draws its people from
//! a range of its own: nobody whose features trained or fitted a network
//! comes back as a participant, and two experiments' people never meet.
//!
//! | ids | who |
//! |---|---|
//! | `0 ..` | networks on `features` (`persons` people), then the readout's fit (the next `persons`) and its held-out test (8 more) |
//! | [`TRUTH_CORES`] `..` | the clips of the cores trained on true affect (tests and benchmarks) |
//! | [`PERCEIVED_CLIPS`] `..` | clips perceived through a Perception-GWR (networks on `perceived` data) |
//! | [`MOOD_CLIPS`] `..` | the mood experiment's generated clips |
//! | [`PRETRAIN_CLIPS`] `..` | the clips whose perceived winners are the pre-training's start states |
//! | [`PRETRAIN_SESSIONS`] `..` | the respondents of the pre-training's sessions in the World |
//! | [`STUDY`] `..` | the user study's participants |
//! | [`CROWD`] `..` | a crowd's participants, one per session |
//! | [`LARGE_GWR_QUERIES`] `..` | the large-scale experiment's queries (labelled, never trained on) |
//!
//! A pre-training episode with the robot's mood renders its respondent as a
//! person whose id is a seed drawn for the episode (far above these
//! ranges). The crowd and the large-scale queries share a range: they are
//! different runs' people and never share a World or a network.

/// The first person of the clips that train the cores on true affect.
pub const TRUTH_CORES: u64 = 500;
/// The first person of clips perceived for a network's data.
pub const PERCEIVED_CLIPS: u64 = 10_000;
/// The first person of the mood experiment's generated clips.
pub const MOOD_CLIPS: u64 = 30_000;
/// The first person of the pre-training's start-state clips.
pub const PRETRAIN_CLIPS: u64 = 40_000;
/// The first respondent of the pre-training's sessions.
pub const PRETRAIN_SESSIONS: u64 = 50_000;
/// The first participant of the user study.
pub const STUDY: u64 = 70_000;
/// The first participant of a crowd.
pub const CROWD: u64 = 1_000_000;
/// The first person of the large-scale experiment's queries.
pub const LARGE_GWR_QUERIES: u64 = 1_000_000;
