//! The paper's affective pipeline for one participant, without a World:
//! a Perception-GWR trained on synthetic 200-d features and labelled by a
//! fitted readout, the patient and excitatory cores, and a high-arousal
//! clip of a new person perceived chunk by chunk into the participant's
//! affective memory and the robot's mood.
//!
//! ```text
//! cargo run --release -p affcore-components --example affect_pipeline
//! ```

use std::sync::Arc;

use affcore_components::affect::{AffectConfig, AffectPipeline};
use affcore_components::affective_core::{
    AffectiveCore, AffectiveCores, Plasticity, TimePerception,
};
use affcore_components::clips::{ArousalBand, generate_clips};
use affcore_components::decay::{INITIAL_STATE, decay_trajectory};
use affcore_components::perception::{
    FEATURE_DIM, FeatureSpace, PerceptionModel, Readout, SyntheticSource, labelled_features,
};
use affcore_gwr::{Network, PaperModel, Samples, TrainConfig};

type Failure = Box<dyn std::error::Error>;

/// A network of the paper's `model` trained on `values` (`dim` a row).
fn trained(
    model: PaperModel,
    dim: usize,
    values: Vec<f64>,
    epochs: usize,
) -> Result<Network<f32>, Failure> {
    let data = Samples::new(dim, values)?.convert::<f32>();
    let config = TrainConfig {
        epochs,
        ..TrainConfig::default()
    };
    Ok(affcore_gwr::train(model.params(), 0, &data, &config, |_| {})?.0)
}

fn main() -> Result<(), Failure> {
    // Perception: 3,000 features of 8 people, labelled by a readout fitted
    // on 8 other people (the MCCNN's output layer in the paper).
    let space = Arc::new(FeatureSpace::new(7));
    let (features, _) = labelled_features(&space, 0, 8, 3000, 1);
    let mut perception = trained(PaperModel::PerceptionGwr, FEATURE_DIM, features, 3)?;
    let (fx, fy) = labelled_features(&space, 8, 8, 3000, 2);
    let readout = Readout::fit(&fx, FEATURE_DIM, &fy, 1e-3)?;
    readout.label(&mut perception);
    println!("Perception-GWR: {} neurons", perception.len());
    let model = Arc::new(PerceptionModel {
        network: perception,
        readout,
    });

    // The cores: patient time perception on the decay of (0.5, 0.5) with
    // tau = 0.01, excitatory social conditioning on high-arousal clips.
    let patient = trained(
        PaperModel::TimePerception,
        2,
        decay_trajectory(&INITIAL_STATE, 0.01, 100),
        10,
    )?;
    let high: Vec<f64> = generate_clips(20, ArousalBand::High, 16, 1000, 3)
        .iter()
        .flat_map(|c| c.chunks.iter().flatten().copied().collect::<Vec<_>>())
        .collect();
    let excitatory = trained(PaperModel::SocialConditioning, 2, high, 10)?;
    let cores = AffectiveCores {
        time_perception: Some((
            TimePerception::Patient,
            AffectiveCore::new(patient, Plasticity::Frozen),
        )),
        social_conditioning: Some(AffectiveCore::new(excitatory, Plasticity::Frozen)),
    };

    // A new person's high-arousal clip, perceived chunk by chunk.
    let mut pipeline = AffectPipeline::new(model, cores, AffectConfig::default())?;
    let clip = &generate_clips(1, ArousalBand::High, 16, 900, 4)[0];
    let mut source = SyntheticSource::new(space, clip.person, 5, 0.0);
    source.express(&clip.chunks);
    println!("chunk  shown (A, V)     memory (A, V)    mood (A, V)");
    let mut chunk = 0;
    while let Some(outcome) = pipeline.chunk(&mut source)? {
        let pair = |v: Option<[f64; 2]>| {
            v.map_or_else(
                || "      -       ".to_owned(),
                |[a, v]| format!("({a:+.3}, {v:+.3})"),
            )
        };
        println!(
            "{chunk:>5}  {}  {}  {}",
            pair(clip.chunks.get(chunk).copied()),
            pair(outcome.memory),
            pair(outcome.mood)
        );
        chunk += 1;
    }
    let memory = pipeline.memory().map_or(0, |m| m.len());
    let mood = pipeline.mood().map_or(0, |m| m.len());
    println!("{chunk} chunks: affective memory of {memory} neurons, mood of {mood}");
    Ok(())
}
