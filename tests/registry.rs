//! An experiment added from outside the engine: its section parsed by its
//! own spec, checked, run on the trained networks, kept in `summary.json`
//! under its section, reported, and read by the sensitivity table, with
//! nothing in the engine knowing its types. All it takes is the type below
//! and one registration line.

use std::path::Path;

use affcore::engine::experiment::{
    Cell, Context, Experiment, ExperimentError, Findings, Plan, Registry,
};
use affcore::engine::runner::{RunOptions, RunSummary, run};
use affcore::engine::scenario::parse_scenario;
use affcore::engine::sensitivity::Reading;
use serde::{Deserialize, Serialize};

use crate::common::{read_json, temp_dir};

/// Counts a trained network's neurons, times a factor its section sets.
struct Toy;

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct ToySpec {
    network: String,
    #[serde(default = "ToySpec::one")]
    factor: usize,
}

impl ToySpec {
    fn one() -> usize {
        1
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct ToySummary {
    network: String,
    neurons: usize,
    counted: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct ToyFindings {
    counted: usize,
}

impl Findings for ToyFindings {
    const COLUMNS: &'static [&'static str] = &["toy count"];

    fn cells(findings: Option<&Self>) -> Vec<String> {
        vec![findings.map_or("-".to_owned(), |f| f.counted.to_string())]
    }

    fn tables(rows: &[(&str, &Self)], md: &mut String) {
        md.push_str("\nToy counts:\n\n");
        for (reading, f) in rows {
            md.push_str(&format!("- {reading}: {}\n", f.counted));
        }
    }

    fn figure_columns() -> Vec<String> {
        vec!["toy: counted".to_owned()]
    }

    fn figure_cells(&self) -> Vec<Cell> {
        vec![Cell {
            share: Some(1.0),
            text: self.counted.to_string(),
        }]
    }
}

impl Experiment for Toy {
    const SECTION: &'static str = "toy";
    const FOLDER: &'static str = "toy";
    const VARIES: bool = true;
    type Spec = ToySpec;
    type Output = ToySummary;
    type Summary = ToySummary;
    type Findings = ToyFindings;

    fn networks(spec: &ToySpec) -> Vec<(&'static str, &str)> {
        vec![("network", &spec.network)]
    }

    fn check(spec: &ToySpec, plan: &Plan<'_>) -> Result<(), ExperimentError> {
        // An anyhow error (or any other) converts into the experiment's.
        if spec.factor == 0 {
            return Err(anyhow::anyhow!(
                "{}: field `toy.factor` = 0: must be at least 1",
                plan.source.display()
            )
            .into());
        }
        Ok(())
    }

    fn run(spec: &ToySpec, cx: &Context<'_>) -> Result<ToySummary, ExperimentError> {
        let neurons = cx.networks.get(&spec.network)?.trained.network.len();
        let summary = ToySummary {
            network: spec.network.clone(),
            neurons,
            counted: neurons * spec.factor,
        };
        std::fs::create_dir_all(&cx.folder)?;
        std::fs::write(
            cx.folder.join("count.txt"),
            format!("{}\n", summary.counted),
        )?;
        Ok(summary)
    }

    fn summary(output: &ToySummary) -> ToySummary {
        output.clone()
    }

    fn report(output: &ToySummary) -> String {
        format!(
            "\n## Toy\n\n`{}` has {} neurons.\n",
            output.network, output.neurons
        )
    }

    fn findings(output: &ToySummary) -> Option<ToyFindings> {
        Some(ToyFindings {
            counted: output.counted,
        })
    }
}

/// The one line that adds it.
fn with_toy() -> Registry {
    affcore::experiments::registry().with::<Toy>()
}

const TOY_SCENARIO: &str = r#"
name = "toy"

[[network]]
name = "map"
base = "reference"
data = { blobs = { centers = 3, points = 300, spread = 0.05 } }

[toy]
network = "map"
factor = 3

[[variant]]
name = "double"
choice = "the factor"
set = { "toy.factor" = 6 }
"#;

#[test]
fn an_experiment_registered_from_outside_runs_reports_and_varies() {
    let loaded = parse_scenario(
        TOY_SCENARIO,
        Path::new("toy.toml"),
        Path::new("."),
        &with_toy(),
    )
    .expect("parses with the toy registered");
    assert_eq!(loaded.spec::<Toy>().map(|s| s.factor), Some(3));
    let out = temp_dir("registry-toy");
    let (summary, dir) = run(
        &loaded,
        &RunOptions {
            out: Some(out.clone()),
            ..RunOptions::default()
        },
    )
    .expect("runs");
    let made = summary
        .experiments
        .of::<Toy>()
        .expect("reads")
        .expect("the toy's summary");
    assert!(made.neurons >= 2 && made.counted == 3 * made.neurons);
    // `summary.json` keeps it under its section, and it reads back as its
    // own type.
    let read: RunSummary = read_json(&dir.join("summary.json"));
    assert_eq!(read.experiments.keys().collect::<Vec<_>>(), ["toy"]);
    assert_eq!(
        read.experiments.of::<Toy>().expect("reads"),
        Some(made.clone())
    );
    // Its files in its folder (alone on the networks, it has none of its
    // own), its section of the report, its column of the sensitivity table.
    let counted = std::fs::read_to_string(dir.join("count.txt")).expect("its file");
    assert_eq!(counted.trim(), made.counted.to_string());
    let report = std::fs::read_to_string(dir.join("report.md")).expect("report");
    assert!(report.contains("## Toy\n\n`map` has"), "{report}");
    assert!(report.contains("| toy count |"), "{report}");
    assert!(report.contains("- double: "), "{report}");
    let rows: Vec<Reading> = read_json(&dir.join("sensitivity.json"));
    let counts: Vec<Option<usize>> = rows
        .iter()
        .map(|r| {
            r.findings
                .findings_of::<Toy>()
                .expect("reads")
                .map(|f| f.counted)
        })
        .collect();
    assert_eq!(counts, [Some(made.counted), Some(2 * made.counted)]);
    assert_eq!(rows[1].reran, ["toy"]);
    assert!(dir.join("variants/double/count.txt").is_file());
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn an_unregistered_section_is_refused_with_its_line_and_the_known_sections() {
    let err =
        affcore::experiments::parse_scenario(TOY_SCENARIO, Path::new("toy.toml"), Path::new("."))
            .expect_err("no experiment owns `[toy]`");
    let err = format!("{err:#}");
    assert!(
        err.contains("toy.toml")
            && err.contains("unknown field `toy`")
            && err.contains("line 9")
            && err.contains("`mood-experiment`"),
        "{err}"
    );
    // The toy's own fields are checked by its spec, with their line.
    let bad = TOY_SCENARIO.replace("factor = 3", "factr = 3");
    let err = parse_scenario(&bad, Path::new("toy.toml"), Path::new("."), &with_toy())
        .expect_err("a misspelt field");
    let err = format!("{err:#}");
    assert!(
        err.contains("unknown field `factr`") && err.contains("line 11"),
        "{err}"
    );
    // And its check runs with the scenario's.
    let zero = TOY_SCENARIO.replace("factor = 3", "factor = 0");
    let loaded =
        parse_scenario(&zero, Path::new("toy.toml"), Path::new("."), &with_toy()).expect("parses");
    let err = format!("{:#}", loaded.plan(None).expect_err("refused"));
    assert!(err.contains("field `toy.factor` = 0"), "{err}");
    let missing = TOY_SCENARIO.replace("network = \"map\"", "network = \"nope\"");
    let loaded = parse_scenario(&missing, Path::new("toy.toml"), Path::new("."), &with_toy())
        .expect("parses");
    let err = format!("{:#}", loaded.plan(None).expect_err("refused"));
    assert!(
        err.contains("field `toy.network` = \"nope\": no such network"),
        "{err}"
    );
}

#[test]
#[should_panic(expected = "section `toy` or folder `toy` is registered twice")]
fn an_experiment_registered_twice_is_a_mistake_in_the_program() {
    let _ = with_toy().with::<Toy>();
}
