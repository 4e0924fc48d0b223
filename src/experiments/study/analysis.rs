//! The study's figures of merit (the paper's table "Quantitative Analysis"):
//! the results' types and how they are computed from a run. The report
//! section ([`report_section`](super::report_section)) is in `report.rs`;
//! `results.json`, `negotiations.csv` and the figures
//! (`write_outputs`) in `files.rs`.

use affcore_components::negotiation::Outcome;
use affcore_components::respondents::PopulationShare;
use affcore_components::stats::{hedges_g, hedges_g_of};

use serde::{Deserialize, Serialize};

use super::{NegotiationRecord, ParticipantRecord, StudyCondition, StudyRun, StudySpec};

/// A mean and its standard error over `n` values (absent below one and two
/// values).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The mean.
    pub mean: Option<f64>,
    /// The standard error of the mean (sample standard deviation over
    /// sqrt n).
    pub se: Option<f64>,
    /// Values.
    pub n: usize,
}

impl Estimate {
    /// The estimate of `values`.
    pub fn of(values: &[f64]) -> Estimate {
        let n = values.len();
        let mean = (n > 0).then(|| values.iter().sum::<f64>() / n as f64);
        let se = mean.filter(|_| n > 1).map(|m| {
            let ss: f64 = values.iter().map(|v| (v - m) * (v - m)).sum();
            (ss / (n - 1) as f64).sqrt() / (n as f64).sqrt()
        });
        Estimate { mean, se, n }
    }
}

/// One condition's figures, as the paper's table has them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConditionResults {
    /// Negotiations in this condition.
    pub negotiations: usize,
    /// Rejections before an offer was accepted (accepted negotiations only,
    /// as the paper defines it).
    pub interactions: Estimate,
    /// The participant's points of the first offer.
    pub first_offer: Estimate,
    /// The participant's points of the accepted offer.
    pub accepted_offer: Estimate,
    /// The participant's points of the last offer of an aborted negotiation.
    pub final_offer_if_rejected: Estimate,
    /// Share of negotiations in which the robot offered at least 50 points.
    pub offered_at_least_50: f64,
    /// Share of negotiations that ended in acceptance.
    pub success_rate: f64,
    /// Rejections over all negotiations (aborted ones count their 20).
    pub rejections_all: Estimate,
}

/// The three conditions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Conditions {
    /// No Core, in both groups.
    pub baseline: ConditionResults,
    /// Patient time perception and excitatory social conditioning.
    pub patient_high_arousal: ConditionResults,
    /// Impatient time perception and inhibitory social conditioning.
    pub impatient_low_arousal: ConditionResults,
}

impl Conditions {
    /// One condition's figures.
    pub fn get(&self, c: StudyCondition) -> &ConditionResults {
        match c {
            StudyCondition::Baseline => &self.baseline,
            StudyCondition::PatientHighArousal => &self.patient_high_arousal,
            StudyCondition::ImpatientLowArousal => &self.impatient_low_arousal,
        }
    }
}

/// Hedges' g between the conditions: for `a_vs_b`, g = (mean b - mean a)
/// over the pooled standard deviation, small-sample corrected (positive:
/// b is higher). Absent where a side has fewer than two values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Effects {
    /// Baseline against Patient High-arousal.
    pub baseline_vs_patient_high_arousal: Option<f64>,
    /// Baseline against Impatient Low-arousal.
    pub baseline_vs_impatient_low_arousal: Option<f64>,
    /// Patient High-arousal against Impatient Low-arousal.
    pub patient_high_arousal_vs_impatient_low_arousal: Option<f64>,
}

/// Effect sizes of the figures the paper tests.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EffectSizes {
    /// Interactions (rejections before acceptance).
    pub interactions: Effects,
    /// The last offer of aborted negotiations.
    pub final_offer_if_rejected: Effects,
}

/// One figure of the causal chain per condition: the mean over
/// negotiations (one value each) and its standard error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChainFigure {
    /// No Core.
    pub baseline: Estimate,
    /// Patient High-arousal.
    pub patient_high_arousal: Estimate,
    /// Impatient Low-arousal.
    pub impatient_low_arousal: Estimate,
    /// Hedges' g between the conditions over negotiations.
    pub hedges_g: Effects,
}

/// The paper's chain, link by link, in the study's own negotiations: how
/// far each robot's core moves its mood while it negotiates (the mood when
/// it updates an offer, averaged per negotiation), and how far its offer
/// updates differ (points added per update, averaged per negotiation).
/// The behaviour (interactions) is the table's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Chain {
    /// Mood arousal at the robot's updates.
    pub mood_arousal: ChainFigure,
    /// Mood valence at the robot's updates.
    pub mood_valence: ChainFigure,
    /// Points added to the participant's share per update.
    pub update: ChainFigure,
}

/// The Hedges' g of interactions that the paper's own table implies
/// (means and standard errors over the accepted negotiations, their number
/// from the success rate and the group sizes 31, 16 and 15), signed as
/// [`Effects`]: baseline against Patient High-arousal, baseline against
/// Impatient Low-arousal, Patient High-arousal against Impatient
/// Low-arousal.
pub fn paper_implied_g_interactions() -> [f64; 3] {
    let sizes = [31.0, 16.0, 15.0];
    let stats: Vec<(f64, f64, f64)> = PAPER_TABLE
        .iter()
        .zip(sizes)
        .map(|(row, size): (&PaperRow, f64)| {
            let (mean, se) = row.0[0];
            let n = (row.2 * size).round();
            (mean, se * n.sqrt(), n)
        })
        .collect();
    // For a against b, g of b over a (as [`Effects`] signs it).
    let g = |a: usize, b: usize| hedges_g_of(stats[b], stats[a]);
    [g(0, 1), g(0, 2), g(1, 2)]
}

/// The paper's directions in its table "Quantitative Analysis", each
/// checked on one study's figures: `None` where a study cannot tell (too
/// few accepted or aborted negotiations on a side).
pub const PAPER_DIRECTIONS: [&str; 6] = [
    "Patient High-arousal needs more interactions than Impatient Low-arousal",
    "Patient High-arousal needs more interactions than the baseline",
    "Impatient Low-arousal needs fewer interactions than the baseline",
    "Impatient Low-arousal offers >= 50 % more often than Patient High-arousal",
    "Impatient Low-arousal ends aborted negotiations on higher offers",
    "Patient High-arousal succeeds at least as often as Impatient Low-arousal",
];

/// Whether each of [`PAPER_DIRECTIONS`] holds in `conditions`.
pub fn paper_directions(conditions: &Conditions) -> [Option<bool>; 6] {
    let (b, p, i) = (
        &conditions.baseline,
        &conditions.patient_high_arousal,
        &conditions.impatient_low_arousal,
    );
    let more = |x: &Estimate, y: &Estimate| match (x.mean, y.mean) {
        (Some(x), Some(y)) => Some(x > y),
        _ => None,
    };
    [
        more(&p.interactions, &i.interactions),
        more(&p.interactions, &b.interactions),
        more(&b.interactions, &i.interactions),
        Some(i.offered_at_least_50 > p.offered_at_least_50),
        more(&i.final_offer_if_rejected, &p.final_offer_if_rejected),
        Some(p.success_rate >= i.success_rate),
    ]
}

/// One further study of a run's replications.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyReplication {
    /// The seed its participants were drawn from.
    pub seed: u64,
    /// Its table.
    pub conditions: Conditions,
    /// Its effect sizes.
    pub hedges_g: EffectSizes,
    /// Whether each of the paper's directions holds.
    pub directions: [Option<bool>; 6],
}

/// Participants per group.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Groups {
    /// Patient High-arousal.
    pub patient_high_arousal: usize,
    /// Impatient Low-arousal.
    pub impatient_low_arousal: usize,
}

/// Everything `results.json` holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StudyResults {
    /// Participants.
    pub participants: usize,
    /// Per group.
    pub groups: Groups,
    /// The paper's table's figures per condition (points are the
    /// participant's, out of 100).
    pub conditions: Conditions,
    /// Hedges' g between the conditions.
    pub hedges_g: EffectSizes,
    /// The chain from core to mood to offer updates.
    pub chain: Chain,
    /// Further studies from other seeds, if the scenario asks for them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub replications: Vec<StudyReplication>,
    /// The participants' acceptance models and their shares.
    pub population: Vec<PopulationShare>,
    /// How each figure is computed.
    pub method: String,
    /// NICO commands the sessions made.
    pub nico: super::NicoCounts,
    /// Lines written to the command sink, if there was one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command_sink: Option<usize>,
    /// The recording, if the run made one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording: Option<crate::io::recording::RecordingSummary>,
    /// Every participant.
    pub participant_records: Vec<ParticipantRecord>,
    /// Every negotiation.
    pub negotiations: Vec<NegotiationRecord>,
}

/// One condition of the paper's table: four (mean, standard error) pairs,
/// then two fractions.
pub type PaperRow = ([(f64, f64); 4], f64, f64);

/// The paper's table: per condition (baseline, patient high-arousal,
/// impatient low-arousal) interactions, first offer, accepted offer and
/// final offer if rejected as (mean, standard error), then offered >= 50 %
/// and success rate.
pub const PAPER_TABLE: [PaperRow; 3] = [
    (
        [(8.71, 0.64), (15.0, 0.9), (44.0, 2.0), (49.0, 0.3)],
        0.77,
        0.90,
    ),
    (
        [(9.35, 1.13), (14.0, 1.2), (45.0, 1.6), (47.0, 0.9)],
        0.62,
        0.87,
    ),
    (
        [(8.33, 1.20), (15.0, 1.0), (43.0, 2.0), (50.0, 0.3)],
        0.80,
        0.80,
    ),
];

/// The paper's Hedges' g for interactions, signed as [`Effects`]: baseline
/// against patient high-arousal, baseline against impatient low-arousal,
/// patient against impatient (the text gives magnitudes and directions).
pub const PAPER_G_INTERACTIONS: [f64; 3] = [0.77, -0.44, -0.87];

/// One negotiation as the table's figures see it.
#[derive(Clone, Copy, Debug)]
pub struct Game<'a> {
    /// How it ended (none: still running when the run stopped).
    pub outcome: Option<Outcome>,
    /// Rejections.
    pub rejections: usize,
    /// The participant's points of every offer.
    pub offers: &'a [f64],
}

impl Game<'_> {
    fn last(&self) -> f64 {
        self.offers.last().copied().unwrap_or(0.0)
    }
}

/// The paper's table's figures over `games` (the study's conditions and the
/// crowd's share this one definition).
pub fn negotiation_figures(games: &[Game<'_>]) -> ConditionResults {
    let with =
        |o: Outcome| -> Vec<&Game<'_>> { games.iter().filter(|g| g.outcome == Some(o)).collect() };
    let (accepted, aborted) = (with(Outcome::Accepted), with(Outcome::Aborted));
    let n = games.len().max(1) as f64;
    ConditionResults {
        negotiations: games.len(),
        interactions: Estimate::of(
            &accepted
                .iter()
                .map(|g| g.rejections as f64)
                .collect::<Vec<_>>(),
        ),
        first_offer: Estimate::of(
            &games
                .iter()
                .filter_map(|g| g.offers.first().copied())
                .collect::<Vec<_>>(),
        ),
        accepted_offer: Estimate::of(&accepted.iter().map(|g| g.last()).collect::<Vec<_>>()),
        final_offer_if_rejected: Estimate::of(
            &aborted.iter().map(|g| g.last()).collect::<Vec<_>>(),
        ),
        offered_at_least_50: games
            .iter()
            .filter(|g| g.offers.iter().any(|&o| o >= 50.0 - 1e-9))
            .count() as f64
            / n,
        success_rate: accepted.len() as f64 / n,
        rejections_all: Estimate::of(
            &games
                .iter()
                .map(|g| g.rejections as f64)
                .collect::<Vec<_>>(),
        ),
    }
}

fn condition_results(records: &[&NegotiationRecord]) -> ConditionResults {
    let games: Vec<Game<'_>> = records
        .iter()
        .map(|r| Game {
            outcome: Some(r.outcome),
            rejections: r.rejections,
            offers: &r.offers,
        })
        .collect();
    negotiation_figures(&games)
}

fn effects(run: &StudyRun, value: impl Fn(&NegotiationRecord) -> Option<f64>) -> Effects {
    let of = |c: StudyCondition| -> Vec<f64> {
        run.negotiations
            .iter()
            .filter(|r| r.condition == c)
            .filter_map(&value)
            .collect()
    };
    let [b, p, i] = StudyCondition::ALL.map(of);
    let g = |x: &[f64], y: &[f64]| hedges_g(y, x).ok().filter(|g| g.is_finite());
    Effects {
        baseline_vs_patient_high_arousal: g(&b, &p),
        baseline_vs_impatient_low_arousal: g(&b, &i),
        patient_high_arousal_vs_impatient_low_arousal: g(&p, &i),
    }
}

fn chain_figure(run: &StudyRun, value: impl Fn(&NegotiationRecord) -> Option<f64>) -> ChainFigure {
    let of = |c: StudyCondition| -> Estimate {
        let values: Vec<f64> = run
            .negotiations
            .iter()
            .filter(|r| r.condition == c)
            .filter_map(&value)
            .collect();
        Estimate::of(&values)
    };
    ChainFigure {
        baseline: of(StudyCondition::Baseline),
        patient_high_arousal: of(StudyCondition::PatientHighArousal),
        impatient_low_arousal: of(StudyCondition::ImpatientLowArousal),
        hedges_g: effects(run, value),
    }
}

/// The mean of component `k` of the robot's mood over the updates of a
/// negotiation (the moods of its offers after the first).
fn mean_update_mood(r: &NegotiationRecord, k: usize) -> Option<f64> {
    let moods: Vec<f64> = r.moods.iter().skip(1).flatten().map(|m| m[k]).collect();
    (!moods.is_empty()).then(|| moods.iter().sum::<f64>() / moods.len() as f64)
}

/// The points a negotiation's updates added per update, from its offers in
/// the participant's points (none without an update); the study's and the
/// crowd's one definition.
pub fn points_per_update(offers: &[f64]) -> Option<f64> {
    match offers {
        [first, .., last] => Some((last - first) / (offers.len() - 1) as f64),
        _ => None,
    }
}

/// The chain of a study run.
pub fn chain_of(run: &StudyRun) -> Chain {
    Chain {
        mood_arousal: chain_figure(run, |r| mean_update_mood(r, 0)),
        mood_valence: chain_figure(run, |r| mean_update_mood(r, 1)),
        update: chain_figure(run, |r| points_per_update(&r.offers)),
    }
}

/// The figures of a study run.
pub fn results_of(spec: &StudySpec, run: &StudyRun) -> StudyResults {
    let of = |c: StudyCondition| {
        let records: Vec<&NegotiationRecord> = run
            .negotiations
            .iter()
            .filter(|r| r.condition == c)
            .collect();
        condition_results(&records)
    };
    let interactions =
        |r: &NegotiationRecord| (r.outcome == Outcome::Accepted).then_some(r.rejections as f64);
    let final_rejected =
        |r: &NegotiationRecord| (r.outcome == Outcome::Aborted).then(|| r.final_offer());
    StudyResults {
        participants: run.participants.len(),
        groups: Groups {
            patient_high_arousal: spec.patient_high_arousal,
            impatient_low_arousal: spec.impatient_low_arousal,
        },
        conditions: Conditions {
            baseline: of(StudyCondition::Baseline),
            patient_high_arousal: of(StudyCondition::PatientHighArousal),
            impatient_low_arousal: of(StudyCondition::ImpatientLowArousal),
        },
        hedges_g: EffectSizes {
            interactions: effects(run, interactions),
            final_offer_if_rejected: effects(run, final_rejected),
        },
        chain: chain_of(run),
        replications: Vec::new(),
        population: spec.population.clone(),
        method: METHOD.to_owned(),
        nico: run.nico,
        command_sink: None,
        recording: None,
        participant_records: run.participants.clone(),
        negotiations: run.negotiations.clone(),
    }
}

const METHOD: &str = "Points are the participant's, out of 100. interactions: rejections \
    before the accepted offer, over accepted negotiations (the paper's definition); \
    rejections_all counts every negotiation, aborted ones with their 20. first_offer: \
    the first offer of every negotiation; accepted_offer: the accepted offer; \
    final_offer_if_rejected: the last offer of negotiations aborted after 20 rejections. \
    se: the sample standard deviation over sqrt(n). offered_at_least_50: the share of \
    negotiations in which some offer gave the participant at least 50 points; \
    success_rate: the share that ended in acceptance. Hedges' g for a_vs_b: \
    (mean b - mean a) / pooled sd, times 1 - 3 / (4 (n_a + n_b) - 9).";
