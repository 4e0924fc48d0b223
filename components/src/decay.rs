//! The time-perception decay y = exp(-tau t) applied to an initial affective
//! state: the input that a time-perception core learns.

/// The paper's patient time perception, tau = 0.01.
pub const PATIENT_TAU: f64 = 0.01;
/// The paper's impatient time perception, tau = 0.08.
pub const IMPATIENT_TAU: f64 = 0.08;
/// The robot's initial (arousal, valence), (0.5, 0.5).
pub const INITIAL_STATE: [f64; 2] = [0.5, 0.5];

/// `initial * exp(-tau t)` for t = 0..steps, row-major (`steps` rows of
/// `initial.len()` values).
pub fn decay_trajectory(initial: &[f64], tau: f64, steps: usize) -> Vec<f64> {
    (0..steps)
        .flat_map(|t| {
            let y = (-tau * t as f64).exp();
            initial.iter().map(move |v| v * y)
        })
        .collect()
}
