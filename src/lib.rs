//! affcore: an ECS engine that gives social robots an affect-driven
//! personality, after Churamani, Barros, Gunes and Wermter, "Affect-Driven
//! Modelling of Robot Personality for Collaborative Human-Robot
//! Interactions".
//!
//! This crate assembles the engine: scenario loading, the World and its
//! schedules, the CLI's commands, file formats and reports. The math lives in
//! `affcore-components` and the systems in `affcore-systems`; dependencies
//! point one way (components <- systems <- this crate).

pub mod backends;
pub mod defaults;
pub mod engine;
pub mod error;
pub mod experiments;
pub mod io;
pub mod learning;
pub mod resources;
pub mod stop;

pub use affcore_components as components;
pub use affcore_gwr as gwr;
pub use affcore_systems as systems;
