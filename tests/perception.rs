//! The synthetic perception source and the readout.

use affcore_components::perception::{
    ACTIVATION_SCALE, FEATURE_DIM, FeatureSpace, Person, Readout, labelled_features, unit,
};
use affcore_components::stats::ccc;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

#[test]
fn least_squares_recovers_a_linear_readout_exactly() {
    let dim = 6;
    let truth = Readout {
        weights: (0..2 * dim).map(|i| (i as f64 * 0.37).sin()).collect(),
        bias: [0.25, -0.5],
    };
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let features: Vec<f64> = (0..200 * dim).map(|_| unit(&mut rng) - 0.5).collect();
    let labels: Vec<[f64; 2]> = features.chunks_exact(dim).map(|f| truth.apply(f)).collect();
    let fitted = Readout::fit(&features, dim, &labels, 0.0).expect("fits");
    for (a, b) in fitted.weights.iter().zip(&truth.weights) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    assert!((fitted.bias[0] - 0.25).abs() < 1e-9 && (fitted.bias[1] + 0.5).abs() < 1e-9);
    assert!(Readout::fit(&features, dim, &labels[1..], 0.0).is_err());
}

#[test]
fn the_feature_space_is_seeded_bounded_and_personal() {
    let space = FeatureSpace::new(9);
    assert_eq!(space, FeatureSpace::new(9));
    assert_ne!(space, FeatureSpace::new(10));
    let (alice, bob) = (Person::sample(1), Person::sample(2));
    let render = |person: &Person, av| {
        let mut out = vec![0.0; FEATURE_DIM];
        space.render(av, person, &mut ChaCha8Rng::seed_from_u64(5), &mut out);
        out
    };
    let a = render(&alice, [0.5, -0.2]);
    assert_eq!(
        a,
        render(&alice, [0.5, -0.2]),
        "same person, affect and noise stream"
    );
    assert!(a.iter().all(|v| v.abs() < 1.5 * ACTIVATION_SCALE));
    let distance = |x: &[f64], y: &[f64]| {
        x.iter()
            .zip(y)
            .map(|(p, q)| (p - q) * (p - q))
            .sum::<f64>()
            .sqrt()
    };
    let other_person = distance(&a, &render(&bob, [0.5, -0.2]));
    let other_affect = distance(&a, &render(&alice, [-0.5, 0.6]));
    assert!(
        other_person > 0.5 && other_affect > 0.5,
        "{other_person} {other_affect}"
    );
}

#[test]
fn a_fitted_readout_generalises_to_new_people() {
    let space = FeatureSpace::new(2020);
    let (train_x, train_y) = labelled_features(&space, 0, 24, 6000, 1);
    let (test_x, test_y) = labelled_features(&space, 100, 8, 2000, 2);
    let readout = Readout::fit(&train_x, FEATURE_DIM, &train_y, 1e-3).expect("fits");
    let [arousal, valence] = readout.concordance(&test_x, &test_y).expect("ccc");
    eprintln!("held-out CCC: arousal {arousal:.3}, valence {valence:.3}");
    assert!(
        arousal > 0.8 && valence > 0.8,
        "arousal {arousal}, valence {valence}"
    );
    assert!(
        arousal < 0.999 && valence < 0.999,
        "the space must not be linear"
    );
}

#[test]
fn ccc_matches_its_definition() {
    // numpy: x, y below; 2*cov/(var_x+var_y+(mx-my)^2) with population moments.
    let x = [1.0, 2.0, 3.0, 4.0, 5.0];
    let y = [1.2, 1.9, 3.3, 3.7, 5.4];
    let want = 0.9812409812409811;
    assert!((ccc(&x, &y).expect("ccc") - want).abs() < 1e-12);
    assert_eq!(ccc(&x, &x), Ok(1.0));
    let negated: Vec<f64> = x.iter().map(|v| -v + 6.0).collect();
    assert!((ccc(&x, &negated).expect("ccc") + 1.0).abs() < 1e-12);
    let shifted: Vec<f64> = x.iter().map(|v| v + 1.0).collect();
    // var 2 each, squared bias 1: 2 * 2 / (2 + 2 + 1); correlation alone would say 1.
    assert!(
        (ccc(&x, &shifted).expect("ccc") - 0.8).abs() < 1e-12,
        "bias is penalised"
    );
    assert!(ccc(&x, &y[..4]).is_err());
}

#[test]
fn clips_follow_their_arousal_band_and_envelope() {
    use affcore_components::clips::{ArousalBand, generate_clips};
    for (band, lo, hi) in [
        (ArousalBand::High, 0.4, 1.0),
        (ArousalBand::Low, -1.0, -0.2),
        (ArousalBand::Any, -1.0, 1.0),
    ] {
        let clips = generate_clips(30, band, 16, 7, 3);
        assert_eq!(clips, generate_clips(30, band, 16, 7, 3), "seeded");
        assert_eq!(clips.len(), 30);
        assert_eq!(clips[4].person, 11);
        for clip in &clips {
            assert!(
                (lo..=hi).contains(&clip.target[0]),
                "{band:?} {:?}",
                clip.target
            );
            assert_eq!(clip.chunks.len(), 16);
            assert!(clip.chunks.iter().flatten().all(|v| v.abs() <= 1.0));
            // Onset near neutral, apex near the target.
            let (first, apex) = (clip.chunks[0], clip.chunks[8]);
            assert!(first[0].abs() < 0.3, "{first:?}");
            assert!(
                (apex[0] - clip.target[0]).abs() < 0.25,
                "{apex:?} vs {:?}",
                clip.target
            );
        }
    }
}

#[test]
fn perceiving_a_clip_reads_the_winners_labels() {
    use affcore_components::clips::{ArousalBand, generate_clips};
    use affcore_components::gwr::{GwrParams, Network};
    use affcore_components::perception::perceive_clip;
    // A two-neuron map labelled (+0.5, 0) and (-0.5, 0).
    let space = std::sync::Arc::new(FeatureSpace::new(1));
    let (features, _) = labelled_features(&space, 0, 2, 2, 9);
    let mut net = Network::<f64>::from_seeds(
        GwrParams::reference(),
        2,
        &features[..FEATURE_DIM],
        &features[FEATURE_DIM..],
    )
    .expect("seeds");
    net.set_label(0, &[0.5, 0.0]);
    net.set_label(1, &[-0.5, 0.0]);
    let clip = &generate_clips(1, ArousalBand::High, 5, 0, 4)[0];
    let perceived = perceive_clip(&space, clip, &net, 2, 8);
    assert_eq!(perceived.len(), 10, "two winners for each of five chunks");
    for pair in perceived.chunks_exact(2) {
        assert_ne!(pair[0], pair[1], "the two winners are different neurons");
        assert!(pair.iter().all(|l| *l == [0.5, 0.0] || *l == [-0.5, 0.0]));
    }
    assert_eq!(perceived, perceive_clip(&space, clip, &net, 2, 8), "seeded");
}
