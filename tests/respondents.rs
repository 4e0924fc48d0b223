//! Simulated participants against the human reference numbers.

use affcore_components::negotiation::paper_acceptance;
use affcore_components::perception::unit;
use affcore_components::respondents::{AcceptanceModel, Participant, Style};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

fn rejection_rate(model: AcceptanceModel, offers: impl Iterator<Item = f64>) -> f64 {
    let (mut rejected, mut n) = (0.0, 0.0);
    for (i, s) in offers.enumerate() {
        let mut p = Participant::new(model, i as u64);
        rejected += f64::from(u8::from(!p.answer(s)));
        n += 1.0;
    }
    rejected / n
}

#[test]
fn the_acceptance_models_match_their_definitions_and_calibration() {
    let paper = Participant::new(AcceptanceModel::Paper, 1);
    for s in [0.0, 0.39, 0.4, 0.45, 0.5, 0.6, 0.7, 0.9] {
        assert_eq!(paper.acceptance(s), paper_acceptance(s));
    }
    // Logistic: about half of 10-20 % offers rejected ...
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let low: Vec<f64> = (0..4000).map(|_| 0.1 + 0.1 * unit(&mut rng)).collect();
    let r = rejection_rate(AcceptanceModel::LOGISTIC, low.into_iter());
    assert!((0.4..0.65).contains(&r), "low offers rejected {r}");
    // ... and about 15 % of a typical offer mix (mean 40 %).
    let typical: Vec<f64> = (0..4000)
        .map(|_| (0.4 + 0.1 * affcore_components::perception::normal(&mut rng)).clamp(0.0, 1.0))
        .collect();
    let r = rejection_rate(AcceptanceModel::LOGISTIC, typical.into_iter());
    assert!((0.02..0.25).contains(&r), "typical offers rejected {r}");
    // Fehr-Schmidt thresholds and population.
    for (alpha, t) in [(0.0, 0.0), (0.5, 0.25), (1.0, 1.0 / 3.0), (4.0, 4.0 / 9.0)] {
        assert!((AcceptanceModel::inequity_threshold(alpha) - t).abs() < 1e-12);
    }
    let mut counts = [0usize; 4];
    for _ in 0..10_000 {
        if let AcceptanceModel::InequityAversion { alpha } =
            AcceptanceModel::fehr_schmidt_population(&mut rng)
        {
            let i = [0.0, 0.5, 1.0, 4.0]
                .iter()
                .position(|a| *a == alpha)
                .expect("one of four");
            counts[i] += 1;
        }
    }
    for (c, share) in counts.iter().zip([0.3, 0.3, 0.3, 0.1]) {
        assert!(((*c as f64 / 10_000.0) - share).abs() < 0.02, "{counts:?}");
    }
}

#[test]
fn past_offers_raise_the_bar() {
    let model = AcceptanceModel::ReferenceDependent {
        s50: 0.17,
        k: 10.0,
        margin: 0.05,
    };
    let mut p = Participant::new(model, 4);
    let before = p.acceptance(0.4);
    p.answer(0.4);
    assert!(
        p.acceptance(0.4) < before,
        "having seen 40, 40 is less acceptable"
    );
    let mut h = Participant::new(
        AcceptanceModel::HoldOut {
            target: 0.5,
            greed: 1.0,
        },
        5,
    );
    assert!(!h.answer(0.3));
    assert!(!h.answer(0.45));
    // The robot gave in by 15 points: the hold-out now wants 65.
    assert_eq!(h.acceptance(0.6), 0.0);
    assert_eq!(h.acceptance(0.65), 1.0);
}

#[test]
fn reactions_follow_the_offer_the_history_and_the_style() {
    let mean = |t: &[[f64; 2]], d: usize| t.iter().map(|v| v[d]).sum::<f64>() / t.len() as f64;
    let mut a = Participant::new(AcceptanceModel::Paper, 7);
    let mut b = a.clone();
    a.answer(0.1);
    b.answer(0.45);
    let (low, fair) = (a.react(0.1, 6), b.react(0.45, 6));
    assert!(low.iter().flatten().all(|v| (-1.0..=1.0).contains(v)));
    assert!(
        mean(&low, 1) < mean(&fair, 1),
        "a lower offer displeases more"
    );
    // Repeated unfair offers make the person angrier.
    let mut c = Participant::new(AcceptanceModel::Paper, 8);
    c.answer(0.1);
    let first = mean(&c.react(0.1, 6), 0);
    for _ in 0..5 {
        c.answer(0.1);
    }
    assert!(mean(&c.react(0.1, 6), 0) > first + 0.1);
    // Commanding people are more aroused than fawning ones.
    let mut styles = [0.0, 0.0];
    for seed in 0..200 {
        let mut p = Participant::new(AcceptanceModel::Paper, seed);
        p.answer(0.2);
        let i = usize::from(p.style == Style::Fawning);
        styles[i] += mean(&p.react(0.2, 4), 0);
    }
    assert!(styles[0] > styles[1], "{styles:?}");
    // Seeded.
    let mut x = Participant::new(AcceptanceModel::LOGISTIC, 9);
    let mut y = Participant::new(AcceptanceModel::LOGISTIC, 9);
    assert_eq!(x.answer(0.2), y.answer(0.2));
    assert_eq!(x.react(0.2, 5), y.react(0.2, 5));
}

#[test]
fn the_affect_coupled_population_matches_its_calibration() {
    let model = AcceptanceModel::AFFECT_COUPLED;
    assert_eq!(model.validate(), Ok(()));
    // Offers of 10-20 % rejected about half of the time (Camerer 2003) ...
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let low: Vec<f64> = (0..8000).map(|_| 0.1 + 0.1 * unit(&mut rng)).collect();
    let r = rejection_rate(model, low.into_iter());
    assert!((0.45..0.57).contains(&r), "low offers rejected {r}");
    // ... and about 16 % of offers around a mean of 40 % (Oosterbeek et al.
    // 2004).
    let typical: Vec<f64> = (0..8000)
        .map(|_| (0.4 + 0.1 * affcore_components::perception::normal(&mut rng)).clamp(0.0, 1.0))
        .collect();
    let r = rejection_rate(model, typical.into_iter());
    assert!((0.12..0.19).contains(&r), "typical offers rejected {r}");
    // The minimum acceptable shares spread across people as drawn.
    let shares: Vec<f64> = (0..4000)
        .map(|i| Participant::new(model, i).wanted)
        .collect();
    assert!(shares.iter().all(|m| (0.0..=0.95).contains(m)));
    let mean = shares.iter().sum::<f64>() / shares.len() as f64;
    assert!((0.17..0.22).contains(&mean), "mean minimum share {mean}");
    let bad = AcceptanceModel::AffectCoupled {
        mas: 0.15,
        spread: 0.2,
        k: 20.0,
        anger: 1.5,
    };
    assert!(
        bad.validate()
            .is_err_and(|e| e.contains("anger") && e.contains("1.5"))
    );
}

#[test]
fn an_affect_coupled_persons_feeling_predicts_its_answer() {
    let mean = |t: &[[f64; 2]], d: usize| t.iter().map(|v| v[d]).sum::<f64>() / t.len() as f64;
    // Anger raises the bar: after unfair offers the same offer is less
    // acceptable, and the person is more aroused.
    let mut p = Participant::new(AcceptanceModel::AFFECT_COUPLED, 3);
    p.wanted = 0.4;
    let calm = p.acceptance(0.35);
    assert!(!p.answer(0.0), "nobody who wants 40 % takes nothing");
    let first = mean(&p.react(0.1, 6), 0);
    for _ in 0..6 {
        p.answer(0.0);
    }
    assert!(p.anger() > 0.8, "{}", p.anger());
    assert!(p.acceptance(0.35) < calm, "angry, 35 % is less acceptable");
    assert!(mean(&p.react(0.1, 6), 0) > first + 0.1);
    // Across people, the same offer displeases those who go on to reject it
    // more than those who would accept it: valence at a rejection
    // separates them. For the paper's rule it does not (the negative
    // control): what they want is drawn apart from how they decide.
    let separation = |model: AcceptanceModel| {
        let (mut yes, mut no) = (Vec::new(), Vec::new());
        for seed in 0..3000 {
            let mut q = Participant::new(model, seed);
            q.answer(0.1);
            let valence = mean(&q.react(0.1, 4), 1);
            let mut twin = q.clone();
            if twin.answer(0.4) {
                yes.push(valence)
            } else {
                no.push(valence)
            }
        }
        let m = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        (m(&yes) - m(&no), yes.len(), no.len())
    };
    let (coupled, yes, no) = separation(AcceptanceModel::AFFECT_COUPLED);
    assert!(yes > 100 && no > 100, "{yes} accepted, {no} rejected");
    assert!(
        coupled > 0.1,
        "coupled: valence of later acceptors higher by {coupled}"
    );
    let (paper, ..) = separation(AcceptanceModel::Paper);
    assert!(paper.abs() < 0.05, "paper's rule: {paper}");
}
