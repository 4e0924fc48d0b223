//! The pre-training's results as `results.json`, its report section, its
//! figures and files.

use anyhow::Result;
use serde::{Deserialize, Serialize};

use crate::learning::ddpg::Ddpg;

use super::{EpisodeStats, Evaluation, Replication, Sensitivity, moving_average, smoothing};

/// `results.json` of a pre-training run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PretrainResults {
    /// The trained policy on fresh episodes without noise.
    #[serde(rename = "final")]
    pub final_: Evaluation,
    /// The fixed-increment baseline on the same episodes.
    pub baseline: Evaluation,
    /// The baseline's increment.
    pub baseline_step: f64,
    /// How the trained policy's update responds to its state, on the
    /// states of the evaluation episodes.
    pub sensitivity: Sensitivity,
    /// Start states: perceived, random.
    pub start_states: [usize; 2],
    /// DDPG updates done.
    pub updates: usize,
    /// The saved policy, loaded back, negotiating in sessions in the World.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sessions: Option<crate::engine::sessions::SessionFigures>,
    /// The main policy's figures as a replication's (seed: the run's
    /// pre-training seed), then each further replication's.
    pub replications: Vec<Replication>,
    /// The policies pre-trained with the personalities' cores, on the
    /// main policy's seed (`pretrain.personalities`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub personalities: Vec<PersonalPolicy>,
    /// One entry per training episode.
    pub curve: Vec<EpisodeStats>,
}

/// A policy pre-trained with a personality's cores.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PersonalPolicy {
    /// The personality's condition.
    pub condition: String,
    /// Its file, beside the main policy's.
    pub file: String,
    /// DDPG updates done.
    pub updates: usize,
    /// Its figures, evaluated on the main policy's evaluation episodes
    /// with its own cores in the robot.
    pub figures: Replication,
    /// The same personality's policy pre-trained on each replication's
    /// seed (in the order of `replications` after the main policy).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub replications: Vec<Replication>,
}

/// The report section.
pub fn report_section(r: &PretrainResults, episodes: usize) -> String {
    use std::fmt::Write as _;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Pre-training the negotiation policy\n\n\
         DDPG (actor 4-50-1, critic 4-50 + 1-50 -> 10 -> 1) on {episodes} offline episodes \
         of the paper's stochastic acceptance model, start states from {} perceived \
         Perception-GWR winners and {} random samples, {} learning updates. Evaluation on \
         fresh episodes without exploration noise; the baseline raises the participant's \
         share by {:.0} points after every rejection, on the same episodes.\n",
        r.start_states[0],
        r.start_states[1],
        r.updates,
        100.0 * r.baseline_step
    );
    let _ = writeln!(
        md,
        "| policy | mean final offer (participant share) | mean rounds | acceptance rate | mean robot payoff |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for (name, e) in [("trained", &r.final_), ("baseline", &r.baseline)] {
        let _ = writeln!(
            md,
            "| {name} | {:.3} | {:.2} | {:.3} | {:.3} |",
            e.mean_offer, e.mean_rounds, e.acceptance_rate, e.mean_payoff
        );
    }
    if let Some(s) = &r.sessions {
        let _ = writeln!(
            md,
            "| trained, in {} sessions in the World | {:.3} | {:.2} | {:.3} | {:.3} |",
            s.sessions, s.mean_offer, s.mean_rounds, s.acceptance_rate, s.mean_payoff
        );
        let _ = writeln!(
            md,
            "\nThe last row: the saved policy loaded back from `policy.safetensors` and \
             negotiating with simulated participants in the World, its state the robot's \
             mood as perception, memory and mood made it from each participant's reaction \
             ({} offers as entities).",
            s.offers
        );
    }
    if r.replications.len() > 1 {
        replications_section(&mut md, &r.replications);
    }
    if !r.personalities.is_empty() {
        personalities_section(&mut md, r);
    }
    let v = &r.sensitivity;
    let _ = writeln!(
        md,
        "\nOn the {} states the trained policy meets in evaluation its offer update averages \
         {:+.2} points; it changes by {:+.2} points per unit of mood arousal, {:+.2} per unit \
         of mood valence and {:+.2} per unit of the participant's share already offered \
         (mean slopes by central differences).",
        v.states, v.mean_update, v.arousal, v.valence, v.offer
    );
    let _ = writeln!(
        md,
        "\nThe paper's model converged to offering 40-60 % of the points in about 10 \
         rounds. Here the trained policy's final offers average {:.0} % ({}), in {:.1} \
         rounds ({}). `learning.png` shows the average number of negotiation rounds and the \
         average reward per episode (moving averages over {} episodes).",
        100.0 * r.final_.mean_offer,
        if (0.4..=0.6).contains(&r.final_.mean_offer) {
            "inside the paper's range"
        } else {
            "outside the paper's range"
        },
        r.final_.mean_rounds,
        if r.final_.mean_rounds <= 10.0 {
            "no more than the paper's"
        } else {
            "more than the paper's"
        },
        smoothing(episodes)
    );
    md
}

pub(super) fn personalities_section(md: &mut String, r: &PretrainResults) {
    use std::fmt::Write as _;
    let _ = writeln!(
        md,
        "\nOne policy per personality: each pre-trained from the main policy's seed (the same \
         start states, episodes, initial weights and noise), the robot in every episode \
         carrying that personality's cores, so its mood and the mood's reward are the \
         personality's; evaluated on the same episodes with the same robot.\n"
    );
    let _ = writeln!(
        md,
        "| policy | final offer | final rounds | acceptance | rounds, last training episodes | \
         points per unit of arousal | per unit of valence | file |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    let main = r.replications.first();
    let rows = main
        .map(|m| ("no-core (the main policy)", m, "policy.safetensors"))
        .into_iter()
        .chain(
            r.personalities
                .iter()
                .map(|p| (p.condition.as_str(), &p.figures, p.file.as_str())),
        );
    for (name, f, file) in rows {
        let _ = writeln!(
            md,
            "| {name} | {:.3} | {:.2} | {:.3} | {:.2} | {:+.2} | {:+.2} | `{file}` |",
            f.final_.mean_offer,
            f.final_.mean_rounds,
            f.final_.acceptance_rate,
            f.rounds_last,
            f.sensitivity.arousal,
            f.sensitivity.valence
        );
    }
    let seeds = r.replications.len();
    if seeds < 2
        || r.personalities
            .iter()
            .any(|p| p.replications.len() + 1 != seeds)
    {
        return;
    }
    // Each policy's figures on every seed: the main policy's, then each
    // personality's.
    let mut policies: Vec<(&str, Vec<&Replication>)> =
        vec![("no-core", r.replications.iter().collect())];
    for p in &r.personalities {
        policies.push((
            p.condition.as_str(),
            std::iter::once(&p.figures).chain(&p.replications).collect(),
        ));
    }
    let _ = writeln!(
        md,
        "\nThe personalities' policies against each other over the {seeds} pre-training seeds \
         (each pair pre-trained from one seed, so its difference is paired by seed): the \
         second's figure minus the first's, mean [95 % t interval over seeds], and on how many \
         seeds it is positive.\n"
    );
    let _ = writeln!(
        md,
        "| policies | mean update (points) | final offer (points) | final rounds |"
    );
    let _ = writeln!(md, "|---|---|---|---|");
    let figures: [ReplicationFigure; 3] = [
        |f| f.sensitivity.mean_update,
        |f| 100.0 * f.final_.mean_offer,
        |f| f.final_.mean_rounds,
    ];
    for (i, (a, fa)) in policies.iter().enumerate() {
        for (b, fb) in &policies[i + 1..] {
            let cells: Vec<String> = figures
                .iter()
                .map(|figure| {
                    let d: Vec<f64> = fa
                        .iter()
                        .zip(fb)
                        .map(|(x, y)| figure(y) - figure(x))
                        .collect();
                    let up = d.iter().filter(|&&v| v > 0.0).count();
                    match affcore_components::stats::paired_difference(&d) {
                        Ok(p) => format!(
                            "{:+.2} [{:+.2}, {:+.2}], {up} of {}",
                            p.mean,
                            p.low,
                            p.high,
                            d.len()
                        ),
                        Err(_) => "-".to_owned(),
                    }
                })
                .collect();
            let _ = writeln!(md, "| {b} minus {a} | {} |", cells.join(" | "));
        }
    }
}

pub(super) fn replications_section(md: &mut String, reps: &[Replication]) {
    use std::fmt::Write as _;
    let spread = |f: ReplicationFigure| {
        let mut v: Vec<f64> = reps.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        (v[0], v[v.len() / 2], v[v.len() - 1])
    };
    let _ = writeln!(
        md,
        "\nAcross {} seeds (this policy and {} more, each with its own start states, \
         episodes and initial weights):\n",
        reps.len(),
        reps.len() - 1
    );
    let _ = writeln!(md, "| figure | min | median | max |");
    let _ = writeln!(md, "|---|---|---|---|");
    let rows: [(&str, ReplicationFigure); 7] = [
        ("final offer (participant share)", |r| r.final_.mean_offer),
        ("final rounds", |r| r.final_.mean_rounds),
        ("rounds, first training episodes", |r| r.rounds_first),
        ("rounds, last training episodes", |r| r.rounds_last),
        ("update per unit of arousal (points)", |r| {
            r.sensitivity.arousal
        }),
        ("update per unit of valence (points)", |r| {
            r.sensitivity.valence
        }),
        ("update per unit of the share offered (points)", |r| {
            r.sensitivity.offer
        }),
    ];
    for (name, f) in rows {
        let (lo, mid, hi) = spread(f);
        let _ = writeln!(md, "| {name} | {lo:.3} | {mid:.3} | {hi:.3} |");
    }
    let _ = writeln!(
        md,
        "\n{} of {} learn what the paper describes (negotiations per episode falling, to at \
         most 11 rounds, final offers of 40-60 %).",
        reps.iter().filter(|r| r.as_the_paper()).count(),
        reps.len()
    );
}

/// Writes the pre-training outputs into `out`: `policy.safetensors`,
/// `results.json`, `learning.png`.
pub(crate) fn write_outputs(
    out: &std::path::Path,
    r: &PretrainResults,
    ddpg: &Ddpg,
    max_step: f64,
) -> Result<()> {
    use crate::io::plots::{Line, figure, line_chart};
    crate::learning::policy_file::save(&ddpg.actor, max_step, &out.join("policy.safetensors"))?;
    let path = out.join("results.json");
    crate::io::output::write_json(&path, r)?;
    let width = smoothing(r.curve.len());
    figure(&out.join("learning.png"), (1200, 520), |root| {
        let areas = root.split_evenly((1, 2));
        line_chart(
            &areas[0],
            "Average negotiations per episode",
            ("episode", "rounds"),
            &[Line {
                label: "rounds (moving average)",
                points: moving_average(&r.curve, width, |e| e.rounds as f64),
                colour: 5,
            }],
            &[],
            None,
        )?;
        line_chart(
            &areas[1],
            "Average reward per episode",
            ("episode", "reward"),
            &[Line {
                label: "reward (moving average)",
                points: moving_average(&r.curve, width, |e| e.reward),
                colour: 4,
            }],
            &[],
            None,
        )
    })
}

/// One figure of a replication, for the spread table.
pub(super) type ReplicationFigure = fn(&Replication) -> f64;
