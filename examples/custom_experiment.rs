//! An experiment of one's own, registered from outside the engine: it owns
//! a `[count]` section of the scenario (parsed and checked by its own spec,
//! with the file and line of a mistake), runs on the trained networks,
//! keeps its figures in `summary.json` under its section and writes its
//! section of `report.md`.
//!
//! ```text
//! cargo run --example custom_experiment
//! ```

use std::path::Path;

use affcore::engine::experiment::{Context, Experiment, ExperimentError, Plan};
use affcore::engine::runner::{RunOptions, run};
use affcore::engine::scenario::parse_scenario;
use anyhow::{Result, ensure};
use serde::{Deserialize, Serialize};

/// Counts the neurons of a trained network with at least `edges` edges.
struct Count;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CountSpec {
    network: String,
    #[serde(default)]
    edges: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct Counted {
    network: String,
    neurons: usize,
    with_edges: usize,
}

impl Experiment for Count {
    const SECTION: &'static str = "count";
    const FOLDER: &'static str = "count";
    type Spec = CountSpec;
    type Output = Counted;
    type Summary = Counted;
    // Nothing for the sensitivity table.
    type Findings = ();

    fn networks(spec: &CountSpec) -> Vec<(&'static str, &str)> {
        vec![("network", &spec.network)]
    }

    fn check(spec: &CountSpec, plan: &Plan<'_>) -> Result<(), ExperimentError> {
        if spec.edges > 64 {
            let source = plan.source.display();
            let edges = spec.edges;
            return Err(format!("{source}: field `count.edges` = {edges}: at most 64").into());
        }
        Ok(())
    }

    fn run(spec: &CountSpec, cx: &Context<'_>) -> Result<Counted, ExperimentError> {
        let network = &cx.networks.get(&spec.network)?.trained.network;
        let with_edges = (0..network.len() as u32)
            .filter(|&i| network.edges().degree(i) >= spec.edges)
            .count();
        Ok(Counted {
            network: spec.network.clone(),
            neurons: network.len(),
            with_edges,
        })
    }

    fn summary(output: &Counted) -> Counted {
        output.clone()
    }

    fn report(output: &Counted) -> String {
        format!(
            "\n## Count\n\n`{}`: {} neurons, {} of them with the edges asked for.\n",
            output.network, output.neurons, output.with_edges
        )
    }
}

const SCENARIO: &str = r#"
name = "counting"

[[network]]
name = "map"
base = "reference"
epochs = 2
data = { blobs = { centers = 3, points = 600, spread = 0.05 } }

[count]
network = "map"
edges = 2
"#;

fn main() -> Result<()> {
    // The built-in experiments and this one.
    let registry = affcore::experiments::registry().with::<Count>();
    let loaded = parse_scenario(
        SCENARIO,
        Path::new("counting.toml"),
        Path::new("."),
        &registry,
    )?;

    // A misspelt field of the section is refused by its spec, with its line.
    let typo = SCENARIO.replace("edges = 2", "egdes = 2");
    match parse_scenario(&typo, Path::new("counting.toml"), Path::new("."), &registry) {
        Ok(_) => anyhow::bail!("a misspelt field was accepted"),
        Err(e) => println!("{e:#}\n"),
    }

    let out = std::env::temp_dir().join(format!("affcore-count-{}", std::process::id()));
    let (summary, folder) = run(
        &loaded,
        &RunOptions {
            out: Some(out.clone()),
            ..RunOptions::default()
        },
    )?;
    let counted = summary
        .experiments
        .of::<Count>()?
        .ok_or_else(|| anyhow::anyhow!("the count did not run"))?;
    println!("{counted:?}");
    let report = std::fs::read_to_string(folder.join("report.md"))?;
    ensure!(
        report.contains("## Count"),
        "the report has the count's section"
    );
    let written = std::fs::read_to_string(folder.join("summary.json"))?;
    ensure!(
        written.contains("\"count\": {"),
        "summary.json keeps it under `count`"
    );
    std::fs::remove_dir_all(&out)?;
    Ok(())
}
