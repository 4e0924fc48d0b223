//! Saved networks, CSV input and scenario files: round trips and clear errors.

use std::path::Path;

use affcore::engine::scenario;
use affcore::io::csv;

use crate::common::{data_path, temp_dir};

fn csv_error(text: &str) -> String {
    csv::parse_csv(text, Path::new("in.csv"))
        .expect_err("must be refused")
        .to_string()
}

#[test]
fn csv_input_is_parsed_or_refused_with_the_line() {
    let s = csv::parse_csv("x,y\n1, 2\n\n3,4\n", Path::new("in.csv")).expect("parses");
    assert_eq!(
        (s.dim(), s.len(), s.values()),
        (2, 2, &[1.0, 2.0, 3.0, 4.0][..])
    );
    let s = csv::parse_csv("1,2\n3,4", Path::new("in.csv")).expect("no header");
    assert_eq!(s.len(), 2);
    assert_eq!(
        csv_error("1,2\n3,4,5\n"),
        "in.csv:2: row has 3 values, but line 1 has 2"
    );
    assert_eq!(
        csv_error("a,b\n1,2\n3,zz\n"),
        "in.csv:3: column 2: `zz` is not a number"
    );
    assert_eq!(
        csv_error("1,2\nNaN,2\n"),
        "in.csv:2: column 1: `NaN` is not a finite number"
    );
    assert_eq!(
        csv_error("1,inf\n"),
        "in.csv:1: column 2: `inf` is not a finite number"
    );
    assert_eq!(
        csv_error("1,x\n"),
        "in.csv:1: column 2: `x` is not a number"
    );
    assert!(csv_error("").contains("no data rows"));
    assert!(csv_error("a,b\n").contains("no data rows"));
    // pandas' to_csv(): an index column under an empty name is left out.
    let s = csv::parse_csv(",a,b\n0,1.5,2\n1,3,4\n", Path::new("in.csv")).expect("parses");
    assert_eq!((s.dim(), s.values()), (2, &[1.5, 2.0, 3.0, 4.0][..]));
    assert_eq!(
        csv_error(",a,b\n0,1.5,x\n"),
        "in.csv:2: column 3: `x` is not a number"
    );
    // Values whose squared distances would overflow: refused, named.
    assert!(csv::max_magnitude(2) > 1e18 && csv::max_magnitude(2) < 1e19);
    let err = csv_error("1e308,1e308\n-1e308,-1e308\n");
    assert!(
        err.starts_with("in.csv:1: column 1: `1e308` is too large"),
        "{err}"
    );
    let at_bound = format!("{},0\n0,0\n", csv::max_magnitude(2));
    assert!(csv::parse_csv(&at_bound, Path::new("in.csv")).is_ok());
    let missing = csv::read_csv(Path::new("/nonexistent/in.csv")).expect_err("no file");
    let text = format!("{:#}", anyhow::Error::from(missing));
    assert!(text.starts_with("/nonexistent/in.csv: "), "{text}");
    assert_eq!(
        text.matches("os error").count(),
        1,
        "the reason is said once: {text}"
    );
}

#[test]
fn every_shipped_scenario_parses_and_plans() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).expect("scenarios folder") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let loaded = affcore::experiments::load_scenario(&path).expect("parses");
            loaded
                .plan(None)
                .unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            seen += 1;
        }
    }
    assert!(seen >= 1);
    let builtin =
        affcore::experiments::parse_scenario(scenario::DEFAULT_SCENARIO, Path::new("b"), &dir)
            .expect("the built-in default parses");
    assert!(!builtin.plan(None).expect("plans").is_empty());
}

fn scenario_error(text: &str) -> String {
    let loaded = affcore::experiments::parse_scenario(text, Path::new("s.toml"), Path::new("."));
    match loaded {
        Err(e) => format!("{e:#}"),
        Ok(l) => format!("{:#}", l.plan(None).expect_err("must be refused")),
    }
}

#[test]
fn scenario_mistakes_name_the_field_and_line() {
    let net = "[[network]]\nname = \"a\"\nbase = \"mood\"\ndata = { decay = { tau = 0.01, steps = 9 } }\n";
    let err = scenario_error(&format!("name = \"x\"\n{net}colour = 3\n"));
    assert!(
        err.contains("s.toml") && err.contains("line 6") && err.contains("unknown field `colour`"),
        "{err}"
    );
    let err = scenario_error(&format!(
        "name = \"x\"\n{net}[network.params]\nmax-agee = 3\n"
    ));
    assert!(
        err.contains("line 7") && err.contains("unknown field `max-agee`"),
        "{err}"
    );
    let err = scenario_error(&format!(
        "name = \"x\"\n{net}[network.params]\nbeta = 3.0\n"
    ));
    assert!(
        err.contains("network `a`") && err.contains("`beta` = 3"),
        "{err}"
    );
    let err = scenario_error(&format!("name = \"x\"\n{net}{net}"));
    assert!(err.contains("used twice"), "{err}");
    let err = scenario_error(
        "name = \"x\"\n[[network]]\nname = \"a\"\nbase = \"mood\"\ndata = { csv = \"nope.csv\" }\n",
    );
    assert!(
        err.contains("network `a`: field `data`") && err.contains("nope.csv"),
        "{err}"
    );
    let err = scenario_error(
        "name = \"x\"\n[[network]]\nname = \"a\"\nbase = \"moood\"\ndata = { csv = \"n.csv\" }\n",
    );
    assert!(err.contains("line 4") && err.contains("moood"), "{err}");
}

#[test]
fn sizes_the_machine_cannot_hold_are_refused_before_anything_runs() {
    let err = scenario_error(
        "name = \"x\"\n[[network]]\nname = \"p\"\nbase = \"perception-gwr\"\n\
         data = { features = { samples = 1000000000000 } }\n",
    );
    assert!(
        err.contains("field `data.features.samples` = 1000000000000")
            && err.contains("needs about 2.9 PiB")
            && err.contains("available"),
        "{err}"
    );
    let err = scenario_error(
        "name = \"x\"\n[[network]]\nname = \"b\"\nbase = \"reference\"\n\
         data = { blobs = { centers = 2, points = 1000000000000, dim = 200, spread = 0.1 } }\n",
    );
    assert!(err.contains("field `data.blobs.points`"), "{err}");
    let text =
        std::fs::read_to_string(crate::common::data_path("crowd-small.toml")).expect("reads");
    for (from, to, expected) in [
        (
            "sessions = 60",
            "sessions = 1000000000",
            "field `crowd.sessions` = 1000000000: needs about 163.0 TiB",
        ),
        (
            "introduction = 2",
            "introduction = 1000000000000",
            "field `crowd.introduction` = 1000000000000: at most 100000 chunks",
        ),
        (
            "random = 50",
            "random = 1000000000000",
            "field `pretrain.random` = 1000000000000: needs about 14.6 TiB",
        ),
        (
            "episodes = 150",
            "episodes = 100000000000000",
            "field `pretrain.episodes`",
        ),
    ] {
        assert!(text.contains(from), "{from}");
        let err = scenario_error(&text.replace(from, to));
        assert!(err.contains(expected), "{to}: {err}");
    }
    // A shard needs the memory of its own sessions: a crowd too large for
    // one machine plans in shards small enough (1e9 sessions in 1e6 shards
    // of 1,000), and a shard still too large names the shard.
    let huge = text.replace("sessions = 60", "sessions = 1000000000");
    let loaded = affcore::experiments::parse_scenario(&huge, Path::new("s.toml"), Path::new("."))
        .expect("parses");
    let shard = |text: &str| affcore::experiments::crowd::Shard::parse(text).expect("a shard");
    loaded
        .plan_shard(None, shard("3/1000000"))
        .expect("a shard of 1,000 sessions plans");
    let err = format!(
        "{:#}",
        loaded
            .plan_shard(None, shard("0/2"))
            .expect_err("half of 1e9 sessions is refused")
    );
    assert!(
        err.contains("--shard 0/2: the shard holds 500000000 of the crowd's sessions")
            && err.contains("needs about 81.5 TiB"),
        "{err}"
    );
    // The study seats every participant at once; the large-scale
    // experiment holds its samples, a block of queries and the network.
    let study =
        std::fs::read_to_string(crate::common::data_path("study-small.toml")).expect("reads");
    let err = scenario_error(&study.replace(
        "patient-high-arousal = 4",
        "patient-high-arousal = 1000000000",
    ));
    assert!(
        err.contains("field `study.patient-high-arousal` = 1000000000: needs about"),
        "{err}"
    );
    let large =
        std::fs::read_to_string(crate::common::data_path("large-gwr-small.toml")).expect("reads");
    for (from, to, field) in [
        (
            "samples = 6000",
            "samples = 1000000000000",
            "large-gwr.samples",
        ),
        ("block = 5000", "block = 1000000000000", "large-gwr.queries"),
    ] {
        let text = large.replace(from, to);
        let text = if field == "large-gwr.queries" {
            text.replace("queries = 12000", "queries = 1000000000000")
        } else {
            text
        };
        let err = scenario_error(&text);
        let field = if field == "large-gwr.queries" {
            "large-gwr.block"
        } else {
            field
        };
        assert!(
            err.contains(&format!("field `{field}` = 1000000000000: needs about")),
            "{err}"
        );
    }
    // What would run for days: the labelling's searches of 1e15 queries.
    let err = scenario_error(&large.replace("queries = 12000", "queries = 1000000000000000"));
    assert!(
        err.contains("field `large-gwr.queries` = 1000000000000000: needs about 3.0e20")
            && err.contains("at most 1e16"),
        "{err}"
    );
    // Perceived clips, and the mood experiment's clips, chunks and
    // replications (kept until the tally).
    let perceived = text.replace(
        "clips = 8, arousal = \"high\"",
        "clips = 1000000000000, arousal = \"high\"",
    );
    let err = scenario_error(&perceived);
    assert!(
        err.contains("field `data.perceived.clips` = 1000000000000: needs about"),
        "{err}"
    );
    let mood = std::fs::read_to_string(crate::common::data_path("mood-small.toml")).expect("reads");
    for (from, to, field) in [
        ("clips = 8\n", "clips = 1000000000\n", "clips"),
        ("chunks = 8\n", "chunks = 1000000000000\n", "chunks"),
        (
            "replications = 3\n",
            "replications = 1000000000000\n",
            "replications",
        ),
    ] {
        assert!(mood.contains(from), "{from}");
        let err = scenario_error(&mood.replace(from, to));
        let value = to.trim_start_matches(|c: char| !c.is_ascii_digit()).trim();
        assert!(
            err.contains(&format!(
                "field `mood-experiment.{field}` = {value}: needs about"
            )),
            "{to}: {err}"
        );
    }
    assert_eq!(affcore::resources::bytes_text(512), "512 B");
    assert_eq!(affcore::resources::bytes_text(3 << 29), "1.5 GiB");
}

#[test]
fn a_decay_that_does_not_start_from_an_affective_state_is_refused() {
    for (initial, want) in [
        (
            "[nan, 0.5]",
            "`decay.initial[0]` = NaN: must lie in [-1, 1]",
        ),
        ("[0.5, 1e300]", "`decay.initial[1]` = 1e300"),
        ("[0.5, -inf]", "`decay.initial[1]` = -inf"),
    ] {
        let text = format!(
            "name = \"x\"\n[[network]]\nname = \"a\"\nbase = \"time-perception\"\n\
             data = {{ decay = {{ tau = 0.01, steps = 9, initial = {initial} }} }}\n"
        );
        let err = scenario_error(&text);
        assert!(err.contains(want), "{initial}: {err}");
    }
}

#[test]
fn output_paths_stay_inside_the_output_folder() {
    let net = "[[network]]\nname = \"a\"\nbase = \"mood\"\ndata = { decay = { tau = 0.01, steps = 9 } }\n";
    for name in ["../up", "/abs", "a/b", "..", ""] {
        let err = scenario_error(&format!("name = {name:?}\n{net}"));
        assert!(
            err.contains("field `name`") && err.contains("plain folder name"),
            "{name}: {err}"
        );
    }
    // A study's files, its recording and NICO's sink stay inside too.
    let text =
        std::fs::read_to_string(crate::common::data_path("study-small.toml")).expect("reads");
    for (from, to, field) in [
        (
            "folder = \".\"",
            "folder = \"../elsewhere\"",
            "study.folder",
        ),
        (
            "file = \"recording.mcap\"",
            "file = \"/tmp/x.mcap\"",
            "recording.file",
        ),
        (
            "sink = \"nico-commands.jsonl\"",
            "sink = \"a/../../b.jsonl\"",
            "nico.sink",
        ),
    ] {
        assert!(text.contains(from), "{from}");
        let err = scenario_error(&text.replace(from, to));
        assert!(
            err.contains(&format!("field `{field}`")) && err.contains("inside the output folder"),
            "{field}: {err}"
        );
    }
    // Standard output stays a sink.
    let ok = text.replace("sink = \"nico-commands.jsonl\"", "sink = \"-\"");
    let loaded = affcore::experiments::parse_scenario(
        &ok,
        Path::new("s.toml"),
        &crate::common::data_path(""),
    )
    .expect("parses");
    loaded.plan(None).expect("plans");
}

/// mood-small.toml with the patient and excitatory cores loaded from the
/// network files in `from` instead of trained.
fn mood_small_with_saved_cores(from: &Path) -> String {
    let text = std::fs::read_to_string(data_path("mood-small.toml")).expect("mood-small.toml");
    let mut out = text.clone();
    for (name, trained) in [
        (
            "patient",
            "base = \"time-perception\"\nepochs = 10\ndata = { decay = { tau = 0.01, steps = 100 } }",
        ),
        (
            "excitatory",
            "base = \"social-conditioning\"\nepochs = 5\ndata = { perceived = { through = \"perception-gwr\", clips = 8, arousal = \"high\" } }",
        ),
    ] {
        let base = trained.lines().next().expect("a base line");
        let file = from.join(format!("{name}.gwr.json"));
        let saved = format!(
            "{base}\ndata = {{ network = {:?} }}",
            file.display().to_string()
        );
        let block = format!("name = \"{name}\"\n{trained}");
        assert!(out.contains(&block), "mood-small.toml changed: {name}");
        out = out.replace(&block, &format!("name = \"{name}\"\n{saved}"));
    }
    out
}

#[test]
fn a_scenario_runs_on_saved_cores_as_on_the_cores_it_trained() {
    use affcore::engine::runner::RunSummary;

    use crate::cli::{affcore, ok};
    use crate::common::read_json;

    let dir = temp_dir("saved-cores");
    let trained = dir.join("trained");
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenario = data_path("mood-small.toml");
    let path = |p: &Path| p.display().to_string();
    ok(&affcore(
        &["run", &path(&scenario), "--out", &path(&trained)],
        here,
    ));
    let saved_scenario = dir.join("saved.toml");
    std::fs::write(&saved_scenario, mood_small_with_saved_cores(&trained)).expect("writes");
    let loaded = dir.join("loaded");
    let printed = ok(&affcore(
        &["run", &path(&saved_scenario), "--out", &path(&loaded)],
        here,
    ));
    assert!(printed.contains("loaded from"), "{printed}");
    // The same cores give the same experiment, file for file.
    for file in [
        "results.json",
        "patient.gwr.json",
        "excitatory.gwr.json",
        "impatient.gwr.json",
    ] {
        let (a, b) = (trained.join(file), loaded.join(file));
        assert_eq!(
            std::fs::read(&a).expect("trained run's file"),
            std::fs::read(&b).expect("loaded run's file"),
            "{file}"
        );
    }
    let summary: RunSummary = read_json(&loaded.join("summary.json"));
    let patient = summary
        .networks
        .iter()
        .find(|n| n.name == "patient")
        .expect("the patient core");
    assert_eq!(
        (
            patient.epochs,
            patient.samples,
            patient.qe,
            patient.qe_train
        ),
        (0, 0, None, None)
    );
    assert_eq!(
        patient.loaded.as_deref(),
        Some(path(&trained.join("patient.gwr.json")).as_str())
    );
    let report = std::fs::read_to_string(loaded.join("report.md")).expect("report");
    assert!(report.contains("| loaded | loaded |"), "{report}");

    // What a saved network must be.
    let text = mood_small_with_saved_cores(&trained);
    let mood_base = text.replacen(
        "name = \"patient\"\nbase = \"time-perception\"",
        "name = \"patient\"\nbase = \"mood\"",
        1,
    );
    let err = scenario_error(&mood_base);
    assert!(
        err.contains("network `patient`: field `data.network`")
            && err.contains("`contexts` = 5, but base \"mood\" with `params` gives 10"),
        "{err}"
    );
    let trained_again = text.replacen(
        "name = \"patient\"\nbase = \"time-perception\"",
        "name = \"patient\"\nbase = \"time-perception\"\nepochs = 3",
        1,
    );
    let err = scenario_error(&trained_again);
    assert!(err.contains("loaded, not trained"), "{err}");
    let missing = text.replace("patient.gwr.json", "nobody.gwr.json");
    let err = scenario_error(&missing);
    assert!(
        err.contains("network `patient`: field `data.network`") && err.contains("nobody.gwr.json"),
        "{err}"
    );
    let as_perception = text.replacen(
        "perception = \"perception-gwr\"",
        "perception = \"patient\"",
        1,
    );
    let err = scenario_error(&as_perception);
    assert!(
        err.contains(
            "field `robot.perception` = \"patient\": must be a network trained on `features`"
        ),
        "{err}"
    );
}
