//! The experiment's report section and files: `results.json`,
//! `mood_samples.csv` and the figures.

use affcore_components::affective_core::{CoreCondition, SocialConditioning, TimePerception};
use affcore_gwr::Real;
use anyhow::{Context, Result};

use super::analysis::{Comparison, MoodResults, Replications, findings, p_text};
use super::{ExperimentNetworks, MoodCarryover, MoodExperimentSpec, MoodRun, MoodSample, Sampling};
use crate::io::output::write_atomic;
use crate::io::plots::{Line, box_plots, figure, line_chart};
use std::fmt::Write as _;
use std::path::Path;

/// The paper's table (U as the paper reports it, the smaller of the two U
/// statistics; p, with "<<0.05" as 0.0): arousal U, p, valence U, p.
pub const PAPER_TABLE: [(&str, f64, f64, f64, f64); 8] = [
    ("excitatory", 317.0, 0.0, 793.5, 0.952),
    ("inhibitory", 500.5, 0.0, 709.0, 0.384),
    ("patient", 703.0, 0.352, 559.0, 0.02),
    ("impatient", 186.0, 0.0, 211.0, 0.0),
    ("patient-excitatory", 488.0, 0.0, 766.5, 0.748),
    ("patient-inhibitory", 412.5, 0.0, 694.5, 0.312),
    ("impatient-excitatory", 674.5, 0.23, 251.0, 0.0),
    ("impatient-inhibitory", 57.5, 0.0, 52.5, 0.0),
];

fn paper_p(p: f64) -> String {
    if p == 0.0 {
        "<<0.05".to_owned()
    } else {
        format!("{p}")
    }
}

/// The tallies over the replications: each finding, the significance
/// pattern, each condition.
fn replications_section(md: &mut String, results: &MoodResults, r: &Replications) {
    let _ = writeln!(
        md,
        "\n### Across {} replications\n\nThe same experiment with {} other sets of \
         clips ({}; the networks unchanged): how often each \
         finding holds, and how often each condition differs from No Core (p < 0.05). \
         A finding that holds in one run but rarely across replications rests on the \
         clips, not on the cores.\n",
        r.count,
        r.count - 1,
        match results.source {
            crate::experiments::media::StimulusSource::Generated => {
                "other people, targets and noise"
            }
            crate::experiments::media::StimulusSource::Media => {
                "other draws and orders of the held-out recorded clips, and other gaps"
            }
        }
    );
    let _ = writeln!(md, "| finding | holds in |");
    let _ = writeln!(md, "|---|---|");
    for f in &r.findings {
        let _ = writeln!(md, "| {} | {} of {} |", f.claim, f.holds, r.count);
    }
    let mut patterns = r.pattern_matches.clone();
    patterns.sort_unstable();
    if let (Some(lo), Some(hi)) = (patterns.first(), patterns.last()) {
        let _ = writeln!(
            md,
            "\nThe paper's significance pattern (which of its 16 cells have p < 0.05): \
             matched in {lo} to {hi} cells over the {} runs (median {}); in at least 14 \
             of 16 in {} of {}.",
            r.count,
            patterns[patterns.len() / 2],
            patterns.iter().filter(|m| **m >= 14).count(),
            r.count
        );
    }
    let _ = writeln!(md, "\n| condition | arousal differs | valence differs |");
    let _ = writeln!(md, "|---|---|---|");
    for c in &r.conditions {
        let _ = writeln!(
            md,
            "| {} | {} of {} | {} of {} |",
            c.name, c.arousal, r.count, c.valence, r.count
        );
    }
}

/// The report section: how the moods were sampled, the table beside the
/// paper's, a line per finding and the notes after them.
pub fn report_section(results: &MoodResults) -> String {
    let mut md = String::new();
    let n = results.samples_per_condition as f64;
    let _ = writeln!(
        md,
        "\n## Mood formation under affective core influence\n\n\
         {} {} clips of {} chunks (500 ms each), each a new person, shown to nine \
         robots, one per core condition; mood {} and sampled {} ({} samples per condition). \
         Two-sided Mann-Whitney U of each condition's mood against No Core's. `U` is the \
         condition's U (above {:.0} = n1 n2 / 2: the condition's mood tends higher); \
         `U min` is the smaller of the two U statistics, which is what the paper's table \
         reports. Δ is the mean change of the mood over an interaction (last chunk minus \
         first).\n",
        results.clips,
        match results.source {
            crate::experiments::media::StimulusSource::Generated => "generated",
            crate::experiments::media::StimulusSource::Media => {
                "held-out recorded (MCCNN-perceived)"
            }
        },
        results.chunks,
        match results.mood {
            MoodCarryover::Continuous => "carried over from clip to clip",
            MoodCarryover::PerClip => "fresh for every clip",
        },
        match results.sampling {
            Sampling::ClipEnd => "at the end of each clip",
            Sampling::EveryChunk => "after every chunk",
        },
        results.samples_per_condition,
        n * n / 2.0,
    );
    conditions_table(&mut md, results);
    let _ = writeln!(md, "\n### What this run shows (alpha = 0.05)\n");
    for f in findings(results) {
        let verdict = if f.holds {
            "reproduced"
        } else {
            "not reproduced"
        };
        let _ = writeln!(
            md,
            "- {}: **{verdict}** ({}).",
            capitalised(&f.claim),
            f.detail
        );
    }
    let _ = writeln!(
        md,
        "\nThe significance pattern at p < 0.05 matches the paper's table in {} of its 16 \
         cells.",
        results.pattern_matches
    );
    if let Some(r) = &results.replications {
        replications_section(&mut md, results, r);
    }
    let _ = writeln!(
        md,
        "\nFigures: `mood_arousal.png`, `mood_valence.png` (box plots per condition, the \
         paper's figures of arousal and valence), `mood_over_interaction.png` (mean mood per \
         chunk of a clip), `time_perception.png` (decay curves and the learned prototypes), \
         `social_conditioning.png` (the learned prototypes). Every mood sample the tests \
         used is in `mood_samples.csv`."
    );
    md
}

/// The table: a row per condition, this run's medians, U statistics and
/// p-values beside the paper's, and the mean change over an interaction.
fn conditions_table(md: &mut String, results: &MoodResults) {
    let n = results.samples_per_condition as f64;
    let _ = writeln!(
        md,
        "| condition | median A | U A | U min A | p A | paper U A | paper p A | median V | U V | U min V | p V | paper U V | paper p V | Δ A | Δ V |"
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for c in &results.conditions {
        let paper = PAPER_TABLE.iter().find(|p| p.0 == c.name);
        let side = |s: &Comparison| match (s.u, s.p) {
            (Some(u), Some(p)) => (
                format!("{u:.1}"),
                format!("{:.1}", u.min(n * n - u)),
                p_text(p),
            ),
            _ => ("".into(), "".into(), "".into()),
        };
        let (ua, ma, pa) = side(&c.arousal);
        let (uv, mv, pv) = side(&c.valence);
        let (pua, ppa, puv, ppv) = paper.map_or(Default::default(), |p| {
            (
                format!("{}", p.1),
                paper_p(p.2),
                format!("{}", p.3),
                paper_p(p.4),
            )
        });
        let _ = writeln!(
            md,
            "| {} | {:.3} | {ua} | {ma} | {pa} | {pua} | {ppa} | {:.3} | {uv} | {mv} | {pv} | {puv} | {ppv} | {:+.4} | {:+.4} |",
            c.name,
            c.arousal.median,
            c.valence.median,
            c.arousal.change_over_interaction,
            c.valence.change_over_interaction
        );
    }
}

fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    chars
        .next()
        .map_or_else(String::new, |c| c.to_uppercase().chain(chars).collect())
}

/// Short labels for figure axes.
fn short(c: &CoreCondition) -> String {
    let t = c.time_perception.map(|t| match t {
        TimePerception::Patient => "pat",
        TimePerception::Impatient => "imp",
    });
    let s = c.social_conditioning.map(|s| match s {
        SocialConditioning::Excitatory => "exc",
        SocialConditioning::Inhibitory => "inh",
    });
    match (t, s) {
        (None, None) => "no core".to_owned(),
        (Some(t), None) => t.to_owned(),
        (None, Some(s)) => s.to_owned(),
        (Some(t), Some(s)) => format!("{t}+{s}"),
    }
}

/// Writes `results.json`, `mood_samples.csv` and the figures of the main
/// run into `out`.
pub(crate) fn write_outputs<F: Real>(
    out: &std::path::Path,
    spec: &MoodExperimentSpec,
    run: &MoodRun,
    results: &MoodResults,
    networks: &ExperimentNetworks<F>,
) -> Result<()> {
    let samples = run.samples(spec.sampling);
    let path = out.join("results.json");
    crate::io::output::write_json(&path, results)?;
    write_samples(out, run, &samples)?;
    let labels: Vec<String> = run.conditions.iter().map(short).collect();
    write_box_plots(out, run, &samples, &labels)?;
    write_mood_over_interaction(out, run, results, &labels)?;
    write_time_perception(out, networks)?;
    write_social_conditioning(out, networks)
}

/// `mood_samples.csv`: every mood sample the tests use.
fn write_samples(out: &Path, run: &MoodRun, samples: &[MoodSample]) -> Result<()> {
    let mut csv = String::from("condition,clip,chunk,arousal,valence\n");
    for s in samples {
        let _ = writeln!(
            csv,
            "{},{},{},{},{}",
            run.conditions[s.condition].name(),
            s.clip,
            s.chunk,
            s.arousal,
            s.valence
        );
    }
    let path = out.join("mood_samples.csv");
    write_atomic(&path, csv.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))?;

    Ok(())
}

/// The mood's arousal and valence per condition, as box plots.
fn write_box_plots(
    out: &Path,
    run: &MoodRun,
    samples: &[MoodSample],
    labels: &[String],
) -> Result<()> {
    for (v, (file, name)) in [
        ("mood_arousal.png", "arousal"),
        ("mood_valence.png", "valence"),
    ]
    .into_iter()
    .enumerate()
    {
        let groups: Vec<Vec<f64>> = (0..run.conditions.len())
            .map(|k| {
                samples
                    .iter()
                    .filter(|s| s.condition == k)
                    .map(|s| if v == 0 { s.arousal } else { s.valence })
                    .collect()
            })
            .collect();
        box_plots(
            &out.join(file),
            &format!("Mood {name} per affective core condition"),
            &format!("mood {name}"),
            labels,
            &groups,
        )?;
    }

    Ok(())
}

/// The mean mood per chunk of a clip, per condition.
fn write_mood_over_interaction(
    out: &Path,
    run: &MoodRun,
    results: &MoodResults,
    labels: &[String],
) -> Result<()> {
    let per_chunk = |k: usize, v: usize| -> Vec<(f64, f64)> {
        (0..results.chunks)
            .filter_map(|t| {
                let values: Vec<f64> = run
                    .trajectory
                    .iter()
                    .filter(|s| s.condition == k && s.chunk == t)
                    .map(|s| if v == 0 { s.arousal } else { s.valence })
                    .collect();
                (!values.is_empty())
                    .then(|| (t as f64, values.iter().sum::<f64>() / values.len() as f64))
            })
            .collect()
    };
    figure(
        &out.join("mood_over_interaction.png"),
        (1200, 520),
        |root| {
            let areas = root.split_evenly((1, 2));
            for (v, name) in ["arousal", "valence"].into_iter().enumerate() {
                let lines: Vec<Line<'_>> = labels
                    .iter()
                    .enumerate()
                    .map(|(k, l)| Line {
                        label: l,
                        points: per_chunk(k, v),
                        colour: k,
                    })
                    .collect();
                line_chart(
                    &areas[v],
                    &format!("Mean mood {name} over a clip"),
                    ("chunk (500 ms)", name),
                    &lines,
                    &[],
                    None,
                )?;
            }
            Ok(())
        },
    )
}

/// Decay curves and the learned time-perception prototypes (the paper's
/// figure 2).
fn write_time_perception<F: Real>(out: &Path, networks: &ExperimentNetworks<F>) -> Result<()> {
    figure(&out.join("time_perception.png"), (1200, 900), |root| {
        let areas = root.split_evenly((2, 2));
        for (i, t) in TimePerception::ALL.into_iter().enumerate() {
            let curve: Vec<(f64, f64)> = (0..100)
                .map(|s| {
                    (
                        s as f64,
                        affcore_components::affective_core::time_query(t.tau(), s)[0],
                    )
                })
                .collect();
            line_chart(
                &areas[i],
                &format!("{} decay, tau = {}", t.name(), t.tau()),
                ("time step t", "0.5 exp(-tau t)"),
                &[Line {
                    label: "arousal = valence",
                    points: curve.clone(),
                    colour: 5,
                }],
                &[],
                Some((0.0..100.0, 0.0..0.55)),
            )?;
            let core = networks.time_core(t);
            let prototypes: Vec<(f64, f64)> = (0..core.len() as u32)
                .map(|n| (core.weight(n)[0].to_f64(), core.weight(n)[1].to_f64()))
                .collect();
            let trajectory: Vec<(f64, f64)> = curve.iter().map(|&(_, y)| (y, y)).collect();
            line_chart(
                &areas[2 + i],
                &format!("{} core: {} prototypes", t.name(), prototypes.len()),
                ("arousal", "valence"),
                &[Line {
                    label: "decay input",
                    points: trajectory,
                    colour: 8,
                }],
                &[Line {
                    label: "prototypes",
                    points: prototypes,
                    colour: 4,
                }],
                Some((0.0..0.55, 0.0..0.55)),
            )?;
        }
        Ok(())
    })
}

/// The learned social-conditioning prototypes (the paper's figure 3).
fn write_social_conditioning<F: Real>(out: &Path, networks: &ExperimentNetworks<F>) -> Result<()> {
    figure(&out.join("social_conditioning.png"), (1200, 560), |root| {
        let areas = root.split_evenly((1, 2));
        for (i, s) in SocialConditioning::ALL.into_iter().enumerate() {
            let core = networks.social_core(s);
            let prototypes: Vec<(f64, f64)> = (0..core.len() as u32)
                .map(|n| (core.weight(n)[1].to_f64(), core.weight(n)[0].to_f64()))
                .collect();
            let threshold = if i == 0 { 0.3 } else { 0.05 };
            line_chart(
                &areas[i],
                &format!("{} core: {} prototypes", s.name(), prototypes.len()),
                ("valence", "arousal"),
                &[Line {
                    label: if i == 0 { "A = 0.3" } else { "A = 0.05" },
                    points: vec![(-1.0, threshold), (1.0, threshold)],
                    colour: 8,
                }],
                &[Line {
                    label: "prototypes",
                    points: prototypes,
                    colour: 1 + i,
                }],
                Some((-1.05..1.05, -1.05..1.05)),
            )?;
        }
        Ok(())
    })
}
