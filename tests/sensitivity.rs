//! Sensitivity: a scenario's `[[variant]]` readings run beside it on the
//! same networks, each running again only the experiments it reaches.

use affcore::engine::sensitivity::Reading as Findings;
use affcore::experiments::crowd::{Crowd, CrowdResults};
use affcore::experiments::mood::Mood;
use affcore::experiments::pretrain::Pretrain;
use affcore::experiments::study::Study;

use crate::cli::{affcore, run_on_one_and_two_threads, same_in_both};
use crate::common::{data_path, read_json, temp_dir};

fn row<'a>(rows: &'a [Findings], name: &str) -> &'a Findings {
    rows.iter()
        .find(|r| r.variant == name)
        .unwrap_or_else(|| panic!("no row {name}"))
}

#[test]
fn variants_run_again_only_the_experiments_their_changes_reach() {
    let dir = run_on_one_and_two_threads("sensitivity-small.toml", "sensitivity");
    same_in_both(&dir, &["sensitivity.json", "summary.json", "report.md"]);
    let out = dir.join("one");
    let rows: Vec<Findings> = read_json(&out.join("sensitivity.json"));
    let names: Vec<&str> = rows.iter().map(|r| r.variant.as_str()).collect();
    assert_eq!(
        names,
        [
            "default",
            "gamma-0.99",
            "watch-6",
            "every-chunk",
            "rejections-clock",
            "robot-mood"
        ]
    );
    let reran = |name: &str| row(&rows, name).reran.clone();
    assert!(reran("default").is_empty());
    assert_eq!(reran("gamma-0.99"), ["pretrain", "study", "crowd"]);
    assert_eq!(reran("watch-6"), ["study", "crowd"]);
    assert_eq!(reran("every-chunk"), ["mood-experiment"]);
    assert_eq!(reran("rejections-clock"), ["study", "crowd"]);
    assert_eq!(reran("robot-mood"), ["pretrain", "study", "crowd"]);
    let default = row(&rows, "default");
    assert_eq!(
        default.findings.keys().collect::<Vec<_>>(),
        ["mood-experiment", "pretrain", "study", "crowd"],
        "the default run has every experiment's findings, keyed by section"
    );
    let variants = out.join("variants");
    // Each variant's report holds the sections of what it ran again.
    let report = std::fs::read_to_string(variants.join("watch-6/report.md")).expect("report");
    assert!(report.contains("variant `watch-6`"), "{report}");
    assert!(
        report.contains("## Crowd") && !report.contains("## Pre-training"),
        "{report}"
    );
    // What a variant does not reach is the default's, figure for figure.
    let same = |name: &str, section: &str| {
        let r = row(&rows, name);
        let (f, d) = (&r.findings, &default.findings);
        match section {
            "mood" => {
                f.findings_of::<Mood>().expect("reads") == d.findings_of::<Mood>().expect("reads")
            }
            "pretrain" => {
                f.findings_of::<Pretrain>().expect("reads")
                    == d.findings_of::<Pretrain>().expect("reads")
            }
            "study" => {
                f.findings_of::<Study>().expect("reads") == d.findings_of::<Study>().expect("reads")
            }
            "crowd" => {
                f.findings_of::<Crowd>().expect("reads") == d.findings_of::<Crowd>().expect("reads")
            }
            other => panic!("section {other}"),
        }
    };
    for (name, kept) in [
        ("gamma-0.99", &["mood"][..]),
        ("watch-6", &["mood", "pretrain"][..]),
        ("every-chunk", &["pretrain", "study", "crowd"][..]),
        ("rejections-clock", &["mood", "pretrain"][..]),
    ] {
        for section in kept {
            assert!(same(name, section), "{name}: {section}");
        }
    }
    // What it reaches was played again with its change: another discount
    // trains other policies, and the sessions differ with what they watch.
    assert!(!same("gamma-0.99", "pretrain"));
    assert!(!same("robot-mood", "pretrain"));
    assert!(!same("watch-6", "crowd"));
    assert!(!same("every-chunk", "mood"));
    // The time core's clock reaches the impatient robots' moods (the
    // behaviour may not follow: the policy barely reads its mood).
    let by_chunks: CrowdResults = read_json(&out.join("crowd/results.json"));
    let by_rejections: CrowdResults =
        read_json(&variants.join("rejections-clock/crowd/results.json"));
    let arousal = |r: &CrowdResults, k: usize| r.conditions[k].mood_arousal;
    assert_eq!(by_chunks.conditions[2].condition, "impatient-inhibitory");
    assert_eq!(
        arousal(&by_chunks, 0),
        arousal(&by_rejections, 0),
        "No Core has no clock"
    );
    assert_ne!(arousal(&by_chunks, 2), arousal(&by_rejections, 2));
    assert_eq!(
        row(&rows, "watch-6").set,
        ["crowd.watch = 6", "study.watch = 6"]
    );
    // Each variant's files, only for what it ran, and its report.
    for (name, folders) in [
        ("gamma-0.99", &["pretrain", "study", "crowd"][..]),
        ("watch-6", &["study", "crowd"][..]),
        ("every-chunk", &["mood"][..]),
        ("rejections-clock", &["study", "crowd"][..]),
        ("robot-mood", &["pretrain", "study", "crowd"][..]),
    ] {
        let mut found: Vec<String> = std::fs::read_dir(variants.join(name))
            .expect("variant folder")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        found.sort();
        let mut expected: Vec<String> = folders.iter().map(|f| (*f).to_owned()).collect();
        expected.push("report.md".to_owned());
        expected.sort();
        assert_eq!(found, expected, "{name}");
    }
    // The default run's own files stay where they were.
    assert!(out.join("pretrain/policy.safetensors").is_file());
    let report = std::fs::read_to_string(out.join("report.md")).expect("report");
    assert!(report.contains("## Sensitivity"), "{report}");
    assert!(report.contains("| the discount | gamma-0.99 | pretrain.ddpg.gamma = 0.99 |"));
    let png = std::fs::read(out.join("sensitivity.png")).expect("figure");
    assert_eq!(&png[..4], b"\x89PNG");
    // The tallies count runs: the mood experiment's 2, the policies' 2, the
    // studies' 3.
    let findings = &default.findings;
    let mood = findings
        .findings_of::<Mood>()
        .expect("reads")
        .expect("mood findings");
    assert_eq!(mood.pattern_14.of, 2);
    let pretrain = findings
        .findings_of::<Pretrain>()
        .expect("reads")
        .expect("pre-training findings");
    assert_eq!(pretrain.as_the_paper.of, 2);
    let study = findings
        .findings_of::<Study>()
        .expect("reads")
        .expect("study findings");
    assert!(!study.directions.is_empty());
    for t in &study.directions {
        assert!(t.of <= 3);
    }
    let crowd = findings
        .findings_of::<Crowd>()
        .expect("reads")
        .expect("crowd findings");
    assert_eq!(crowd.sessions, 60);
}

#[test]
fn a_bad_variant_is_refused_with_its_name_and_field() {
    let dir = temp_dir("sensitivity-errors");
    let text = std::fs::read_to_string(data_path("sensitivity-small.toml")).expect("reads");
    let gamma = r#"set = { "pretrain.ddpg.gamma" = 0.99 }"#;
    assert!(text.contains(gamma));
    for (set, expected) in [
        (
            r#"set = { "pretrain.ddpg.gama" = 0.99 }"#,
            vec!["variant `gamma-0.99`", "unknown field `gama`"],
        ),
        (
            r#"set = { "seed" = 3 }"#,
            vec![
                "variant `gamma-0.99`",
                "field `set.\"seed\"`",
                "must start with one of",
            ],
        ),
        (
            r#"set = { "pretrain.ddpg.gamma" = 1.5 }"#,
            vec![
                "(variant `gamma-0.99`)",
                "field `pretrain.ddpg.gamma` = 1.5",
                "must lie in [0, 1]",
            ],
        ),
        (
            r#"set = { "pretrain" = 3 }"#,
            vec!["variant `gamma-0.99`", "not the whole section"],
        ),
        (
            "set = {}",
            vec!["variant `gamma-0.99`", "field `set` is empty"],
        ),
    ] {
        let path = dir.join("bad.toml");
        std::fs::write(&path, text.replace(gamma, set)).expect("writes");
        let out = affcore(&["check", path.to_str().expect("utf-8")], &dir);
        assert!(!out.status.success(), "{set} passed");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("bad.toml"), "{stderr}");
        for e in expected {
            assert!(stderr.contains(e), "{set}: {stderr}");
        }
    }
    let path = dir.join("twice.toml");
    std::fs::write(
        &path,
        text.replace(r#"name = "watch-6""#, r#"name = "gamma-0.99""#),
    )
    .expect("writes");
    let out = affcore(&["check", path.to_str().expect("utf-8")], &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("the name is used twice"), "{stderr}");
    // A variant cannot reach a section the scenario lacks.
    let path = dir.join("nosection.toml");
    let without_crowd = text.split("[crowd]").next().expect("head").to_owned()
        + &text[text.find("[[variant]]").expect("variants")..];
    std::fs::write(&path, without_crowd).expect("writes");
    let out = affcore(&["check", path.to_str().expect("utf-8")], &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("variant `watch-6`") && stderr.contains("has no `[crowd]` section"),
        "{stderr}"
    );
}

#[test]
fn a_path_sets_one_field_of_a_section() {
    use affcore::engine::sensitivity::varying;
    let sections = varying(&affcore::experiments::registry());
    assert_eq!(sections, ["mood-experiment", "pretrain", "study", "crowd"]);
    let set_path = |t: &mut toml::Table, path: &str, value| {
        affcore::engine::sensitivity::set_path(t, path, value, &sections)
    };
    let mut t: toml::Table = toml::from_str("[pretrain]\nepisodes = 3\n").expect("parses");
    set_path(&mut t, "pretrain.ddpg.gamma", toml::Value::Float(0.99)).expect("sets");
    assert_eq!(t["pretrain"]["ddpg"]["gamma"].as_float(), Some(0.99));
    assert_eq!(t["pretrain"]["episodes"].as_integer(), Some(3));
    set_path(&mut t, "pretrain.episodes", toml::Value::Integer(9)).expect("sets");
    assert_eq!(t["pretrain"]["episodes"].as_integer(), Some(9));
    for bad in [
        "seed",
        "study.watch",
        "pretrain",
        "pretrain..x",
        "pretrain.episodes.x",
    ] {
        assert!(
            set_path(&mut t, bad, toml::Value::Integer(1)).is_err(),
            "{bad}"
        );
    }
}
