//! The study's figures of merit (the paper's table "Quantitative Analysis"),
//! its report section, `results.json`, `negotiations.csv` and the figures.

use std::fmt::Write as _;
use std::path::Path;

use affcore_components::negotiation::Outcome;
use affcore_components::respondents::PopulationShare;
use affcore_components::stats::{hedges_g, hedges_g_of};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use super::{NegotiationRecord, ParticipantRecord, StudyCondition, StudyRun, StudySpec};
use crate::io::output::write_atomic;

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
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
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
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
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
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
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
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Groups {
    /// Patient High-arousal.
    pub patient_high_arousal: usize,
    /// Impatient Low-arousal.
    pub impatient_low_arousal: usize,
}

/// Everything `results.json` holds.
#[derive(Clone, Debug, Serialize)]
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

/// `mean ± se` with `digits` decimals (`–` without a mean).
pub fn estimate_text(e: &Estimate, digits: usize) -> String {
    match (e.mean, e.se) {
        (Some(m), Some(s)) => format!("{m:.digits$} ± {s:.digits$}"),
        (Some(m), None) => format!("{m:.digits$}"),
        _ => "–".to_owned(),
    }
}

/// A signed g with two decimals (`–` without one).
pub fn g_text(g: Option<f64>) -> String {
    g.map_or_else(|| "–".to_owned(), |g| format!("{g:+.2}"))
}

/// The report section: the simulated table beside the paper's, the effect
/// sizes, and where and why they differ.
pub fn report_section(results: &StudyResults) -> String {
    let mut md = String::new();
    let c = &results.conditions;
    let _ = writeln!(
        md,
        "\n## User study with simulated participants\n\n\
         {} simulated participants in two groups (Patient High-arousal {}, Impatient \
         Low-arousal {}). Each does an introduction round that builds their affective \
         memory and the robot's mood, then negotiates twice in a drawn order: with the \
         baseline robot (No Core) and with their group's robot. Points are the \
         participant's; mean ± standard error (simulated | paper).\n",
        results.participants,
        results.groups.patient_high_arousal,
        results.groups.impatient_low_arousal,
    );
    table_section(&mut md, c);
    let g = &results.hedges_g;
    let _ = writeln!(
        md,
        "\nHedges' g of interactions (positive: the second condition needs more; \
         simulated | paper): baseline vs Patient High-arousal {} | {:+.2}; baseline vs \
         Impatient Low-arousal {} | {:+.2}; Patient High-arousal vs Impatient Low-arousal \
         {} | {:+.2}. Of the final offer of aborted negotiations, Patient High-arousal vs \
         Impatient Low-arousal: {} (paper: above +2.0).\n",
        g_text(g.interactions.baseline_vs_patient_high_arousal),
        PAPER_G_INTERACTIONS[0],
        g_text(g.interactions.baseline_vs_impatient_low_arousal),
        PAPER_G_INTERACTIONS[1],
        g_text(g.interactions.patient_high_arousal_vs_impatient_low_arousal),
        PAPER_G_INTERACTIONS[2],
        g_text(
            g.final_offer_if_rejected
                .patient_high_arousal_vs_impatient_low_arousal
        ),
    );
    implied_g_section(&mut md);
    chain_section(&mut md, &results.chain);
    if !results.replications.is_empty() {
        directions_section(&mut md, results);
    }
    let _ = writeln!(md, "What the gaps come from:\n");
    for line in gaps(results) {
        let _ = writeln!(md, "- {line}");
    }
    let _ = writeln!(
        md,
        "\nNICO's output over the study: {} speech requests, {} face presets, {} head \
         movements{}{}.",
        results.nico.speech,
        results.nico.face,
        results.nico.motion,
        results
            .command_sink
            .map(|n| format!("; {n} lines to the command sink"))
            .unwrap_or_default(),
        results
            .recording
            .as_ref()
            .map(|r| format!(
                "; recorded to `{}` ({} messages on {} channels)",
                r.file, r.messages, r.channels
            ))
            .unwrap_or_default(),
    );
    let _ = writeln!(
        md,
        "\nFigures: `offer_trajectories.png` (every negotiation's offers, round by round, \
         with the mean), `mood_over_rounds.png` (the robot's mood when it made each offer, \
         mean per condition). Every negotiation is in `negotiations.csv` and in \
         `results.json`."
    );
    md
}

/// The simulated table beside the paper's.
fn table_section(md: &mut String, c: &Conditions) {
    let _ = writeln!(
        md,
        "| parameter | Baseline | paper | Patient High-arousal | paper | Impatient \
         Low-arousal | paper |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    type Row = (&'static str, usize, fn(&ConditionResults) -> &Estimate);
    let rows: [Row; 4] = [
        ("Interactions", 2, |r| &r.interactions),
        ("First offer", 1, |r| &r.first_offer),
        ("Accepted offer", 1, |r| &r.accepted_offer),
        ("Final offer (if rejected)", 1, |r| {
            &r.final_offer_if_rejected
        }),
    ];
    for (row, (name, digits, get)) in rows.iter().enumerate() {
        let mut line = format!("| {name} |");
        for (k, cond) in StudyCondition::ALL.iter().enumerate() {
            let (m, s) = PAPER_TABLE[k].0[row];
            let _ = write!(
                line,
                " {} | {m} ± {s} |",
                estimate_text(get(c.get(*cond)), *digits)
            );
        }
        let _ = writeln!(md, "{line}");
    }
    let mut line = "| Offered >= 50 % |".to_owned();
    for (k, cond) in StudyCondition::ALL.iter().enumerate() {
        let _ = write!(
            line,
            " {:.0} % | {:.0} % |",
            100.0 * c.get(*cond).offered_at_least_50,
            100.0 * PAPER_TABLE[k].1
        );
    }
    let _ = writeln!(md, "{line}");
    let mut line = "| Success rate |".to_owned();
    for (k, cond) in StudyCondition::ALL.iter().enumerate() {
        let _ = write!(
            line,
            " {:.0} % | {:.0} % |",
            100.0 * c.get(*cond).success_rate,
            100.0 * PAPER_TABLE[k].2
        );
    }
    let _ = writeln!(md, "{line}");
    let mut line = "| Negotiations (aborted) |".to_owned();
    for cond in StudyCondition::ALL {
        let r = c.get(cond);
        let _ = write!(
            line,
            " {} ({}) | |",
            r.negotiations, r.final_offer_if_rejected.n
        );
    }
    let _ = writeln!(md, "{line}");
}

fn implied_g_section(md: &mut String) {
    let implied = paper_implied_g_interactions();
    let _ = writeln!(
        md,
        "The paper's g cannot be recovered from its own table: its means and standard \
         errors of interactions (over the accepted negotiations, their number from the \
         success rates and the group sizes) imply {:+.2}, {:+.2} and {:+.2} for the three \
         comparisons, a third to a fifth of the g its text reports.\n",
        implied[0], implied[1], implied[2]
    );
}

fn directions_section(md: &mut String, results: &StudyResults) {
    let main = paper_directions(&results.conditions);
    let n = results.replications.len();
    let _ = writeln!(
        md,
        "The paper's directions in this study and in {n} more of the same size, each with \
         new participants (networks and policy unchanged):\n"
    );
    let _ = writeln!(md, "| the paper's direction | this study | holds in |");
    let _ = writeln!(md, "|---|---|---|");
    let yes = |d: Option<bool>| match d {
        Some(true) => "yes",
        Some(false) => "no",
        None => "cannot tell",
    };
    for (k, name) in PAPER_DIRECTIONS.iter().enumerate() {
        let told: Vec<bool> = results
            .replications
            .iter()
            .filter_map(|r| r.directions[k])
            .collect();
        let holds = told.iter().filter(|h| **h).count();
        let _ = writeln!(
            md,
            "| {name} | {} | {holds} of {}{} |",
            yes(main[k]),
            told.len(),
            if told.len() < n {
                format!(" ({} cannot tell)", n - told.len())
            } else {
                String::new()
            }
        );
    }
    let mut g: Vec<f64> = results
        .replications
        .iter()
        .filter_map(|r| {
            r.hedges_g
                .interactions
                .patient_high_arousal_vs_impatient_low_arousal
        })
        .collect();
    g.sort_by(f64::total_cmp);
    if let (Some(lo), Some(hi)) = (g.first(), g.last()) {
        let _ = writeln!(
            md,
            "\nHedges' g of interactions between the two personalities over the replications: \
             {lo:+.2} to {hi:+.2} (median {:+.2}; the paper: -0.87). `replications.png` shows \
             every study's g of the three comparisons beside the paper's.\n",
            g[g.len() / 2]
        );
    }
}

fn chain_section(md: &mut String, chain: &Chain) {
    let _ = writeln!(
        md,
        "The chain from personality to behaviour, link by link (one value per \
         negotiation: the robot's mood when it updated its offer, averaged over the \
         negotiation's updates; the points each update added; mean ± se, and Hedges' g \
         against the baseline and between the two personalities):\n"
    );
    let _ = writeln!(
        md,
        "| link | Baseline | Patient High-arousal | Impatient Low-arousal | g baseline vs \
         patient | g baseline vs impatient | g patient vs impatient |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for (name, f) in [
        ("mood arousal at updates", &chain.mood_arousal),
        ("mood valence at updates", &chain.mood_valence),
        ("points added per update", &chain.update),
    ] {
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {} | {} | {} | {} |",
            estimate_text(&f.baseline, 3),
            estimate_text(&f.patient_high_arousal, 3),
            estimate_text(&f.impatient_low_arousal, 3),
            g_text(f.hedges_g.baseline_vs_patient_high_arousal),
            g_text(f.hedges_g.baseline_vs_impatient_low_arousal),
            g_text(f.hedges_g.patient_high_arousal_vs_impatient_low_arousal),
        );
    }
    let _ = writeln!(md);
}

/// Where the simulated table departs from the paper's, and why, from this
/// run's figures.
fn gaps(results: &StudyResults) -> Vec<String> {
    let c = &results.conditions;
    let mut out = Vec::new();
    let first: Vec<f64> = StudyCondition::ALL
        .iter()
        .filter_map(|k| c.get(*k).first_offer.mean)
        .collect();
    if let (Some(lo), Some(hi)) = (
        first.iter().copied().reduce(f64::min),
        first.iter().copied().reduce(f64::max),
    ) {
        out.push(format!(
            "First offers ({lo:.1}-{hi:.1} points here, 14-15 in the paper): both draw a \
             random offer of at most 20 points, here uniformly in [0, 20]; the paper's mean \
             of 15 says its draws sat in the upper half of that range."
        ));
    }
    let interactions: Vec<String> = StudyCondition::ALL
        .iter()
        .map(|k| estimate_text(&c.get(*k).interactions, 1))
        .collect();
    out.push(format!(
        "Interactions ({} here against 8.7, 9.4 and 8.3): how long people hold out is \
         set by the simulated acceptance models (see `population` in `results.json`), \
         not fitted to the paper's participants; the policy raises its offer by what its \
         pre-training on the paper's acceptance rule taught it.",
        interactions.join(", ")
    ));
    let success: Vec<String> = StudyCondition::ALL
        .iter()
        .map(|k| format!("{:.0} %", 100.0 * c.get(*k).success_rate))
        .collect();
    let mut aborted_by: Vec<(&str, usize)> = Vec::new();
    for r in results
        .negotiations
        .iter()
        .filter(|r| r.outcome == Outcome::Aborted)
    {
        let model = results
            .participant_records
            .get(r.participant)
            .map_or("?", |p| p.acceptance);
        match aborted_by.iter_mut().find(|(m, _)| *m == model) {
            Some((_, n)) => *n += 1,
            None => aborted_by.push((model, 1)),
        }
    }
    let by: Vec<String> = aborted_by
        .iter()
        .map(|(m, n)| format!("{n} with {m} participants"))
        .collect();
    out.push(format!(
        "Success rates ({}; paper 90, 87, 80 %): {} negotiations were aborted after 20 \
         rejections{}{}. Which participants give up on a deal is set by the acceptance \
         models: hold-outs raise their target as the robot gives in, reference-dependent \
         participants raise their bar with every better offer.",
        success.join(", "),
        aborted_by.iter().map(|(_, n)| n).sum::<usize>(),
        if by.is_empty() { "" } else { ": " },
        by.join(", ")
    ));
    let fifty: Vec<String> = StudyCondition::ALL
        .iter()
        .map(|k| format!("{:.0} %", 100.0 * c.get(*k).offered_at_least_50))
        .collect();
    out.push(format!(
        "Offers of at least 50 points ({}; paper 77, 62, 80 %): the policy was pre-trained \
         on the paper's acceptance rule, under which half of the points is where \
         acceptance becomes likely; a participant who accepts earlier never sees such an \
         offer.",
        fifty.join(", ")
    ));
    // Which way the two measured conditions differ, here and in the paper.
    let (p, i) = (&c.patient_high_arousal, &c.impatient_low_arousal);
    let directions = [
        (
            "interactions",
            p.interactions.mean,
            i.interactions.mean,
            PAPER_TABLE[1].0[0].0,
            PAPER_TABLE[2].0[0].0,
        ),
        (
            "accepted offer",
            p.accepted_offer.mean,
            i.accepted_offer.mean,
            PAPER_TABLE[1].0[2].0,
            PAPER_TABLE[2].0[2].0,
        ),
        (
            "offered >= 50 %",
            Some(p.offered_at_least_50),
            Some(i.offered_at_least_50),
            PAPER_TABLE[1].1,
            PAPER_TABLE[2].1,
        ),
        (
            "success rate",
            Some(p.success_rate),
            Some(i.success_rate),
            PAPER_TABLE[1].2,
            PAPER_TABLE[2].2,
        ),
    ];
    let (mut same, mut other) = (Vec::new(), Vec::new());
    for (name, sp, si, pp, pi) in directions {
        if let (Some(sp), Some(si)) = (sp, si) {
            if (si - sp).signum() == (pi - pp).signum() {
                same.push(name);
            } else {
                other.push(name);
            }
        }
    }
    out.push(format!(
        "Impatient Low-arousal against Patient High-arousal: the same direction as in the \
         paper for {}; the other direction for {}.",
        if same.is_empty() {
            "none".to_owned()
        } else {
            same.join(", ")
        },
        if other.is_empty() {
            "none".to_owned()
        } else {
            other.join(", ")
        },
    ));
    out.push(
        "Differences between conditions: the cores change the robot's mood and the mood \
         is half of the policy's state, so the conditions differ only as much as the \
         moods do; with 15 and 16 simulated people (as in the paper) effect sizes are \
         noisy, so compare them across seeds before reading much into them."
            .to_owned(),
    );
    out
}

/// Writes `results.json`, `negotiations.csv` and the figures into `out`.
pub fn write_outputs(out: &Path, results: &StudyResults) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let path = out.join("results.json");
    write_atomic(&path, &serde_json::to_vec_pretty(results)?)
        .with_context(|| format!("{}: cannot write", path.display()))?;
    let mut csv = String::from(
        "participant,group,condition,order,outcome,rejections,first_offer,final_offer,offers\n",
    );
    for r in &results.negotiations {
        let offers: Vec<String> = r.offers.iter().map(|o| format!("{o:.3}")).collect();
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{:.3},{:.3},{}",
            r.participant,
            serde_json::to_value(r.group)?.as_str().unwrap_or_default(),
            r.condition.key(),
            r.order,
            match r.outcome {
                Outcome::Accepted => "accepted",
                Outcome::Aborted => "aborted",
            },
            r.rejections,
            r.first_offer(),
            r.final_offer(),
            offers.join(";")
        );
    }
    let path = out.join("negotiations.csv");
    write_atomic(&path, csv.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))?;
    offer_figure(&out.join("offer_trajectories.png"), results)?;
    mood_figure(&out.join("mood_over_rounds.png"), results)?;
    if !results.replications.is_empty() {
        replications_figure(&out.join("replications.png"), results)?;
    }
    Ok(())
}

/// Hedges' g of interactions of every study (this one at 0, the
/// replications after it) for the three comparisons, beside the g the
/// paper reports and the g its table implies.
fn replications_figure(path: &Path, results: &StudyResults) -> Result<()> {
    use crate::io::plots::{Line, figure, line_chart};
    let studies: Vec<&EffectSizes> = std::iter::once(&results.hedges_g)
        .chain(results.replications.iter().map(|r| &r.hedges_g))
        .collect();
    let last = (studies.len() - 1) as f64;
    let implied = paper_implied_g_interactions();
    type Pick = fn(&Effects) -> Option<f64>;
    let comparisons: [(&str, Pick); 3] = [
        ("baseline vs Patient High-arousal", |e| {
            e.baseline_vs_patient_high_arousal
        }),
        ("baseline vs Impatient Low-arousal", |e| {
            e.baseline_vs_impatient_low_arousal
        }),
        ("Patient High-arousal vs Impatient Low-arousal", |e| {
            e.patient_high_arousal_vs_impatient_low_arousal
        }),
    ];
    let reach = studies
        .iter()
        .flat_map(|e| comparisons.map(|(_, pick)| pick(&e.interactions)))
        .flatten()
        .chain(PAPER_G_INTERACTIONS)
        .fold(1.0f64, |m, g| m.max(g.abs()))
        + 0.2;
    figure(path, (1500, 480), |root| {
        let panels = root.split_evenly((1, 3));
        for (k, (panel, (name, pick))) in panels.iter().zip(comparisons).enumerate() {
            let dots: Vec<(f64, f64)> = studies
                .iter()
                .enumerate()
                .filter_map(|(i, e)| pick(&e.interactions).map(|g| (i as f64, g)))
                .collect();
            let flat = |g: f64| vec![(0.0, g), (last.max(1.0), g)];
            line_chart(
                panel,
                name,
                ("study (0: this one)", "Hedges' g of interactions"),
                &[
                    Line {
                        label: "the paper reports",
                        points: flat(PAPER_G_INTERACTIONS[k]),
                        colour: 3,
                    },
                    Line {
                        label: "the paper's table implies",
                        points: flat(implied[k]),
                        colour: 2,
                    },
                ],
                &[Line {
                    label: "simulated studies",
                    points: dots,
                    colour: 0,
                }],
                Some((-0.5..last.max(1.0) + 0.5, -reach..reach)),
            )?;
        }
        Ok(())
    })
}

fn offer_figure(path: &Path, results: &StudyResults) -> Result<()> {
    use crate::io::plots::{colour, figure, plot_err};
    use plotters::prelude::*;
    let most = results
        .negotiations
        .iter()
        .map(|r| r.offers.len())
        .max()
        .unwrap_or(1)
        .max(2);
    figure(path, (1500, 520), |root| {
        let panels = root.split_evenly((1, 3));
        for (k, (panel, cond)) in panels.iter().zip(StudyCondition::ALL).enumerate() {
            let records: Vec<&NegotiationRecord> = results
                .negotiations
                .iter()
                .filter(|r| r.condition == cond)
                .collect();
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("{} (n = {})", cond.title(), records.len()),
                    ("sans-serif", 18),
                )
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(48)
                .build_cartesian_2d(1.0..most as f64, 0.0..100.0)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .x_desc("offer (round)")
                .y_desc("participant's points")
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(plot_err)?;
            for r in &records {
                let c = match r.outcome {
                    Outcome::Accepted => colour(5).mix(0.45),
                    Outcome::Aborted => colour(4).mix(0.6),
                };
                chart
                    .draw_series(LineSeries::new(
                        r.offers
                            .iter()
                            .enumerate()
                            .map(|(i, &o)| ((i + 1) as f64, o)),
                        c.stroke_width(1),
                    ))
                    .map_err(plot_err)?;
            }
            let mean: Vec<(f64, f64)> = (0..most)
                .filter_map(|i| {
                    let at: Vec<f64> = records
                        .iter()
                        .filter_map(|r| r.offers.get(i))
                        .copied()
                        .collect();
                    (!at.is_empty())
                        .then(|| ((i + 1) as f64, at.iter().sum::<f64>() / at.len() as f64))
                })
                .collect();
            chart
                .draw_series(LineSeries::new(mean, colour(0).stroke_width(3)))
                .map_err(plot_err)?
                .label("mean of those still negotiating")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour(0).stroke_width(3))
                });
            if k == 0 {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        Vec::<(f64, f64)>::new(),
                        colour(5),
                    )))
                    .map_err(plot_err)?
                    .label("accepted")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour(5).stroke_width(2))
                    });
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        Vec::<(f64, f64)>::new(),
                        colour(4),
                    )))
                    .map_err(plot_err)?
                    .label("aborted after 20 rejections")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour(4).stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(plot_err)?;
        }
        Ok(())
    })
}

fn mood_figure(path: &Path, results: &StudyResults) -> Result<()> {
    use crate::io::plots::{Line, figure, line_chart};
    let most = results
        .negotiations
        .iter()
        .map(|r| r.moods.len())
        .max()
        .unwrap_or(1);
    let series = |cond: StudyCondition, dim: usize| -> Vec<(f64, f64)> {
        (0..most)
            .filter_map(|i| {
                let at: Vec<f64> = results
                    .negotiations
                    .iter()
                    .filter(|r| r.condition == cond)
                    .filter_map(|r| r.moods.get(i).copied().flatten())
                    .map(|m| m[dim])
                    .collect();
                (!at.is_empty()).then(|| ((i + 1) as f64, at.iter().sum::<f64>() / at.len() as f64))
            })
            .collect()
    };
    figure(path, (1200, 480), |root| {
        let panels = root.split_evenly((1, 2));
        for (dim, (panel, name)) in panels.iter().zip(["arousal", "valence"]).enumerate() {
            let lines: Vec<Line<'_>> = StudyCondition::ALL
                .iter()
                .enumerate()
                .map(|(k, c)| Line {
                    label: c.title(),
                    points: series(*c, dim),
                    colour: k,
                })
                .collect();
            line_chart(
                panel,
                &format!("Robot mood {name} when each offer is made"),
                ("offer (round)", name),
                &lines,
                &[],
                None,
            )?;
        }
        Ok(())
    })
}
