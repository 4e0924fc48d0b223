//! The study's files: `results.json`, `negotiations.csv` and the figures.

use std::path::Path;

use anyhow::{Context, Result};

use std::fmt::Write as _;

use affcore_components::negotiation::Outcome;

use super::{
    EffectSizes, Effects, NegotiationRecord, PAPER_G_INTERACTIONS, StudyCondition, StudyResults,
    paper_implied_g_interactions,
};
use crate::io::output::write_atomic;

/// Writes `results.json`, `negotiations.csv` and the figures into `out`.
pub(crate) fn write_outputs(out: &Path, results: &StudyResults) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let path = out.join("results.json");
    crate::io::output::write_json(&path, results)?;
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

/// `offer_trajectories.png`: one panel per condition, every negotiation's
/// offers round by round (coloured by its outcome) and the mean of those
/// still negotiating.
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
            chart
                .draw_series(LineSeries::new(
                    mean_offers(&records, most),
                    colour(0).stroke_width(3),
                ))
                .map_err(plot_err)?
                .label("mean of those still negotiating")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour(0).stroke_width(3))
                });
            // The outcomes' colours, in the first panel, as legend entries
            // of no data.
            let outcomes = if k == 0 {
                &[(5, "accepted"), (4, "aborted after 20 rejections")][..]
            } else {
                &[]
            };
            for &(c, label) in outcomes {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        Vec::<(f64, f64)>::new(),
                        colour(c),
                    )))
                    .map_err(plot_err)?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour(c).stroke_width(2))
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

/// The mean offer of each round over the negotiations that reached it.
fn mean_offers(records: &[&NegotiationRecord], most: usize) -> Vec<(f64, f64)> {
    (0..most)
        .filter_map(|i| {
            let at: Vec<f64> = records
                .iter()
                .filter_map(|r| r.offers.get(i))
                .copied()
                .collect();
            (!at.is_empty()).then(|| ((i + 1) as f64, at.iter().sum::<f64>() / at.len() as f64))
        })
        .collect()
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
