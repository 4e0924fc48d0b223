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
//! Each key of `set` is the path of one field of an experiment's section
//! (`mood-experiment`, `pretrain`, `study` or `crowd`), its value the
//! field's new value (a table replaces the whole sub-table). The networks
//! are the scenario's own, trained once; a variant runs again only the
//! experiments its changes reach (a changed `pretrain` reaches the study
//! and the crowd, which play its policy) and takes the others' findings
//! from the scenario's own run. Its files go to `variants/<name>/`; the
//! run writes `sensitivity.json`, `sensitivity.png` and a section of the
//! report with one row per reading.

use std::fmt::Write as _;
use std::path::Path;

use affcore_components::stats::PairedDifference;
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use crate::engine::scenario::LoadedScenario;
use crate::experiments::crowd::CrowdResults;
use crate::experiments::mood::MoodResults;
use crate::experiments::pretrain::Replication;
use crate::experiments::study::report::{
    Conditions, PAPER_DIRECTIONS, StudyReplication, paper_directions,
};

/// The sections a variant may change.
pub const SECTIONS: [&str; 4] = ["mood-experiment", "pretrain", "study", "crowd"];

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
    /// Which of [`SECTIONS`] differ from the scenario's.
    pub changed: [bool; 4],
}

impl Variant {
    /// Whether the experiment of section `section` must run again.
    pub fn reruns(&self, section: &str) -> bool {
        let changed = |s: &str| {
            SECTIONS
                .iter()
                .position(|&x| x == s)
                .is_some_and(|i| self.changed[i])
        };
        match section {
            "study" | "crowd" => changed(section) || changed("pretrain"),
            s => changed(s),
        }
    }
}

/// Builds every variant of `loaded` (its text with each variant's changes),
/// checking names and paths; errors name the scenario, the variant and the
/// key.
pub fn variants(loaded: &LoadedScenario) -> Result<Vec<Variant>> {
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
        for (key, value) in &spec.set {
            set_path(&mut table, key, value.clone())
                .with_context(|| format!("{at}: field `set.{key:?}`"))?;
        }
        let changed = SECTIONS.map(|s| table.get(s) != base.get(s));
        let scenario: crate::engine::scenario::Scenario = toml::Value::Table(table)
            .try_into()
            .with_context(|| format!("{at}: the scenario with its changes is invalid"))?;
        out.push(Variant {
            spec: spec.clone(),
            loaded: LoadedScenario {
                // Errors of the variant's sections name it.
                source: std::path::PathBuf::from(format!(
                    "{} (variant `{}`)",
                    loaded.source.display(),
                    spec.name
                )),
                dir: loaded.dir.clone(),
                scenario,
                text: loaded.text.clone(),
            },
            changed,
        });
    }
    Ok(out)
}

/// Sets `table[path]` (dots separate the keys) to `value`, in a section
/// the scenario has.
pub fn set_path(table: &mut toml::Table, path: &str, value: toml::Value) -> Result<()> {
    let keys: Vec<&str> = path.split('.').collect();
    if keys.iter().any(|k| k.is_empty()) {
        bail!("an empty key in the path");
    }
    let section = keys[0];
    if !SECTIONS.contains(&section) {
        bail!(
            "a variant changes the experiments only: the path must start with one of {}",
            SECTIONS.map(|s| format!("`{s}`")).join(", ")
        );
    }
    if keys.len() < 2 {
        bail!("name a field of `{section}`, not the whole section");
    }
    let mut at = match table.get_mut(section) {
        Some(toml::Value::Table(t)) => t,
        _ => bail!("the scenario has no `[{section}]` section"),
    };
    for key in &keys[1..keys.len() - 1] {
        at = match at
            .entry((*key).to_owned())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        {
            toml::Value::Table(t) => t,
            _ => bail!("`{key}` is not a table"),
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
    fn share(self) -> Option<f64> {
        (self.of > 0).then(|| self.holds as f64 / self.of as f64)
    }
}

impl std::fmt::Display for Tally {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.holds, self.of)
    }
}

/// Table III's findings under one reading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MoodFindings {
    /// Cells matching the paper's significance pattern (of 16), over the
    /// runs (the main one and its replications).
    pub pattern_matches: Spread,
    /// Runs with at least 14 of 16 cells.
    pub pattern_14: Tally,
    /// The paper's findings that hold in at least three runs of four (the
    /// issue's bar: 15 of 20), of all of them.
    pub findings_held: Tally,
    /// The paper's findings: in how many runs each holds.
    pub findings: Vec<(String, Tally)>,
}

impl MoodFindings {
    /// From a mood experiment's results.
    pub fn of(results: &MoodResults) -> MoodFindings {
        let (matches, findings): (Vec<usize>, Vec<(String, Tally)>) = match &results.replications {
            Some(r) => (
                r.pattern_matches.clone(),
                r.findings
                    .iter()
                    .map(|f| {
                        (
                            f.claim.clone(),
                            Tally {
                                holds: f.holds,
                                of: r.count,
                            },
                        )
                    })
                    .collect(),
            ),
            None => (
                vec![results.pattern_matches],
                results
                    .findings
                    .iter()
                    .map(|f| {
                        (
                            f.claim.clone(),
                            Tally {
                                holds: usize::from(f.holds),
                                of: 1,
                            },
                        )
                    })
                    .collect(),
            ),
        };
        MoodFindings {
            pattern_matches: Spread::of(matches.iter().map(|&m| m as f64)).unwrap_or(Spread {
                min: 0.0,
                median: 0.0,
                max: 0.0,
            }),
            pattern_14: Tally {
                holds: matches.iter().filter(|&&m| m >= 14).count(),
                of: matches.len(),
            },
            findings_held: Tally {
                holds: findings
                    .iter()
                    .filter(|(_, t)| t.of > 0 && 4 * t.holds >= 3 * t.of)
                    .count(),
                of: findings.len(),
            },
            findings,
        }
    }
}

/// The pre-training's findings under one reading, over its policies (the
/// main one and its replications).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PretrainFindings {
    /// Policies that learned as the paper describes (rounds falling, to at
    /// most 11, final offers of 40-60 %).
    pub as_the_paper: Tally,
    /// Final rounds per episode.
    pub final_rounds: Spread,
    /// Final offers (the participant's share).
    pub final_offer: Spread,
    /// Points per unit of mood arousal.
    pub arousal_slope: Spread,
    /// Points per unit of mood valence.
    pub valence_slope: Spread,
}

impl PretrainFindings {
    /// From the policies' records.
    pub fn of(policies: &[Replication]) -> Option<PretrainFindings> {
        Some(PretrainFindings {
            as_the_paper: Tally {
                holds: policies.iter().filter(|p| p.as_the_paper()).count(),
                of: policies.len(),
            },
            final_rounds: Spread::of(policies.iter().map(|p| p.final_.mean_rounds))?,
            final_offer: Spread::of(policies.iter().map(|p| p.final_.mean_offer))?,
            arousal_slope: Spread::of(policies.iter().map(|p| p.sensitivity.arousal))?,
            valence_slope: Spread::of(policies.iter().map(|p| p.sensitivity.valence))?,
        })
    }
}

/// The study's findings at the paper's size under one reading, over its
/// studies (the main one and its replications).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyFindings {
    /// Each of the paper's directions ([`PAPER_DIRECTIONS`]): studies where
    /// it holds, of those that can tell.
    pub directions: Vec<Tally>,
    /// Hedges' g of interactions, Patient High-arousal against Impatient
    /// Low-arousal (the paper: -0.87).
    pub g_interactions: Option<Spread>,
}

impl StudyFindings {
    /// From the main study's table and effect and its replications.
    pub fn of(main: &StudyReplication, replications: &[StudyReplication]) -> StudyFindings {
        let all: Vec<&StudyReplication> = std::iter::once(main).chain(replications).collect();
        StudyFindings {
            directions: (0..PAPER_DIRECTIONS.len())
                .map(|k| Tally {
                    holds: all.iter().filter(|r| r.directions[k] == Some(true)).count(),
                    of: all.iter().filter(|r| r.directions[k].is_some()).count(),
                })
                .collect(),
            g_interactions: Spread::of(all.iter().filter_map(|r| {
                r.hedges_g
                    .interactions
                    .patient_high_arousal_vs_impatient_low_arousal
            })),
        }
    }
}

/// The crowd's findings under one reading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdFindings {
    /// Sessions.
    pub sessions: usize,
    /// Interactions per condition (No Core, Patient High-arousal,
    /// Impatient Low-arousal).
    pub interactions: [Option<f64>; 3],
    /// Success rate per condition.
    pub success_rate: [Option<f64>; 3],
    /// Points added to the participant's share per update, per condition.
    pub update: [Option<f64>; 3],
    /// Hedges' g of interactions, Patient High-arousal against Impatient
    /// Low-arousal (at most -0.3 where Patient High-arousal needs more, by
    /// at least a small-to-medium effect).
    pub g_interactions: Option<f64>,
    /// Each of the paper's directions at scale.
    pub directions: [Option<bool>; 6],
    /// A paired crowd's chain, Patient High-arousal against Impatient
    /// Low-arousal (none for an unpaired crowd).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain: Option<ChainFindings>,
}

/// The paired effects of the personalities (Impatient Low-arousal minus
/// Patient High-arousal, the same participants) and what the policy's
/// slopes predict for them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChainFindings {
    /// Participants who met both robots.
    pub participants: usize,
    /// The mean mood arousal at the updates.
    pub mood_arousal: Option<PairedDifference>,
    /// Points per update, as played.
    pub observed: Option<PairedDifference>,
    /// The impatient robot's policy against the patient robot's on the
    /// patient robot's states (only where each personality plays its own).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<PairedDifference>,
    /// Slope times mood difference (plus the policy difference).
    pub predicted: Option<PairedDifference>,
    /// Patient states replayed with impatient moods (through the impatient
    /// robot's policy).
    pub counterfactual: Option<PairedDifference>,
    /// Rounds to acceptance (aborted negotiations at the limit).
    pub rounds: Option<PairedDifference>,
    /// Success.
    pub success: Option<PairedDifference>,
}

/// The crowd's condition names for the study's three conditions.
const CROWD_CONDITIONS: [&str; 3] = ["no-core", "patient-excitatory", "impatient-inhibitory"];

impl CrowdFindings {
    /// From a crowd's results; `None` unless it has the study's three
    /// conditions.
    pub fn of(results: &CrowdResults) -> Option<CrowdFindings> {
        let condition = |name: &str| results.conditions.iter().find(|c| c.condition == name);
        let found = CROWD_CONDITIONS.map(condition);
        let [b, p, i] = found.map(|c| c.map(|c| &c.figures));
        let conditions = Conditions {
            baseline: *b?,
            patient_high_arousal: *p?,
            impatient_low_arousal: *i?,
        };
        Some(CrowdFindings {
            sessions: results.sessions,
            interactions: [b, p, i].map(|c| c.and_then(|c| c.interactions.mean)),
            success_rate: [b, p, i].map(|c| c.map(|c| c.success_rate)),
            update: found.map(|c| c.and_then(|c| c.update.mean)),
            g_interactions: results
                .hedges_g
                .iter()
                .find(|g| personalities(&g.a, &g.b))
                .and_then(|g| g.interactions),
            directions: paper_directions(&conditions),
            chain: chain_findings(results),
        })
    }
}

/// Whether conditions (a, b) are Patient High-arousal and Impatient
/// Low-arousal, in that order.
fn personalities(a: &str, b: &str) -> bool {
    a == CROWD_CONDITIONS[1] && b == CROWD_CONDITIONS[2]
}

/// The personalities' paired effects and chain of a paired crowd.
fn chain_findings(results: &CrowdResults) -> Option<ChainFindings> {
    let paired = results.paired.iter().find(|p| personalities(&p.a, &p.b))?;
    let link = results.chain.iter().find(|c| personalities(&c.a, &c.b));
    Some(ChainFindings {
        participants: paired.participants,
        mood_arousal: link.and_then(|l| l.mood_arousal),
        observed: paired.points_per_update,
        policy: link.and_then(|l| l.policy),
        predicted: link.and_then(|l| l.predicted),
        counterfactual: link.and_then(|l| l.counterfactual),
        rounds: paired.rounds_to_acceptance,
        success: paired.success,
    })
}

/// What one reading gives.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Findings {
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
    /// Table III.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mood: Option<MoodFindings>,
    /// Pre-training.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pretrain: Option<PretrainFindings>,
    /// The study at the paper's size.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub study: Option<StudyFindings>,
    /// The crowd.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crowd: Option<CrowdFindings>,
}

impl Findings {
    /// The row of the scenario as written, before its experiments fill it.
    pub fn default_run() -> Findings {
        Findings {
            variant: "default".to_owned(),
            choice: "(the scenario as written)".to_owned(),
            set: Vec::new(),
            description: String::new(),
            reran: Vec::new(),
            mood: None,
            pretrain: None,
            study: None,
            crowd: None,
        }
    }

    /// The row of `variant` before it runs: the default's findings, which
    /// the experiments it runs again replace.
    pub fn for_variant(&self, variant: &VariantSpec) -> Findings {
        Findings {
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

/// The short column names of the paper's study directions.
const DIRECTION_COLUMNS: [&str; 6] = [
    "PH > IL interactions",
    "PH > base",
    "IL < base",
    "IL >= 50 % more",
    "IL aborts higher",
    "PH succeeds >=",
];

fn spread_text(s: Option<Spread>, digits: usize) -> String {
    match s {
        Some(s) if s.min == s.max => format!("{:.digits$}", s.median),
        Some(s) => format!(
            "{:.digits$} ({:.digits$} .. {:.digits$})",
            s.median, s.min, s.max
        ),
        None => "-".to_owned(),
    }
}

fn yes_no(v: Option<bool>) -> &'static str {
    match v {
        Some(true) => "yes",
        Some(false) => "no",
        None => "-",
    }
}

/// The report's section: one row per reading, grouped by choice.
pub fn report_section(rows: &[Findings]) -> String {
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
    let _ = writeln!(
        md,
        "| choice | reading | changes | reran | Table III cells (median, range) | runs >= 14/16 \
         | findings in >= 75 % of runs | policies as the paper | final rounds | final offer | arousal slope | valence slope |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let mood = r.mood.as_ref();
        let pre = r.pretrain.as_ref();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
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
            spread_text(mood.map(|m| m.pattern_matches), 0),
            mood.map_or("-".to_owned(), |m| m.pattern_14.to_string()),
            mood.map_or("-".to_owned(), |m| m.findings_held.to_string()),
            pre.map_or("-".to_owned(), |p| p.as_the_paper.to_string()),
            spread_text(pre.map(|p| p.final_rounds), 1),
            spread_text(pre.map(|p| p.final_offer), 2),
            spread_text(pre.map(|p| p.arousal_slope), 1),
            spread_text(pre.map(|p| p.valence_slope), 1),
        );
    }
    study_table(&mut md, rows);
    crowd_table(&mut md, rows);
    chain_table(&mut md, rows);
    md
}

/// The study's rows: each direction's tally and g.
fn study_table(md: &mut String, rows: &[Findings]) {
    if !rows.iter().any(|r| r.study.is_some()) {
        return;
    }
    let _ = writeln!(
        md,
        "\nThe study at the paper's size: in how many studies each of the paper's \
         directions holds (of those that can tell), and Hedges' g of interactions \
         between the personalities (the paper reports -0.87; its table implies -0.24).\n"
    );
    let _ = write!(md, "| reading |");
    for c in DIRECTION_COLUMNS {
        let _ = write!(md, " {c} |");
    }
    let _ = writeln!(md, " g PH vs IL (median, range) |");
    let _ = writeln!(md, "|---|{}---|", "---|".repeat(DIRECTION_COLUMNS.len()));
    for r in rows {
        let Some(s) = &r.study else { continue };
        let _ = write!(md, "| {} |", r.variant);
        for t in &s.directions {
            let _ = write!(md, " {t} |");
        }
        let _ = writeln!(md, " {} |", spread_text(s.g_interactions, 2));
    }
}

/// The crowd's rows: success, updates, interactions, g and directions.
fn crowd_table(md: &mut String, rows: &[Findings]) {
    if !rows.iter().any(|r| r.crowd.is_some()) {
        return;
    }
    let _ = writeln!(
        md,
        "\nThe crowd: interactions per condition, Hedges' g between the personalities \
         (target: at most -0.3, Patient High-arousal needing more) and the paper's \
         directions at scale.\n"
    );
    let _ = write!(
        md,
        "| reading | sessions | success (No Core, PH, IL) | points per update | \
         interactions No Core | Patient High-arousal | Impatient Low-arousal | g PH vs IL |"
    );
    for c in DIRECTION_COLUMNS {
        let _ = write!(md, " {c} |");
    }
    let _ = writeln!(md);
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|{}", "---|".repeat(6));
    for r in rows {
        let Some(c) = &r.crowd else { continue };
        let num = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.2}"));
        let three = |v: [Option<f64>; 3], scale: f64, digits: usize| {
            v.map(|x| x.map_or("-".to_owned(), |x| format!("{:.digits$}", scale * x)))
                .join(" / ")
        };
        let _ = write!(
            md,
            "| {} | {} | {} % | {} | {} | {} | {} | {} |",
            r.variant,
            c.sessions,
            three(c.success_rate, 100.0, 0),
            three(c.update, 1.0, 1),
            num(c.interactions[0]),
            num(c.interactions[1]),
            num(c.interactions[2]),
            num(c.g_interactions),
        );
        for d in c.directions {
            let _ = write!(md, " {} |", yes_no(d));
        }
        let _ = writeln!(md);
    }
}

/// The paired crowds' chain: what the personality does to the same
/// participants under each reading, and what the slopes predict.
fn chain_table(md: &mut String, rows: &[Findings]) {
    if !rows
        .iter()
        .any(|r| r.crowd.as_ref().is_some_and(|c| c.chain.is_some()))
    {
        return;
    }
    // The policy difference only where some reading plays personal policies.
    let personal = rows.iter().any(|r| {
        r.crowd
            .as_ref()
            .is_some_and(|c| c.chain.is_some_and(|c| c.policy.is_some()))
    });
    let _ = writeln!(
        md,
        "\nThe chain in the paired crowd: Impatient Low-arousal minus Patient High-arousal over \
         the same participants, mean [95 % interval]; predicted is the policy's slopes on the \
         session states times the mood difference, counterfactual the patient robot's states \
         replayed with the impatient robot's moods.{}\n",
        if personal {
            " Where each personality plays its own policy, policy is the impatient robot's \
             policy against the patient robot's on the patient robot's states; predicted adds \
             to it the impatient robot's policy's slopes times the mood difference, and the \
             replay goes through the impatient robot's policy."
        } else {
            ""
        }
    );
    let _ = writeln!(
        md,
        "| reading | participants | mood arousal | points per update | {}predicted | \
         counterfactual | rounds to acceptance | success |",
        if personal { "policy | " } else { "" }
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|---|{}",
        if personal { "---|" } else { "" }
    );
    for r in rows {
        let Some(c) = r.crowd.as_ref().and_then(|c| c.chain) else {
            continue;
        };
        let t = |d: Option<PairedDifference>, digits| {
            crate::experiments::crowd::paired_text(d.as_ref(), digits)
        };
        let policy = if personal {
            format!("{} | ", t(c.policy, 3))
        } else {
            String::new()
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {policy}{} | {} | {} | {} |",
            r.variant,
            c.participants,
            t(c.mood_arousal, 3),
            t(c.observed, 3),
            t(c.predicted, 3),
            t(c.counterfactual, 3),
            t(c.rounds, 3),
            t(c.success, 3),
        );
    }
}

/// One cell of the figure: a share in [0, 1] and its text.
struct Cell {
    share: Option<f64>,
    text: String,
}

/// The columns of the figure and each row's cells.
fn figure_cells(rows: &[Findings]) -> (Vec<String>, Vec<Vec<Cell>>) {
    let mut columns: Vec<String> = Vec::new();
    let has = |f: fn(&Findings) -> bool| rows.iter().any(f);
    if has(|r| r.mood.is_some()) {
        columns.push("Table III >= 14/16".to_owned());
        columns.push("Table III findings >= 75 %".to_owned());
    }
    if has(|r| r.pretrain.is_some()) {
        columns.push("policy as the paper".to_owned());
    }
    if has(|r| r.study.is_some()) {
        columns.extend(DIRECTION_COLUMNS.iter().map(|c| format!("study: {c}")));
    }
    if has(|r| r.crowd.is_some()) {
        columns.push("crowd: g PH vs IL <= -0.3".to_owned());
        columns.extend(DIRECTION_COLUMNS.iter().map(|c| format!("crowd: {c}")));
    }
    let tally = |t: Tally| Cell {
        share: t.share(),
        text: t.to_string(),
    };
    let none = || Cell {
        share: None,
        text: "-".to_owned(),
    };
    let cells = rows
        .iter()
        .map(|r| {
            let mut row = Vec::new();
            if has(|r| r.mood.is_some()) {
                row.push(r.mood.as_ref().map_or_else(none, |m| tally(m.pattern_14)));
                row.push(
                    r.mood
                        .as_ref()
                        .map_or_else(none, |m| tally(m.findings_held)),
                );
            }
            if has(|r| r.pretrain.is_some()) {
                row.push(
                    r.pretrain
                        .as_ref()
                        .map_or_else(none, |p| tally(p.as_the_paper)),
                );
            }
            if has(|r| r.study.is_some()) {
                match &r.study {
                    Some(s) => row.extend(s.directions.iter().map(|&t| tally(t))),
                    None => row.extend((0..6).map(|_| none())),
                }
            }
            if has(|r| r.crowd.is_some()) {
                match &r.crowd {
                    Some(c) => {
                        row.push(match c.g_interactions {
                            Some(g) => Cell {
                                share: Some(f64::from(u8::from(g <= -0.3))),
                                text: format!("{g:+.2}"),
                            },
                            None => none(),
                        });
                        row.extend(c.directions.iter().map(|d| match d {
                            Some(v) => Cell {
                                share: Some(f64::from(u8::from(*v))),
                                text: yes_no(Some(*v)).to_owned(),
                            },
                            None => none(),
                        }));
                    }
                    None => row.extend((0..7).map(|_| none())),
                }
            }
            row
        })
        .collect();
    (columns, cells)
}

/// `sensitivity.png`: a grid of readings (rows) by findings (columns),
/// each cell shaded by how often the paper's finding holds (white: never,
/// dark green: always) and labelled with the count.
pub fn figure(path: &Path, rows: &[Findings]) -> Result<()> {
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let (columns, cells) = figure_cells(rows);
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
