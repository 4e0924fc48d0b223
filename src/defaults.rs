//! Field defaults for the scenario's sections. Each setting's default is
//! one named constant beside its field (`StudySpec::PATIENT_HIGH_AROUSAL`,
//! `SessionTiming::WATCH`), and serde's `default = "..."`, which names a
//! function, reads it through these:
//!
//! ```
//! use serde::Deserialize;
//!
//! #[derive(Deserialize)]
//! struct Section {
//!     #[serde(default = "affcore::defaults::count::<{ Section::CLIPS }>")]
//!     clips: usize,
//! }
//! impl Section {
//!     const CLIPS: usize = 40;
//! }
//! let s: Section = toml::from_str("").unwrap();
//! assert_eq!(s.clips, Section::CLIPS);
//! ```
//!
//! A section whose every field has a default takes its `Default` instead
//! (`#[serde(default)]` on the struct).

/// The count `N`.
pub const fn count<const N: usize>() -> usize {
    N
}

/// The number `N`.
pub const fn number<const N: u64>() -> u64 {
    N
}

/// The switch `B`.
pub const fn switch<const B: bool>() -> bool {
    B
}
