//! The engine: scenario files, the World and its schedules, training
//! networks in it, and the runner that plays a scenario's experiments.
//!
//! - [`scenario`]: the TOML file, checked and planned before anything runs.
//! - [`world`]: the session World (users, robots, sessions, offers, neurons
//!   as entities) and its `SessionSchedule`.
//! - [`training`]: batch training of networks in a World.
//! - [`networks`]: a scenario's networks trained, their readouts, lookups
//!   and figures.
//! - [`runner`]: `affcore run`: trains the networks, runs every registered
//!   experiment, writes `summary.json` and `report.md`.
//! - [`persons`]: the simulated people's id ranges, one per use.
//! - [`resources`], [`threads`], [`progress`]: the machine: memory
//!   estimates, thread pools, progress bars.

pub mod networks;
pub mod persons;
pub mod progress;
pub mod resources;
pub mod runner;
pub mod scenario;
pub mod threads;
pub mod training;
pub mod world;
