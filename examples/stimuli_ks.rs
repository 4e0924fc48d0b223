//! Whether the vectorised renderer of the synthetic stimuli draws the same
//! features as the renderer it replaced (`FeatureSpace::render`: ziggurat
//! noise, the vectorised tanh; `FeatureSpace::render_libm`: Box-Muller
//! noise, libm's tanh). Two-sample Kolmogorov-Smirnov tests, each renderer
//! on its own streams:
//!
//! - each of the 200 dimensions of N features (arousal-valence uniform on
//!   [-1, 1]^2, the person drawn from 64);
//! - the respondents' reactions as the robot perceives them: N / 10 chunks
//!   of reactions to offers (`Participant::react`, a new respondent each),
//!   rendered by each renderer and perceived by one Perception-GWR trained
//!   on the new renderer's features; the winners' arousal and valence;
//! - the noise samplers alone (200 N draws of each).
//!
//! The p-values are Bonferroni-corrected for the 203 tests; the exit status
//! is 1 if any corrected p is below 0.01.
//!
//! ```text
//! cargo run --release --example stimuli_ks -- 1000000
//! ```

use std::time::Instant;

use affcore_components::perception::{
    FEATURE_DIM, FeatureSpace, Percept, PerceptionModel, Person, normal, standard_normal, unit,
};
use affcore_components::respondents::{AcceptanceModel, Participant};
use affcore_components::stats::ks_two_sample;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

/// The corrected p below which a dimension counts as moved.
const ALPHA: f64 = 0.01;
const PEOPLE: u64 = 64;

type Render = fn(&FeatureSpace, [f64; 2], &Person, &mut ChaCha8Rng, &mut [f64]);

/// `n` features by `render`, dimension by dimension, and the seconds taken.
fn features(
    space: &FeatureSpace,
    people: &[Person],
    render: Render,
    n: usize,
    seed: u64,
) -> (Vec<Vec<f64>>, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut columns: Vec<Vec<f64>> = (0..FEATURE_DIM).map(|_| Vec::with_capacity(n)).collect();
    let mut out = [0.0; FEATURE_DIM];
    let start = Instant::now();
    for _ in 0..n {
        // The person drawn too, so that each sample is independent draws
        // of the same mixture (people taken in turn would make the two
        // samples alike by design, and the test conservative).
        let person = &people[(unit(&mut rng) * people.len() as f64) as usize % people.len()];
        let av = [2.0 * unit(&mut rng) - 1.0, 2.0 * unit(&mut rng) - 1.0];
        render(space, av, person, &mut rng, &mut out);
        for (column, &v) in columns.iter_mut().zip(&out) {
            column.push(v);
        }
    }
    (columns, start.elapsed().as_secs_f64())
}

/// The two winners' (arousal, valence) of `n` chunks of respondents'
/// reactions (a new respondent of a random acceptance model and person
/// each, reacting for 4 chunks to an offer of a share drawn from [0, 1)),
/// rendered by `render`.
fn perceived_reactions(
    space: &FeatureSpace,
    people: &[Person],
    model: &PerceptionModel<f32>,
    render: Render,
    n: usize,
    seed: u64,
) -> [Vec<f64>; 2] {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut perceived = [Vec::with_capacity(2 * n), Vec::with_capacity(2 * n)];
    let mut out = [0.0; FEATURE_DIM];
    let mut percept = Percept::default();
    let mut chunks = 0;
    while chunks < n {
        let person = &people[(unit(&mut rng) * people.len() as f64) as usize % people.len()];
        let model_of = AcceptanceModel::fehr_schmidt_population(&mut rng);
        let mut respondent = Participant::new(model_of, rng.next_u64());
        for av in respondent.react(unit(&mut rng), 4) {
            render(space, av, person, &mut rng, &mut out);
            let query: Vec<f32> = out.iter().map(|&v| v as f32).collect();
            model.perceive(&query, 2, &mut percept);
            for w in &percept.affect {
                perceived[0].push(w[0]);
                perceived[1].push(w[1]);
            }
            chunks += 1;
        }
    }
    perceived
}

fn main() {
    let n: usize = match std::env::args().nth(1).map(|a| a.parse()) {
        None => 1_000_000,
        Some(Ok(n)) if n >= 100 => n,
        Some(_) => {
            eprintln!("usage: stimuli_ks [FEATURES PER DIMENSION, at least 100; default 1000000]");
            std::process::exit(2);
        }
    };
    let space = FeatureSpace::new(2020);
    let people: Vec<Person> = (0..PEOPLE).map(Person::sample).collect();
    let (fast, fast_s) = features(&space, &people, FeatureSpace::render, n, 1);
    let (libm, libm_s) = features(&space, &people, FeatureSpace::render_libm, n, 2);
    println!(
        "{n} features per dimension: render {:.2} us a feature, render_libm {:.2} us",
        fast_s / n as f64 * 1e6,
        libm_s / n as f64 * 1e6
    );
    let tests = FEATURE_DIM + 3;
    let mut worst = (f64::INFINITY, 0.0, String::new());
    let mut moved = Vec::new();
    let mut record = |what: String, x: &[f64], y: &[f64]| {
        let ks = ks_two_sample(x, y).expect("finite features");
        let corrected = (ks.p_value * tests as f64).min(1.0);
        if ks.p_value < worst.0 {
            worst = (ks.p_value, ks.statistic, what.clone());
        }
        if !what.starts_with("dimension") {
            println!(
                "{what}: D = {:.5}, p = {:.4}, corrected {corrected:.4}",
                ks.statistic, ks.p_value
            );
        }
        if corrected < ALPHA {
            moved.push(format!(
                "{what}: D = {:.5}, corrected p = {corrected:.3e}",
                ks.statistic
            ));
        }
    };
    for (k, (x, y)) in fast.iter().zip(&libm).enumerate() {
        record(format!("dimension {k}"), x, y);
    }
    drop((fast, libm));
    // The respondents' reactions as the robot perceives them: one
    // Perception-GWR, trained and labelled on the vectorised renderer's
    // features, perceives reactions to offers rendered by each renderer;
    // the winners' arousal and valence are compared. Each reaction is a
    // fresh respondent's to an offer drawn uniformly, as `react` renders
    // it (unchanged code: only its rendering into features differs).
    // The default scenario's Perception-GWR on fewer features: 6,000 of
    // 24 people, 3 epochs, and its readout.
    let model = affcore::engine::training::synthetic_perception(&space, 24, 6_000, 3)
        .expect("trains and fits");
    let reactions = (n / 10).max(100);
    let (fast_av, libm_av) = (
        perceived_reactions(&space, &people, &model, FeatureSpace::render, reactions, 4),
        perceived_reactions(
            &space,
            &people,
            &model,
            FeatureSpace::render_libm,
            reactions,
            5,
        ),
    );
    for (d, name) in ["arousal", "valence"].iter().enumerate() {
        record(
            format!(
                "the perceived reactions' {name} ({} winners of {reactions} chunks)",
                fast_av[d].len()
            ),
            &fast_av[d],
            &libm_av[d],
        );
    }
    // The samplers alone: the ziggurat against Box-Muller.
    let draws = n * FEATURE_DIM;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let ziggurat: Vec<f64> = (0..draws).map(|_| standard_normal(&mut rng)).collect();
    let box_muller: Vec<f64> = (0..draws).map(|_| normal(&mut rng)).collect();
    record(format!("the noise ({draws} draws)"), &ziggurat, &box_muller);
    println!(
        "{tests} two-sample Kolmogorov-Smirnov tests: smallest p {:.4} ({}, D = {:.5}), \
         {:.4} Bonferroni-corrected; {} below {ALPHA} corrected",
        worst.0,
        worst.2,
        worst.1,
        (worst.0 * tests as f64).min(1.0),
        moved.len()
    );
    for line in &moved {
        println!("  moved: {line}");
    }
    if !moved.is_empty() {
        std::process::exit(1);
    }
}
