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
}

impl Respondent {
    /// Answers an offer (true: accepted).
    pub fn answer(&mut self, offer: crate::negotiation::Split) -> bool {
        match self {
            Respondent::Pretrain { rng, .. } => unit(rng) < paper_acceptance(offer.participant),
            Respondent::Participant(p) => p.answer(offer.participant),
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
