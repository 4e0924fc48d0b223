//! The engine: scenario files, the World and its schedules, training
//! networks in it, and the runner that plays a scenario's experiments.
//!
//! - [`scenario`]: the TOML file, checked and planned before anything runs.
//! - [`world`]: the session World (users, robots, sessions, offers, neurons
//!   as entities) and its `SessionSchedule`.
//! - [`training`]: batch training of networks in a World.
//! - [`networks`]: a scenario's networks trained, their readouts, lookups
//!   and figures.
//! - [`experiment`]: what an experiment is to the engine, and the registry
//!   of those a run knows.
//! - [`runner`]: `affcore run`: trains the networks, runs every registered
//!   experiment, writes `summary.json` and `report.md`.
//! - [`sensitivity`]: a scenario's `[[variant]]` readings, run beside it.
//! - [`shard`]: the part of a crowd a run plays.
//! - [`sessions`]: negotiation sessions in the World that train and play
//!   the DDPG policy.
//! - [`persons`]: the simulated people's id ranges, one per use.
//! - [`threads`], [`progress`]: thread pools and progress bars (the
//!   memory estimates are [`crate::resources`]).

pub mod experiment;
pub mod networks;
pub mod persons;
pub mod progress;
pub mod runner;
pub mod scenario;
pub mod sensitivity;
pub mod sessions;
pub mod shard;
pub mod threads;
pub mod training;
pub mod world;
