//! The command line, end to end: the binary as a user runs it.

use std::path::Path;
use std::process::{Command, Output};

use affcore::engine::networks::ReadoutFile;
use affcore::engine::runner::RunSummary;
use affcore::engine::training::TrainFigures;
use affcore::experiments::mood::{Comparison, MoodResults};
use affcore::experiments::pretrain::PretrainResults;

use crate::common::{data_path, read_json, temp_dir};

pub fn affcore(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_affcore"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("the binary runs")
}

pub fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn gwr_train_prints_the_golden_figures_as_json() {
    let dir = temp_dir("cli-train");
    let blobs = data_path("gwr-blobs.csv");
    let save = dir.join("net.gwr.json");
    let args = [
        "gwr",
        "train",
        "--data",
        blobs.to_str().expect("utf-8"),
        "--epochs",
        "10",
        "--contexts",
        "5",
        "--json",
        "--save",
        save.to_str().expect("utf-8"),
    ];
    let out = ok(&affcore(&args, &dir));
    let v: TrainFigures = serde_json::from_str(out.trim()).expect("one JSON object");
    assert_eq!((v.neurons, v.edges), (66, 114));
    assert!((v.qe_train - 0.016689).abs() < 1e-6);
    assert!((v.qe - 0.021999).abs() < 1e-6);
    let info = ok(&affcore(
        &["gwr", "info", "--model", save.to_str().expect("utf-8")],
        &dir,
    ));
    assert!(info.contains("\"neurons\": 66"), "{info}");
    let nearest = [
        "gwr",
        "nearest",
        "--model",
        save.to_str().expect("utf-8"),
        "--data",
        blobs.to_str().expect("utf-8"),
        "--k",
        "2",
        "--json",
    ];
    let near = ok(&affcore(&nearest, &dir));
    assert_eq!(near.lines().count(), 2000);
    // A reader that stops early (`| head -1`) ends the command quietly.
    let mut child = Command::new(env!("CARGO_BIN_EXE_affcore"))
        .args(nearest)
        .current_dir(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let mut first = String::new();
    {
        use std::io::BufRead as _;
        let stdout = child.stdout.take().expect("piped");
        std::io::BufReader::new(stdout)
            .read_line(&mut first)
            .expect("reads a line");
    }
    let done = child.wait_with_output().expect("ends");
    assert!(first.starts_with("{\"nearest\""), "{first}");
    assert!(
        done.status.success(),
        "a closed pipe: {:?} {}",
        done.status,
        String::from_utf8_lossy(&done.stderr)
    );
}

#[test]
fn gwr_train_refuses_a_bad_csv_naming_the_line() {
    let dir = temp_dir("cli-bad");
    std::fs::write(dir.join("bad.csv"), "1,2\n3,4\n5,oops\n").expect("writes");
    let out = affcore(&["gwr", "train", "--data", "bad.csv"], &dir);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.csv:3: column 2: `oops` is not a number"),
        "{err}"
    );
}

fn many_networks_scenario(dir: &Path) -> std::path::PathBuf {
    let mut text = String::from("name = \"many\"\nseed = 5\n");
    for i in 0..20 {
        text.push_str(&format!(
            "[[network]]\nname = \"n{i}\"\nbase = \"{}\"\nepochs = 2\nshuffle = true\nseeding = \"random\"\n\
             data = {{ blobs = {{ centers = 3, points = {}, spread = 0.05 }} }}\n",
            if i % 2 == 0 { "reference" } else { "mood" },
            200 + 10 * i
        ));
    }
    let path = dir.join("many.toml");
    std::fs::write(&path, text).expect("writes");
    path
}

#[test]
fn runs_are_identical_with_one_and_two_threads() {
    let dir = temp_dir("cli-determinism");
    let scenario = many_networks_scenario(&dir);
    let s = scenario.to_str().expect("utf-8");
    ok(&affcore(&["check", s], &dir));
    ok(&affcore(
        &["run", s, "--threads", "1", "--out", "one"],
        &dir,
    ));
    ok(&affcore(
        &["run", s, "--threads", "2", "--out", "two"],
        &dir,
    ));
    let mut files: Vec<_> = std::fs::read_dir(dir.join("one"))
        .expect("outputs")
        .map(|e| e.expect("entry").file_name())
        .collect();
    files.sort();
    assert_eq!(
        files.len(),
        23,
        "20 networks, summary, report and the list of outputs"
    );
    for f in files {
        let a = std::fs::read(dir.join("one").join(&f)).expect("reads");
        let b = std::fs::read(dir.join("two").join(&f)).expect("reads");
        assert!(a == b, "{f:?} differs between 1 and 2 threads");
    }
    // Another seed gives other maps.
    ok(&affcore(&["run", s, "--seed", "6", "--out", "other"], &dir));
    let a = std::fs::read(dir.join("one/n0.gwr.json")).expect("reads");
    let c = std::fs::read(dir.join("other/n0.gwr.json")).expect("reads");
    assert!(a != c);
}

/// The default scenario, run once on one thread and once on two (side by
/// side, as two processes), gives the same bytes; the two-thread run's
/// outputs are then checked for what the scenario declares.
#[test]
fn the_default_run_trains_the_declared_networks_the_same_on_one_and_two_threads() {
    let dir = temp_dir("cli-default");
    let runs = [("1", "one"), ("2", "out")].map(|(threads, out)| {
        Command::new(env!("CARGO_BIN_EXE_affcore"))
            .args(["run", "--threads", threads, "--out", out])
            .current_dir(&dir)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("the binary runs")
    });
    let [one, out] = runs.map(|run| ok(&run.wait_with_output().expect("the run ends")));
    assert!(one.contains("time-perception-patient"), "{one}");
    assert!(out.contains("time-perception-patient"), "{out}");
    // The run ends with each experiment's finding beside the paper's, and
    // where the report is.
    for start in [
        "mood-experiment: ",
        "pretrain: the trained policy: ",
        "study: ",
        "report: ",
    ] {
        let line = |said: &str| {
            said.lines()
                .find(|l| l.starts_with(start))
                .map(str::to_owned)
        };
        assert!(line(&out).is_some(), "no `{start}` line: {out}");
        if start != "report: " {
            assert_eq!(line(&one), line(&out), "differs between 1 and 2 threads");
        }
    }
    assert!(out.contains("(paper 8.71 / 9.35 / 8.33)"), "{out}");
    let files = files_under(&dir.join("one"));
    assert!(files.len() >= 8, "{files:?}");
    assert!(
        files
            .iter()
            .any(|f| f.ends_with("pretrain/policy.safetensors"))
    );
    for f in files {
        let a = std::fs::read(dir.join("one").join(&f)).expect("reads");
        let b = std::fs::read(dir.join("out").join(&f)).expect("reads");
        assert!(a == b, "{f:?} differs between 1 and 2 threads");
    }
    let summary: RunSummary = read_json(&dir.join("out/summary.json"));
    let nets = &summary.networks;
    let names: Vec<&str> = nets.iter().map(|n| n.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "perception-gwr",
            "social-conditioning-excitatory",
            "social-conditioning-inhibitory",
            "time-perception-patient",
            "time-perception-impatient",
            "blobs-reference"
        ]
    );
    // The patient core under the paper's table: grows, then is pruned back to two.
    assert_eq!((nets[3].neurons, nets[3].edges), (2, 1));
    // Social conditioning: most excitatory prototypes are high-arousal, most
    // inhibitory ones low-arousal.
    let arousal = |i: usize| nets[i].prototype_arousal.expect("prototype arousal");
    assert!(arousal(1).above_0_3 > 0.5);
    assert!(arousal(2).below_0_05 > 0.5);
    assert!(nets[0].prototype_arousal.is_none());
    for n in nets {
        let file = dir.join("out").join(&n.file);
        affcore_gwr::file::load::<f32>(&file).expect("saved network loads");
    }
    // The Perception-GWR carries arousal-valence labels from its readout.
    let readout = nets[0].readout.as_ref().expect("a readout");
    assert!(readout.ccc_arousal > 0.8 && readout.ccc_valence > 0.8);
    let net =
        affcore_gwr::file::load::<f32>(&dir.join("out/perception-gwr.gwr.json")).expect("loads");
    assert_eq!(net.label_dim(), 2);
    assert!(
        net.labels().iter().all(|v| v.abs() < 1.5) && net.labels().iter().any(|v| v.abs() > 0.3)
    );
    let file: ReadoutFile = read_json(&dir.join("out/perception-gwr.readout.json"));
    assert_eq!((file.dim, file.weights.len()), (200, 400));
    assert_eq!(
        (file.ccc_arousal, file.ccc_valence),
        (readout.ccc_arousal, readout.ccc_valence)
    );
    let report = std::fs::read_to_string(dir.join("out/report.md")).expect("report");
    assert!(report.contains("| time-perception-patient |") && report.contains("## Readouts"));
    // The default run includes the mood-under-cores experiment.
    let mood = summary
        .experiments
        .of::<affcore::experiments::mood::Mood>()
        .expect("reads")
        .expect("the mood experiment");
    assert_eq!(mood.conditions.len(), 9);
    assert_eq!(mood.samples_per_condition, 40);
    assert_eq!(mood.replications.as_ref().map(|r| r.count), Some(20));
    // With both experiments, each writes into a folder of its own.
    assert!(dir.join("out/mood/mood_samples.csv").exists());
    assert!(dir.join("out/mood/results.json").exists());
    assert!(dir.join("out/pretrain/policy.safetensors").exists());
    assert!(dir.join("out/pretrain/learning.png").exists());
    assert!(report.contains("## Mood formation under affective core influence"));
    assert!(report.contains("## Pre-training the negotiation policy"));
}

#[test]
fn check_refuses_an_unknown_field_with_its_line() {
    let dir = temp_dir("cli-check");
    std::fs::write(dir.join("s.toml"), "name = \"s\"\nsede = 3\n").expect("writes");
    let out = affcore(&["check", "s.toml"], &dir);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("s.toml") && err.contains("line 2") && err.contains("unknown field `sede`"),
        "{err}"
    );
}

/// Every file under `root`, relative to it, sorted.
fn files_under(root: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let mut folders = vec![root.to_owned()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).expect("outputs") {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                folders.push(path);
            } else {
                out.push(path.strip_prefix(root).expect("inside").to_owned());
            }
        }
    }
    out.sort();
    out
}

/// Runs the test scenario `name` with 1 thread into `one/` and with 2 into
/// `two/` of a fresh folder, which it returns.
pub fn run_on_one_and_two_threads(name: &str, tag: &str) -> std::path::PathBuf {
    let dir = temp_dir(tag);
    let scenario = data_path(name);
    let scenario = scenario.to_str().expect("utf-8");
    for (threads, out) in [("1", "one"), ("2", "two")] {
        ok(&affcore(
            &["run", scenario, "--threads", threads, "--out", out],
            &dir,
        ));
    }
    dir
}

/// Asserts that `files` are byte-identical in `one/` and `two/` of `dir`.
pub fn same_in_both(dir: &Path, files: &[&str]) {
    for f in files {
        let a = std::fs::read(dir.join("one").join(f)).expect("reads");
        let b = std::fs::read(dir.join("two").join(f)).expect("reads");
        assert!(a == b, "{f} differs between 1 and 2 threads");
    }
}

#[test]
fn the_mood_experiment_writes_its_table_samples_and_figures() {
    let dir = run_on_one_and_two_threads("mood-small.toml", "cli-mood");
    let out = dir.join("one");
    let results: MoodResults = read_json(&out.join("results.json"));
    let conditions = &results.conditions;
    let names: Vec<&str> = conditions.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "no-core",
            "excitatory",
            "inhibitory",
            "patient",
            "impatient",
            "patient-excitatory",
            "patient-inhibitory",
            "impatient-excitatory",
            "impatient-inhibitory"
        ]
    );
    assert_eq!(conditions[0].time_perception, "none");
    assert!(conditions[0].arousal.u.is_none());
    assert_eq!(conditions[8].time_perception, "impatient");
    assert_eq!(conditions[8].social_conditioning, "inhibitory");
    for c in &conditions[1..] {
        for side in [&c.arousal, &c.valence] {
            let u = side.u.expect("u");
            let p = side.p.expect("p");
            assert!(
                (0.0..=64.0).contains(&u) && (0.0..=1.0).contains(&p),
                "{c:?}"
            );
            assert!(side.median.abs() <= 1.0);
        }
    }
    let findings = &results.findings;
    assert_eq!(findings.len(), 8);
    // The paper's significance pattern, counted again from the table.
    let paper: [(&str, bool, bool); 8] = [
        ("excitatory", true, false),
        ("inhibitory", true, false),
        ("patient", false, true),
        ("impatient", true, true),
        ("patient-excitatory", true, false),
        ("patient-inhibitory", true, false),
        ("impatient-excitatory", false, true),
        ("impatient-inhibitory", true, true),
    ];
    let significant = |c: &Comparison| c.p.is_some_and(|p| p < 0.05);
    let matches: usize = paper
        .iter()
        .map(|(name, a, v)| {
            let c = conditions
                .iter()
                .find(|c| c.name == *name)
                .expect("condition");
            usize::from(significant(&c.arousal) == *a) + usize::from(significant(&c.valence) == *v)
        })
        .sum();
    assert_eq!(results.pattern_matches, matches);
    let replications = results.replications.as_ref().expect("replications");
    assert_eq!(replications.count, 3);
    assert_eq!(replications.pattern_matches.len(), 3);
    assert_eq!(
        replications.pattern_matches[0], matches,
        "the main run first"
    );
    for (f, tally) in findings.iter().zip(&replications.findings) {
        assert_eq!(f.claim, tally.claim);
        assert!(tally.holds <= 3);
        if f.holds {
            assert!(tally.holds >= 1, "the main run is one of the replications");
        }
    }
    let csv = std::fs::read_to_string(out.join("mood_samples.csv")).expect("samples");
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("condition,clip,chunk,arousal,valence"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 9 * 8, "one sample per clip and condition");
    assert!(rows.iter().all(|r| r.len() == 5 && r[2] == "7"));
    for png in [
        "mood_arousal.png",
        "mood_valence.png",
        "mood_over_interaction.png",
        "time_perception.png",
        "social_conditioning.png",
    ] {
        let bytes = std::fs::read(out.join(png)).expect(png);
        assert!(bytes.starts_with(b"\x89PNG"), "{png}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).expect("report");
    assert!(
        report.contains("## Mood formation under affective core influence")
            && report.contains("| impatient-inhibitory |")
            && report.contains("What this run shows"),
        "{report}"
    );
    same_in_both(
        &dir,
        &[
            "results.json",
            "mood_samples.csv",
            "mood_arousal.png",
            "report.md",
        ],
    );
}

#[test]
fn pretraining_writes_the_policy_the_curve_and_the_figure() {
    // The replications run in parallel: the same on one and two threads.
    let dir = run_on_one_and_two_threads("pretrain-small.toml", "cli-pretrain");
    same_in_both(&dir, &["results.json", "policy.safetensors"]);
    let out = dir.join("one");
    let results: PretrainResults = read_json(&out.join("results.json"));
    let f = &results.final_;
    assert!((0.0..=1.0).contains(&f.mean_offer) && (1.0..=20.0).contains(&f.mean_rounds));
    assert!((0.0..=1.0).contains(&f.acceptance_rate));
    // The policy and two replications from other seeds, each with its
    // figures and slopes.
    let reps = &results.replications;
    assert_eq!(reps.len(), 3);
    assert_ne!(reps[1].seed, reps[2].seed);
    for r in reps {
        assert!((1.0..=20.0).contains(&r.final_.mean_rounds));
        assert!(r.sensitivity.valence.is_finite());
    }
    assert_eq!(reps[0].final_, results.final_);
    let curve = &results.curve;
    assert_eq!(curve.len(), 150);
    assert_eq!(curve[0].episode, 1);
    let last = curve[149];
    assert!(last.reward.is_finite() && last.offer.is_finite() && last.rounds >= 1);
    // 4 clips x 8 chunks x 2 winners perceived, 50 random.
    assert_eq!(results.start_states, [64, 50]);
    assert!(
        std::fs::read(out.join("learning.png"))
            .expect("figure")
            .starts_with(b"\x89PNG")
    );
    let device = affcore::learning::ddpg::learning_device();
    affcore::learning::policy_file::load(&out.join("policy.safetensors"), &device)
        .expect("the policy loads");
    let report = std::fs::read_to_string(out.join("report.md")).expect("report");
    assert!(
        report.contains("## Pre-training the negotiation policy"),
        "{report}"
    );
    let summary: RunSummary = read_json(&out.join("summary.json"));
    let pretrain = summary
        .experiments
        .of::<affcore::experiments::pretrain::Pretrain>()
        .expect("reads")
        .expect("the pre-training's summary");
    assert_eq!(pretrain.final_, results.final_);
}

/// A negative number to a numeric option reaches the option's own check:
/// a count says it is negative (exit 2, as clap's usage errors), a real
/// number gets its field's range (exit 65), instead of clap's bare "unexpected
/// argument '-1'".
#[test]
fn negative_numbers_to_numeric_options_name_the_option_and_its_range() {
    let dir = temp_dir("cli-negative");
    let blobs = data_path("gwr-blobs.csv");
    let blobs = blobs.to_str().expect("utf-8");
    let out = affcore(&["gwr", "train", "--data", blobs, "--epochs", "-1"], &dir);
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(
        e.contains("invalid value '-1' for '--epochs <EPOCHS>'") && e.contains("-1 is negative"),
        "{e}"
    );
    let out = affcore(&["run", "--seed", "-5"], &dir);
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(
        e.contains("'--seed <SEED>'") && e.contains("-5 is negative"),
        "{e}"
    );
    let out = affcore(
        &[
            "mccnn",
            "train",
            "--data",
            ".",
            "--out",
            "m.json",
            "--learning-rate",
            "-0.5",
        ],
        &dir,
    );
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(65), "{e}");
    assert!(
        e.contains("field `learning-rate` = -0.5: must lie in (0, 1]"),
        "{e}"
    );
}

#[test]
fn exit_statuses_tell_usage_bad_input_and_failed_io_apart() {
    let dir = temp_dir("cli-exit");
    let status = |args: &[&str]| {
        let out = affcore(args, &dir);
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let good = data_path("crowd-small.toml");
    let good = good.to_str().expect("utf-8");
    std::fs::write(
        dir.join("bad.toml"),
        "name = \"bad\"\nseed = 1\nnonsense = 3\n",
    )
    .expect("writes");
    // Usage: an unknown option (clap's own 2).
    assert_eq!(status(&["run", "--no-such-option"]).0, Some(2));
    // Bad input: a scenario with an unknown field.
    let (code, _, err) = status(&["check", "bad.toml"]);
    assert_eq!(code, Some(65), "{err}");
    // Input that cannot be read, and an output folder that cannot be made
    // (not even by root: /proc takes no folders).
    let (code, _, err) = status(&["check", "missing.toml"]);
    assert_eq!(code, Some(74), "{err}");
    let (code, _, err) = status(&["run", good, "--out", "/proc/affcore-cannot-be-made"]);
    assert_eq!(code, Some(74), "{err}");
    // `check` reports every file in one pass, and exits with the worst.
    let (code, out, err) = status(&["check", "bad.toml", good, "missing.toml"]);
    assert_eq!(code, Some(74), "{err}");
    assert!(out.contains("crowd-small.toml: ok"), "{out}");
    assert!(
        err.contains("bad.toml") && err.contains("nonsense") && err.contains("missing.toml"),
        "{err}"
    );
    assert!(err.contains("2 of 3 scenario(s) refused"), "{err}");
}

#[test]
fn check_reports_every_bad_field_of_a_file_in_one_pass() {
    let dir = temp_dir("cli-check-every");
    let good = std::fs::read_to_string(data_path("mood-small.toml")).expect("reads");
    // Four bad fields: at the top level, in two networks, and a section
    // the scenario may not have, with fields of its own.
    let mut bad = good
        .replacen("seed = 7\n", "seed = \"seven\"\n", 1)
        .replacen("epochs = 3\n", "epochs = 3\ncolour = \"blue\"\n", 1)
        .replacen("epochs = 5\n", "epochs = -5\n", 1);
    bad.push_str("\n[unknown-section]\na = 1\nb = 2\n");
    assert_ne!(bad, good);
    std::fs::write(dir.join("bad.toml"), &bad).expect("writes");
    let out = affcore(&["check", "bad.toml"], &dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(65), "{err}");
    let line_of = |needle: &str| {
        1 + bad[..bad.find(needle).expect("in the file")]
            .matches('\n')
            .count()
    };
    for (field, needle) in [
        ("seed", "seed = \"seven\""),
        ("colour", "colour = \"blue\""),
        ("epochs", "epochs = -5"),
        ("unknown-section", "[unknown-section]"),
    ] {
        // Each is named with its line in the file as written.
        let at = format!("line {}", line_of(needle));
        assert!(
            err.lines()
                .any(|l| l.contains("TOML parse error") && l.contains(&at)),
            "{field} at {at}:\n{err}"
        );
        assert!(err.contains(field), "{field}:\n{err}");
    }
    assert_eq!(err.matches("error: ").count(), 1 + 4, "{err}");
    assert!(err.contains("1 of 1 scenario(s) refused"), "{err}");
    // A fixed file is ok again.
    std::fs::write(dir.join("good.toml"), &good).expect("writes");
    ok(&affcore(&["check", "good.toml"], &dir));
}

#[test]
fn completions_and_manual_pages_come_from_the_command_line_itself() {
    let dir = temp_dir("cli-generate");
    let script = ok(&affcore(&["completions", "bash"], &dir));
    for word in [
        "_affcore",
        "--threads",
        "--live-token",
        "completions",
        "merge",
    ] {
        assert!(script.contains(word), "the bash completion lacks {word}");
    }
    std::fs::write(dir.join("affcore.bash"), &script).expect("writes");
    let syntax = Command::new("bash")
        .args(["-n", "affcore.bash"])
        .current_dir(&dir)
        .output()
        .expect("bash runs");
    assert!(
        syntax.status.success(),
        "{}",
        String::from_utf8_lossy(&syntax.stderr)
    );
    for shell in ["zsh", "fish", "elvish", "powershell"] {
        assert!(
            !ok(&affcore(&["completions", shell], &dir)).is_empty(),
            "{shell}"
        );
    }
    assert_eq!(
        affcore(&["completions", "tcsh"], &dir).status.code(),
        Some(2)
    );
    let page = ok(&affcore(&["man"], &dir));
    assert!(
        page.starts_with(".ie") || page.contains(".TH affcore 1"),
        "{page}"
    );
    let said = ok(&affcore(&["man", "--out", "man"], &dir));
    for name in [
        "affcore.1",
        "affcore-run.1",
        "affcore-gwr-train.1",
        "affcore-check.1",
    ] {
        let text = std::fs::read_to_string(dir.join("man").join(name))
            .unwrap_or_else(|e| panic!("{name}: {e} ({said})"));
        assert!(text.contains(".TH"), "{name}");
    }
    let run = std::fs::read_to_string(dir.join("man/affcore-run.1")).expect("reads");
    assert!(run.contains("threads") && run.contains("record"), "{run}");
}
