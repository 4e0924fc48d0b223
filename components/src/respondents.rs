//! Simulated Ultimatum-Game participants: how they answer offers and how
//! they react to a rejected one, calibrated to what real people do
//! (the project's respondent specification) with the paper's own rule as
//! one option. Every participant draws from its own seeded stream.
//!
//! Acceptance models, for the participant's share s:
//! - **paper**: 1 if s >= 0.7; s in [0.5, 0.7); 0.1 in [0.4, 0.5); else 0.
//! - **logistic**: 1 / (1 + exp(-k (s - s50))), by default s50 = 0.17 and
//!   k = 10 (about half of 10-20 % offers rejected).
//! - **inequity aversion** (Fehr and Schmidt 1999): accept iff
//!   s >= alpha / (1 + 2 alpha); the population draws alpha = 0, 0.5, 1, 4
//!   with shares 30, 30, 30, 10 %.
//! - **reference-dependent**: logistic, but the best offer seen so far
//!   raises the bar: the midpoint is max(s50, best + `margin`), so a
//!   participant who saw 40 expects more than 40.
//! - **hold-out**: rejects until the offer reaches a personal target, and
//!   raises the target by `greed` times every raise it sees (people who
//!   exhaust the 20 rounds when the robot keeps giving in).
//! - **affect-coupled**: the feeling and the decision share a cause. Each
//!   person has a minimum acceptable share m (drawn from N(`mas`,
//!   `spread`) clipped to [0, 0.95]) and an anger that builds with every
//!   unfair offer rejected (offers below m); the offer is accepted with
//!   probability 1 / (1 + exp(-k (s - m - `anger` A))), and the reaction's
//!   valence and arousal follow the same gap m - s and the same anger A.
//!   The other models draw m apart from their decision, so their affect says
//!   nothing about what they will accept (the paper's reading, kept as the
//!   negative control).
//!
//! The affective reaction to a rejected offer (an arousal-valence trajectory
//! over the chunks the robot watches): valence falls as the offer falls
//! below what the person wants, arousal rises with repeated unfair offers
//! (anger), scaled by the person's expressiveness, with noise; a
//! **commanding** person argues (higher arousal, sharper displeasure), a
//! **fawning** one smiles and requests (calmer, valence held up).

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::negotiation::paper_acceptance;
use crate::perception::{normal, unit};

/// How a participant decides.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "model", deny_unknown_fields)]
pub enum AcceptanceModel {
    /// The paper's pre-training rule.
    Paper,
    /// Logistic in the share.
    Logistic {
        /// The share accepted half of the time.
        s50: f64,
        /// Steepness.
        k: f64,
    },
    /// Fehr-Schmidt inequity aversion.
    InequityAversion {
        /// Aversion to disadvantageous inequality.
        alpha: f64,
    },
    /// Logistic with the best offer seen so far as a reference.
    ReferenceDependent {
        /// The share accepted half of the time before any offer.
        s50: f64,
        /// Steepness.
        k: f64,
        /// How much more than the best offer seen is expected.
        margin: f64,
    },
    /// Inequity aversion with alpha drawn, per participant, from Fehr and
    /// Schmidt's illustrative population (resolved when the participant is
    /// created).
    FehrSchmidtPopulation,
    /// Holds out for a target that grows as the robot gives in.
    HoldOut {
        /// The share first asked for.
        target: f64,
        /// How much of each raise seen is added to the target.
        greed: f64,
    },
    /// Affect and decision from one cause: a minimum acceptable share per
    /// person and the anger that unfair offers build up.
    AffectCoupled {
        /// The population's mean minimum acceptable share.
        mas: f64,
        /// Its standard deviation across people (before clipping).
        spread: f64,
        /// Steepness of acceptance around the minimum.
        k: f64,
        /// How far full anger raises the bar (a share).
        anger: f64,
    },
}

impl AcceptanceModel {
    /// The specification's logistic calibration (s50 0.17, k 10).
    pub const LOGISTIC: AcceptanceModel = AcceptanceModel::Logistic { s50: 0.17, k: 10.0 };

    /// The affect-coupled population calibrated to one-shot Ultimatum Game
    /// data: offers of 10-20 % rejected about half of the time (Camerer
    /// 2003) and about 16 % of offers around a mean of 40 % (Oosterbeek,
    /// Sloof and van de Kuilen 2004), with m ~ N(0.15, 0.2) clipped and
    /// k = 20; full anger raises the bar by 10 points (anger predicts
    /// rejection: Pillutla and Murnighan 1996). A calibration to those two
    /// figures, not a published fit of minimum acceptable shares.
    pub const AFFECT_COUPLED: AcceptanceModel = AcceptanceModel::AffectCoupled {
        mas: 0.15,
        spread: 0.2,
        k: 20.0,
        anger: 0.1,
    };

    /// The Fehr-Schmidt threshold share for aversion `alpha`.
    pub fn inequity_threshold(alpha: f64) -> f64 {
        alpha / (1.0 + 2.0 * alpha)
    }

    /// A short name for tables (`paper`, `logistic`, `inequity-aversion`,
    /// `reference-dependent`, `hold-out`, `affect-coupled`).
    pub fn name(&self) -> &'static str {
        match self {
            AcceptanceModel::Paper => "paper",
            AcceptanceModel::Logistic { .. } => "logistic",
            AcceptanceModel::InequityAversion { .. } | AcceptanceModel::FehrSchmidtPopulation => {
                "inequity-aversion"
            }
            AcceptanceModel::ReferenceDependent { .. } => "reference-dependent",
            AcceptanceModel::HoldOut { .. } => "hold-out",
            AcceptanceModel::AffectCoupled { .. } => "affect-coupled",
        }
    }

    /// Checks the parameters; the error names the field and the value.
    pub fn validate(&self) -> Result<(), String> {
        let unit = |name: &str, v: f64| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err(format!("field `{name}` = {v}: must lie in [0, 1]"))
            }
        };
        let positive = |name: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(format!("field `{name}` = {v}: must be positive"))
            }
        };
        match *self {
            AcceptanceModel::Paper | AcceptanceModel::FehrSchmidtPopulation => Ok(()),
            AcceptanceModel::Logistic { s50, k } => {
                unit("s50", s50)?;
                positive("k", k)
            }
            AcceptanceModel::InequityAversion { alpha } => {
                if alpha >= 0.0 && alpha.is_finite() {
                    Ok(())
                } else {
                    Err(format!("field `alpha` = {alpha}: must be at least 0"))
                }
            }
            AcceptanceModel::ReferenceDependent { s50, k, margin } => {
                unit("s50", s50)?;
                positive("k", k)?;
                unit("margin", margin)
            }
            AcceptanceModel::HoldOut { target, greed } => {
                unit("target", target)?;
                unit("greed", greed)
            }
            AcceptanceModel::AffectCoupled {
                mas,
                spread,
                k,
                anger,
            } => {
                unit("mas", mas)?;
                unit("spread", spread)?;
                positive("k", k)?;
                unit("anger", anger)
            }
        }
    }

    /// Draws alpha from Fehr and Schmidt's illustrative population.
    pub fn fehr_schmidt_population(rng: &mut ChaCha8Rng) -> AcceptanceModel {
        let u = unit(rng);
        let alpha = if u < 0.3 {
            0.0
        } else if u < 0.6 {
            0.5
        } else if u < 0.9 {
            1.0
        } else {
            4.0
        };
        AcceptanceModel::InequityAversion { alpha }
    }
}

fn logistic(s: f64, s50: f64, k: f64) -> f64 {
    1.0 / (1.0 + (-k * (s - s50)).exp())
}

/// How a participant shows displeasure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Style {
    /// Argues strongly: higher arousal, sharper displeasure.
    Commanding,
    /// Smiles and requests: calmer, valence held up.
    Fawning,
}

/// One simulated participant.
#[derive(Clone, Debug)]
pub struct Participant {
    /// How it decides.
    pub model: AcceptanceModel,
    /// How it shows displeasure.
    pub style: Style,
    /// How strongly affect shows, in [0.5, 1.2].
    pub expressiveness: f64,
    /// The share it wants (where valence turns negative): for the
    /// affect-coupled model its minimum acceptable share, drawn from the
    /// model's population; for the others U[0.4, 0.5], apart from how it
    /// decides.
    pub wanted: f64,
    best_seen: Option<f64>,
    last_seen: Option<f64>,
    unfair: usize,
    rng: ChaCha8Rng,
}

impl Participant {
    /// A participant with `model`, the rest of its traits drawn from `seed`.
    pub fn new(model: AcceptanceModel, seed: u64) -> Participant {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let model = match model {
            AcceptanceModel::FehrSchmidtPopulation => {
                AcceptanceModel::fehr_schmidt_population(&mut rng)
            }
            other => other,
        };
        let style = if unit(&mut rng) < 0.5 {
            Style::Commanding
        } else {
            Style::Fawning
        };
        let expressiveness = 0.5 + 0.7 * unit(&mut rng);
        let mut wanted = 0.4 + 0.1 * unit(&mut rng);
        // Drawn after the traits every model shares, so the other models'
        // streams are what they were.
        if let AcceptanceModel::AffectCoupled { mas, spread, .. } = model {
            wanted = (mas + spread * normal(&mut rng)).clamp(0.0, 0.95);
        }
        Participant {
            model,
            style,
            expressiveness,
            wanted,
            best_seen: None,
            last_seen: None,
            unfair: 0,
            rng,
        }
    }

    /// The anger A in [0, 1) that the unfair offers rejected so far built
    /// up: 1 - exp(-0.3 n) after n of them.
    pub fn anger(&self) -> f64 {
        1.0 - (-0.3 * self.unfair as f64).exp()
    }

    /// The probability of accepting share `s` now.
    pub fn acceptance(&self, s: f64) -> f64 {
        match self.model {
            AcceptanceModel::Paper => paper_acceptance(s),
            AcceptanceModel::Logistic { s50, k } => logistic(s, s50, k),
            AcceptanceModel::InequityAversion { alpha } => {
                f64::from(u8::from(s >= AcceptanceModel::inequity_threshold(alpha)))
            }
            // Resolved in `new`; an unresolved one behaves as the
            // population's most common members (alpha = 0.5).
            AcceptanceModel::FehrSchmidtPopulation => {
                f64::from(u8::from(s >= AcceptanceModel::inequity_threshold(0.5)))
            }
            AcceptanceModel::ReferenceDependent { s50, k, margin } => {
                let bar = self.best_seen.map_or(s50, |b| s50.max(b + margin));
                logistic(s, bar, k)
            }
            AcceptanceModel::HoldOut { target, .. } => f64::from(u8::from(s >= target)),
            AcceptanceModel::AffectCoupled { k, anger, .. } => {
                logistic(s, self.wanted + anger * self.anger(), k)
            }
        }
    }

    /// Answers an offer of share `s` (true: accepted), drawing from the
    /// participant's stream, and remembers it.
    pub fn answer(&mut self, s: f64) -> bool {
        let accepted = unit(&mut self.rng) < self.acceptance(s);
        if !accepted {
            if s < self.wanted {
                self.unfair += 1;
            }
            if let AcceptanceModel::HoldOut { target, greed } = &mut self.model
                && let Some(last) = self.last_seen
                && s > last
            {
                *target = (*target + *greed * (s - last)).min(1.0);
            }
        }
        self.best_seen = Some(self.best_seen.map_or(s, |b| b.max(s)));
        self.last_seen = Some(s);
        accepted
    }

    /// The true (arousal, valence) over `chunks` chunks while the person
    /// tells the robot how excited they are to take part (the study's
    /// introduction round): a pleasant expression of a personal
    /// excitement, building up over the first chunks, scaled by
    /// expressiveness, with noise.
    pub fn introduce(&mut self, chunks: usize) -> Vec<[f64; 2]> {
        let excitement = 0.6 * unit(&mut self.rng) - 0.1;
        let pleasure = 0.2 + 0.4 * unit(&mut self.rng);
        let g = self.expressiveness;
        (0..chunks)
            .map(|k| {
                let onset = ((k + 1) as f64 / 3.0).min(1.0);
                [
                    (g * onset * excitement + 0.05 * normal(&mut self.rng)).clamp(-1.0, 1.0),
                    (g * onset * pleasure + 0.05 * normal(&mut self.rng)).clamp(-1.0, 1.0),
                ]
            })
            .collect()
    }

    /// The true (arousal, valence) over `chunks` chunks while the person
    /// explains rejecting share `s` (answer it first).
    pub fn react(&mut self, s: f64, chunks: usize) -> Vec<[f64; 2]> {
        let gap = self.wanted - s;
        let anger = self.anger();
        let (arousal, valence) = match self.style {
            Style::Commanding => (0.2 + 0.7 * anger, -(2.0 * gap).tanh() - 0.2 * anger),
            Style::Fawning => (-0.1 + 0.4 * anger, 0.3 - (1.2 * gap).tanh()),
        };
        let g = self.expressiveness;
        (0..chunks)
            .map(|k| {
                let onset = ((k + 1) as f64 / 2.0).min(1.0);
                [
                    (g * onset * arousal + 0.05 * normal(&mut self.rng)).clamp(-1.0, 1.0),
                    (g * onset * valence + 0.05 * normal(&mut self.rng)).clamp(-1.0, 1.0),
                ]
            })
            .collect()
    }
}

/// Who answers a negotiation's offers and reacts to them: the pre-training
/// environment's respondent or a simulated participant. A session's user
/// carries it (a component with the `ecs` feature), and a pre-training
/// episode holds one.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "ecs", derive(bevy_ecs::component::Component))]
pub enum Respondent {
    /// The pre-training environment's respondent: the paper's acceptance
    /// rule, and the affect of [`crate::negotiation::respondent_affect`].
    Pretrain {
        /// The participant's affect when the negotiation began.
        start: [f64; 2],
        /// How rejections and offers move the participant's affect.
        reaction: crate::negotiation::PretrainEnvConfig,
        /// The participant's own random stream (answers).
        rng: rand_chacha::ChaCha8Rng,
    },
    /// A simulated participant.
    Participant(Participant),
    /// A person answering from outside the World (a participant at the
    /// live study's page): their answer to the offer that is out, once they
    /// have given it. What they show comes from their camera and
    /// microphone, so they queue no affect of their own.
    Live {
        /// The answer not yet taken (true: accepted).
        answer: Option<bool>,
    },
}

impl Respondent {
    /// Answers an offer (true: accepted); `None` while a live person has
    /// not answered yet (a simulated one always answers at once).
    pub fn answer(&mut self, offer: crate::negotiation::Split) -> Option<bool> {
        match self {
            Respondent::Pretrain { rng, .. } => {
                Some(unit(rng) < paper_acceptance(offer.participant))
            }
            Respondent::Participant(p) => Some(p.answer(offer.participant)),
            Respondent::Live { answer } => answer.take(),
        }
    }

    /// What the participant shows over `chunks` chunks after rejecting
    /// `offer`, the `rejections`-th rejection in a row.
    pub fn react(
        &mut self,
        offer: crate::negotiation::Split,
        rejections: usize,
        chunks: usize,
    ) -> Vec<[f64; 2]> {
        match self {
            Respondent::Pretrain {
                start, reaction, ..
            } => {
                let target =
                    crate::negotiation::respondent_affect(reaction, *start, rejections, offer);
                crate::negotiation::reaction_chunks(target, chunks)
            }
            Respondent::Participant(p) => p.react(offer.participant, chunks),
            Respondent::Live { .. } => Vec::new(),
        }
    }
}

/// One kind of participant in a population, and its share.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PopulationShare {
    /// The fraction of participants of this kind (shares are normalised).
    pub share: f64,
    /// How they decide.
    pub acceptance: AcceptanceModel,
}

/// Draws a participant's acceptance model from `population` (shares
/// normalised to sum to 1) with one uniform draw from `rng`.
pub fn draw_acceptance(population: &[PopulationShare], rng: &mut ChaCha8Rng) -> AcceptanceModel {
    let total: f64 = population.iter().map(|p| p.share).sum();
    let mut u = unit(rng) * total;
    for p in population {
        if u < p.share {
            return p.acceptance;
        }
        u -= p.share;
    }
    population
        .last()
        .map_or(AcceptanceModel::Paper, |p| p.acceptance)
}

#[cfg(test)]
mod tests {
    //! Simulated participants against the human reference numbers.

    use crate::negotiation::paper_acceptance;
    use crate::perception::unit;
    use crate::respondents::{AcceptanceModel, Participant, Style};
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
            .map(|_| (0.4 + 0.1 * crate::perception::normal(&mut rng)).clamp(0.0, 1.0))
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
            .map(|_| (0.4 + 0.1 * crate::perception::normal(&mut rng)).clamp(0.0, 1.0))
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
}
