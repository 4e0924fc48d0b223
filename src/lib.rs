//! affcore: an ECS engine that gives social robots an affect-driven
//! personality, after Churamani, Barros, Gunes and Wermter, "Affect-Driven
//! Modelling of Robot Personality for Collaborative Human-Robot
//! Interactions".
//!
//! This crate assembles the engine: scenario loading, the World and its
//! schedules, the CLI's commands, file formats and reports. The math lives in
//! `affcore-components` and the systems in `affcore-systems`; dependencies
//! point one way (components <- systems <- this crate).

pub mod bmu;
pub mod bmu_bench;
pub mod crowd;
pub mod csv;
#[cfg(feature = "wgpu")]
pub mod gpu;
pub mod large_gwr;
pub mod mccnn;
pub mod media;
pub mod mood_experiment;
pub mod negotiation;
pub mod netfile;
pub mod nico;
pub mod output;
pub mod plots;
pub mod progress;
pub mod recording;
pub mod resources;
pub mod runner;
pub mod scenario;
pub mod sensitivity;
pub mod study;
pub mod tensor_file;
pub mod threads;
pub mod training;
pub mod world;

pub use affcore_components as components;
pub use affcore_systems as systems;
