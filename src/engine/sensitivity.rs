//! Sensitivity: a scenario's experiments run again under other readings of
//! the paper's open choices, and what each reading does to each finding.
//!
//! A scenario lists its readings as `[[variant]]` tables:
//!
//! ```toml
//! [[variant]]
//! name = "gamma-0.99"
//! choice = "the discount"
//! set = { "pretrain.ddpg.gamma" = 0.99 }
//! ```
//!
//! Each key of `set` is the path of one field of the section of an
//! experiment that varies ([`Experiment::VARIES`]: `mood-experiment`,
//! `pretrain`, `study` and `crowd` among the built-in ones), its value the
//! field's new value (a table replaces the whole sub-table). The networks
//! are the scenario's own, trained once; a variant runs again only the
//! experiments its changes reach (a changed `pretrain` reaches the study
//! and the crowd, which read its policy: [`Experiment::READS`]) and takes
//! the others' findings from the scenario's own run. Its files go to `variants/<name>/`; the
//! run writes `sensitivity.json`, `sensitivity.png` and a section of the
//! report with one row per reading.

use crate::error::{SettingError, refuse};
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

#[cfg(doc)]
use crate::engine::experiment::Experiment;
use crate::engine::experiment::{Cell, Keyed, Registry};
use crate::engine::scenario::LoadedScenario;

/// One `[[variant]]` of a scenario.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantSpec {
    /// Unique name (its folder under `variants/`).
    pub name: String,
    /// The open choice it reads otherwise (rows of one choice are grouped).
    pub choice: String,
    /// What it changes, for the report.
    #[serde(default)]
    pub description: String,
    /// Field paths and their values.
    pub set: toml::Table,
}

/// A variant made into a scenario of its own.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Its spec.
    pub spec: VariantSpec,
    /// The scenario with its changes (no variants, recording or NICO sink
    /// of its own).
    pub loaded: LoadedScenario,
    /// The sections that differ from the scenario's.
    pub changed: Vec<&'static str>,
}

impl Variant {
    /// Whether the experiment of section `section`, which reads the
    /// outputs of the sections `reads`, must run again.
    pub fn reruns(&self, section: &str, reads: &[&str]) -> bool {
        self.changed
            .iter()
            .any(|c| *c == section || reads.contains(c))
    }
}

/// Builds every variant of `loaded` (its text with each variant's changes),
/// checking names and paths; errors name the scenario, the variant and the
/// key.
pub(crate) fn variants(loaded: &LoadedScenario) -> Result<Vec<Variant>> {
    let specs = &loaded.scenario.variants;
    if specs.is_empty() {
        return Ok(Vec::new());
    }
    let source = loaded.source.display();
    let base: toml::Table =
        toml::from_str(&loaded.text).with_context(|| format!("{source}: invalid scenario"))?;
    let mut out: Vec<Variant> = Vec::with_capacity(specs.len());
    for spec in specs {
        let at = format!("{source}: variant `{}`", spec.name);
        if spec.name.is_empty()
            || !spec
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
            || spec.name.starts_with('.')
        {
            bail!(
                "{source}: field `variant.name` = {:?}: must be non-empty letters, digits, \
                 `-`, `_` or `.`, not starting with `.`",
                spec.name
            );
        }
        if out.iter().any(|v| v.spec.name == spec.name) {
            bail!("{at}: field `name`: the name is used twice");
        }
        if spec.set.is_empty() {
            bail!("{at}: field `set` is empty: a variant must change something");
        }
        let mut table = base.clone();
        table.remove("variant");
        table.remove("recording");
        if let Some(toml::Value::Table(nico)) = table.get_mut("nico") {
            nico.remove("sink");
        }
        let varies = varying(&loaded.registry);
        for (key, value) in &spec.set {
            set_path(&mut table, key, value.clone(), &varies)
                .with_context(|| format!("{at}: field `set.{key:?}`"))?;
        }
        let changed = varies
            .iter()
            .copied()
            .filter(|s| table.get(*s) != base.get(*s))
            .collect();
        // Errors of the variant's sections name it.
        let source = std::path::PathBuf::from(format!(
            "{} (variant `{}`)",
            loaded.source.display(),
            spec.name
        ));
        let varied =
            LoadedScenario::from_table(table, &source, &loaded.dir, &loaded.text, &loaded.registry)
                .with_context(|| format!("{at}: the scenario with its changes is invalid"))?;
        out.push(Variant {
            spec: spec.clone(),
            loaded: varied,
            changed,
        });
    }
    Ok(out)
}

/// The sections of `registry`'s experiments that a variant may change.
pub fn varying(registry: &Registry) -> Vec<&'static str> {
    registry
        .entries()
        .iter()
        .filter(|e| e.varies())
        .map(|e| e.section())
        .collect()
}

/// Sets `table[path]` (dots separate the keys) to `value`, in a section
/// the scenario has, of one of `sections`.
pub fn set_path(
    table: &mut toml::Table,
    path: &str,
    value: toml::Value,
    sections: &[&str],
) -> Result<(), SettingError> {
    let keys: Vec<&str> = path.split('.').collect();
    if keys.iter().any(|k| k.is_empty()) {
        refuse!(path, "an empty key in the path");
    }
    let section = keys[0];
    if !sections.contains(&section) {
        refuse!(
            path,
            "a variant changes the experiments only: the path must start with one of {}",
            sections
                .iter()
                .map(|s| format!("`{s}`"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if keys.len() < 2 {
        refuse!(path, "name a field of `{section}`, not the whole section");
    }
    let mut at = match table.get_mut(section) {
        Some(toml::Value::Table(t)) => t,
        _ => refuse!(path, "the scenario has no `[{section}]` section"),
    };
    for key in &keys[1..keys.len() - 1] {
        at = match at
            .entry((*key).to_owned())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        {
            toml::Value::Table(t) => t,
            _ => refuse!(path, "`{key}` is not a table"),
        };
    }
    at.insert(keys[keys.len() - 1].to_owned(), value);
    Ok(())
}

/// A value of a `set` table as the report shows it.
pub fn value_text(value: &toml::Value) -> String {
    match value {
        toml::Value::String(s) => format!("{s:?}"),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(f) => f.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::Datetime(d) => d.to_string(),
        toml::Value::Array(a) => format!(
            "[{}]",
            a.iter().map(value_text).collect::<Vec<_>>().join(", ")
        ),
        toml::Value::Table(t) => format!(
            "{{ {} }}",
            t.iter()
                .map(|(k, v)| format!("{k} = {}", value_text(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The low, middle and high value of a set of figures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// Smallest.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (`None` when there are none).
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Spread> {
        let v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        Some(Spread {
            median: affcore_components::stats::median(&v).ok()?,
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

/// A count out of a number of runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Tally {
    /// Runs where it holds.
    pub holds: usize,
    /// Runs that could tell.
    pub of: usize,
}

impl Tally {
    /// The share of runs where it holds (none when no run could tell).
    pub fn share(self) -> Option<f64> {
        (self.of > 0).then(|| self.holds as f64 / self.of as f64)
    }
}

impl std::fmt::Display for Tally {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.holds, self.of)
    }
}

/// What one reading gives.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Reading {
    /// The variant (`default` for the scenario as written).
    pub variant: String,
    /// The open choice.
    pub choice: String,
    /// What it changes.
    pub set: Vec<String>,
    /// What it says it is.
    pub description: String,
    /// The experiments it ran again (the others' findings are the
    /// default's).
    pub reran: Vec<String>,
    /// Each varying experiment's findings, under its section's key.
    #[serde(flatten)]
    pub findings: Keyed,
}

impl Reading {
    /// The row of the scenario as written, before its experiments fill it.
    pub fn default_run() -> Reading {
        Reading {
            variant: "default".to_owned(),
            choice: "(the scenario as written)".to_owned(),
            set: Vec::new(),
            description: String::new(),
            reran: Vec::new(),
            findings: Keyed::default(),
        }
    }

    /// The row of `variant` before it runs: the default's findings, which
    /// the experiments it runs again replace.
    pub fn for_variant(&self, variant: &VariantSpec) -> Reading {
        Reading {
            variant: variant.name.clone(),
            choice: variant.choice.clone(),
            set: variant
                .set
                .iter()
                .map(|(key, value)| format!("{key} = {}", value_text(value)))
                .collect(),
            description: variant.description.clone(),
            reran: Vec::new(),
            ..self.clone()
        }
    }
}

/// A spread as a table shows it: the median, and the range when the runs
/// differ (`-` for none).
pub fn spread_text(s: Option<Spread>, digits: usize) -> String {
    match s {
        Some(s) if s.min == s.max => format!("{:.digits$}", s.median),
        Some(s) => format!(
            "{:.digits$} ({:.digits$} .. {:.digits$})",
            s.median, s.min, s.max
        ),
        None => "-".to_owned(),
    }
}

/// `yes`, `no`, or `-` where a reading cannot tell.
pub fn yes_no(v: Option<bool>) -> &'static str {
    match v {
        Some(true) => "yes",
        Some(false) => "no",
        None => "-",
    }
}

/// A tally's figure cell: its share and count.
pub fn tally_cell(t: Tally) -> Cell {
    Cell {
        share: t.share(),
        text: t.to_string(),
    }
}

/// The report's section: one row per reading, grouped by choice, then each
/// varying experiment's own tables.
pub(crate) fn report_section(registry: &Registry, rows: &[Reading]) -> Result<String> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Sensitivity: the open choices and what each does to each finding\n\n\
         Each row runs the scenario's experiments again with the changes shown, on the \
         same networks; an experiment the change does not reach keeps the default's \
         findings (\"reran\" lists those run again). Every variant's files are in \
         `variants/<name>/`; all figures in `sensitivity.json`, the tallies in \
         `sensitivity.png`.\n"
    );
    let experiments: Vec<_> = registry.entries().iter().filter(|e| e.varies()).collect();
    let columns: Vec<&str> = experiments
        .iter()
        .flat_map(|e| e.columns().iter().copied())
        .collect();
    let _ = write!(md, "| choice | reading | changes | reran |");
    for c in &columns {
        let _ = write!(md, " {c} |");
    }
    let _ = writeln!(md);
    let _ = writeln!(md, "|---|---|---|---|{}", "---|".repeat(columns.len()));
    for r in rows {
        let mut cells = Vec::with_capacity(columns.len());
        for e in &experiments {
            cells.extend(e.cells(&r.findings)?);
        }
        let _ = write!(
            md,
            "| {} | {} | {} | {} |",
            r.choice,
            r.variant,
            if r.set.is_empty() {
                "-".to_owned()
            } else {
                r.set.join("; ")
            },
            if r.reran.is_empty() {
                "-".to_owned()
            } else {
                r.reran.join(", ")
            },
        );
        for c in cells {
            let _ = write!(md, " {c} |");
        }
        let _ = writeln!(md);
    }
    let named: Vec<(&str, &Keyed)> = rows
        .iter()
        .map(|r| (r.variant.as_str(), &r.findings))
        .collect();
    for e in &experiments {
        e.tables(&named, &mut md)?;
    }
    Ok(md)
}

/// The columns of the figure and each row's cells: each varying
/// experiment's columns where some reading has its findings.
fn figure_cells(registry: &Registry, rows: &[Reading]) -> Result<(Vec<String>, Vec<Vec<Cell>>)> {
    let mut columns: Vec<String> = Vec::new();
    let mut cells: Vec<Vec<Cell>> = rows.iter().map(|_| Vec::new()).collect();
    for e in registry.entries().iter().filter(|e| e.varies()) {
        if !rows.iter().any(|r| r.findings.contains(e.section())) {
            continue;
        }
        let own = e.figure_columns();
        for (row, r) in cells.iter_mut().zip(rows) {
            match e.figure_cells(&r.findings)? {
                Some(c) => row.extend(c),
                None => row.extend(own.iter().map(|_| Cell::none())),
            }
        }
        columns.extend(own);
    }
    Ok((columns, cells))
}

/// `sensitivity.png`: a grid of readings (rows) by findings (columns),
/// each cell shaded by how often the paper's finding holds (white: never,
/// dark green: always) and labelled with the count.
pub(crate) fn figure(path: &Path, registry: &Registry, rows: &[Reading]) -> Result<()> {
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let (columns, cells) = figure_cells(registry, rows)?;
    let cell_w = 92i32;
    let cell_h = 30i32;
    let left = 260i32;
    let top = 190i32;
    let width = (left + cell_w * columns.len() as i32 + 20) as u32;
    let height = (top + cell_h * rows.len() as i32 + 50) as u32;
    crate::io::plots::figure(path, (width.max(600), height), |root| {
        let err = crate::io::plots::plot_err;
        root.draw(&Text::new(
            "How often each of the paper's findings holds, per reading",
            (10, 10),
            ("sans-serif", 18),
        ))
        .map_err(err)?;
        for (k, name) in columns.iter().enumerate() {
            let x = left + cell_w * k as i32 + cell_w / 2;
            let style = ("sans-serif", 12)
                .into_font()
                .transform(FontTransform::Rotate270)
                .into_text_style(root)
                .pos(Pos::new(HPos::Left, VPos::Center));
            root.draw(&Text::new(name.clone(), (x, top - 6), style))
                .map_err(err)?;
        }
        for (i, (row, r)) in cells.iter().zip(rows).enumerate() {
            let y = top + cell_h * i as i32;
            let label = ("sans-serif", 13)
                .into_text_style(root)
                .pos(Pos::new(HPos::Right, VPos::Center));
            root.draw(&Text::new(
                r.variant.clone(),
                (left - 8, y + cell_h / 2),
                label,
            ))
            .map_err(err)?;
            for (k, cell) in row.iter().enumerate() {
                let x = left + cell_w * k as i32;
                let fill = match cell.share {
                    // White to dark green.
                    Some(s) => RGBColor(
                        (255.0 - 255.0 * s) as u8,
                        (255.0 - 155.0 * s) as u8,
                        (255.0 - 200.0 * s) as u8,
                    ),
                    None => RGBColor(230, 230, 230),
                };
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell_w - 2, y + cell_h - 2)],
                    fill.filled(),
                ))
                .map_err(err)?;
                let ink = if cell.share.unwrap_or(0.0) > 0.6 {
                    WHITE
                } else {
                    BLACK
                };
                let text = ("sans-serif", 13)
                    .into_font()
                    .color(&ink)
                    .pos(Pos::new(HPos::Center, VPos::Center));
                root.draw(&Text::new(
                    cell.text.clone(),
                    (x + cell_w / 2 - 1, y + cell_h / 2 - 1),
                    text,
                ))
                .map_err(err)?;
            }
        }
        Ok(())
    })
}
