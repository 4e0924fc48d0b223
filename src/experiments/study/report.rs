//! The study's section of the report: the simulated table beside the
//! paper's, the effect sizes, the paper's directions, the chain from core
//! to offers, and where and why they differ.

use std::fmt::Write as _;

use affcore_components::negotiation::Outcome;

use super::{
    Chain, ConditionResults, Conditions, Estimate, PAPER_DIRECTIONS, PAPER_G_INTERACTIONS,
    PAPER_TABLE, StudyCondition, StudyResults, paper_directions, paper_implied_g_interactions,
};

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

/// Table V of a study with real participants beside the paper's, and the
/// effect sizes of interactions.
pub fn live_table_section(results: &StudyResults) -> String {
    let mut md = String::from(
        "\n## Negotiations (Table V)\n\nPoints are the participant's; mean ± standard \
         error (this study | paper). Every negotiation is in `negotiations.csv`.\n\n",
    );
    table_section(&mut md, &results.conditions);
    let g = &results.hedges_g.interactions;
    let _ = writeln!(
        md,
        "\nHedges' g of interactions (this study | paper): baseline vs Patient High-arousal \
         {} | {:+.2}; baseline vs Impatient Low-arousal {} | {:+.2}; Patient High-arousal vs \
         Impatient Low-arousal {} | {:+.2}.",
        g_text(g.baseline_vs_patient_high_arousal),
        PAPER_G_INTERACTIONS[0],
        g_text(g.baseline_vs_impatient_low_arousal),
        PAPER_G_INTERACTIONS[1],
        g_text(g.patient_high_arousal_vs_impatient_low_arousal),
        PAPER_G_INTERACTIONS[2],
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
/// run's figures: one paragraph per gap, in the order the report prints
/// them.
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
    let aborted_by = aborted_by_model(results);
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
    let (same, other) = directions(c);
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

/// How many negotiations were aborted, by the acceptance model of their
/// participant, in order of first appearance.
fn aborted_by_model(results: &StudyResults) -> Vec<(&str, usize)> {
    let mut aborted_by: Vec<(&str, usize)> = Vec::new();
    for r in results
        .negotiations
        .iter()
        .filter(|r| r.outcome == Outcome::Aborted)
    {
        let model = results
            .participant_records
            .get(r.participant)
            .map_or("?", |p| p.acceptance.as_str());
        match aborted_by.iter_mut().find(|(m, _)| *m == model) {
            Some((_, n)) => *n += 1,
            None => aborted_by.push((model, 1)),
        }
    }
    aborted_by
}

/// The measures on which Impatient Low-arousal differs from Patient
/// High-arousal in the paper's direction, and those on which it differs the
/// other way.
fn directions(c: &Conditions) -> (Vec<&'static str>, Vec<&'static str>) {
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
    (same, other)
}
