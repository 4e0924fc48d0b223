//! Crowds of concurrent sessions: the same results whatever the thread
//! count and however they are sharded, the plain actor that plays them,
//! and the errors of shards that do not belong together.

use affcore::crowd::Shard;
use affcore_components::negotiation::PlainActor;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use crate::cli::{affcore, ok, run_on_one_and_two_threads, same_in_both};
use crate::common::{data_path, temp_dir};

#[test]
fn a_crowd_is_the_same_on_one_and_two_threads() {
    let dir = run_on_one_and_two_threads("crowd-small.toml", "crowd-threads");
    same_in_both(&dir, &["results.json", "sessions.csv", "report.md"]);
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("one/results.json")).expect("results"))
            .expect("json");
    assert_eq!(results["sessions"], 60);
    let conditions = results["conditions"].as_array().expect("conditions");
    let names: Vec<&str> = conditions
        .iter()
        .map(|c| c["condition"].as_str().expect("name"))
        .collect();
    assert_eq!(
        names,
        ["no-core", "patient-excitatory", "impatient-inhibitory"]
    );
    for c in conditions {
        assert_eq!(c["sessions"], 20);
        let rate = c["success_rate"].as_f64().expect("rate");
        assert!((0.0..=1.0).contains(&rate));
    }
    let csv = std::fs::read_to_string(dir.join("one/sessions.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 61);
    assert!(
        csv.lines()
            .skip(1)
            .all(|l| l.contains(",accepted,") || l.contains(",aborted,")),
        "every session ends"
    );
    let offers: u64 = results["offers"].as_u64().expect("offers");
    assert!(offers >= 60);
    // The first link of the paper's chain: the personality moves the
    // robot's mood in its direction. The patient, excitatory robot ends
    // more aroused than the No Core robot, the impatient, inhibitory one
    // calmer, and the two personalities differ by a large effect (here
    // about g = -2.2; at least 1 is asked).
    let arousal = |i: usize| {
        let e = &conditions[i]["mood_arousal"];
        let n = e["n"].as_f64().expect("n");
        let (m, se) = (
            e["mean"].as_f64().expect("mean"),
            e["se"].as_f64().expect("se"),
        );
        (m, se * n.sqrt(), n)
    };
    let (none, patient, impatient) = (arousal(0), arousal(1), arousal(2));
    assert!(patient.0 > none.0 && impatient.0 < none.0, "{conditions:?}");
    let pooled = (((patient.2 - 1.0) * patient.1.powi(2)
        + (impatient.2 - 1.0) * impatient.1.powi(2))
        / (patient.2 + impatient.2 - 2.0))
        .sqrt();
    let d = (impatient.0 - patient.0) / pooled;
    assert!(d <= -1.0, "arousal d {d}");
    // Every pair of conditions has its g.
    let pairs = results["hedges_g"].as_array().expect("pairs");
    assert_eq!(pairs.len(), 3);
    assert_eq!(
        (pairs[2]["a"].as_str(), pairs[2]["b"].as_str()),
        (Some("patient-excitatory"), Some("impatient-inhibitory"))
    );
}

#[test]
fn shards_merge_into_the_results_of_one_run() {
    let dir = temp_dir("crowd-shards");
    let scenario = data_path("crowd-small.toml");
    let s = scenario.to_str().expect("utf-8");
    ok(&affcore(&["run", s, "--out", "whole"], &dir));
    for part in ["0/3", "1/3", "2/3"] {
        let out = format!("shard-{}", &part[..1]);
        ok(&affcore(&["run", s, "--shard", part, "--out", &out], &dir));
        assert!(dir.join(&out).join("crowd-shard.json").is_file());
        assert!(!dir.join(&out).join("results.json").exists());
    }
    let merged = ok(&affcore(
        &["merge", "--out", "merged", "shard-2", "shard-0", "shard-1"],
        &dir,
    ));
    assert!(
        merged.contains("merged 60 sessions from 3 shards"),
        "{merged}"
    );
    for f in ["results.json", "sessions.csv"] {
        let a = std::fs::read(dir.join("whole").join(f)).expect("reads");
        let b = std::fs::read(dir.join("merged").join(f)).expect("reads");
        assert!(a == b, "{f}: merged shards differ from one run");
    }
    // A missing shard, a shard given twice, a shard of another crowd.
    let err = |args: &[&str]| {
        let out = affcore(args, &dir);
        assert!(!out.status.success(), "{args:?}");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = err(&["merge", "--out", "m1", "shard-0", "shard-1"]);
    assert!(e.contains("shard 2/3 is missing"), "{e}");
    let e = err(&["merge", "--out", "m2", "shard-0", "shard-1", "shard-1"]);
    assert!(e.contains("both are shard 1/3"), "{e}");
    ok(&affcore(
        &["run", s, "--shard", "1/3", "--seed", "8", "--out", "other"],
        &dir,
    ));
    let e = err(&["merge", "--out", "m3", "shard-0", "other", "shard-2"]);
    assert!(
        e.contains("not a shard of the same crowd") && e.contains("other"),
        "{e}"
    );
    std::fs::write(dir.join("junk.json"), "{\"format\": 3}").expect("writes");
    let e = err(&["merge", "--out", "m4", "junk.json"]);
    assert!(
        e.contains("junk.json") && e.contains("not a crowd shard file"),
        "{e}"
    );
}

#[test]
fn shard_arguments_are_checked() {
    assert_eq!(Shard::parse("2/5"), Ok(Shard { part: 2, count: 5 }));
    for bad in ["5/5", "1", "a/2", "1/0"] {
        assert!(Shard::parse(bad).is_err(), "{bad}");
    }
    let dir = temp_dir("crowd-shard-args");
    let study = data_path("study-small.toml");
    let out = affcore(
        &["run", study.to_str().expect("utf-8"), "--shard", "0/2"],
        &dir,
    );
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("--shard") && e.contains("no `[crowd]`"), "{e}");
    // A negative part is the shard's own error, not an unknown argument.
    let out = affcore(
        &["run", study.to_str().expect("utf-8"), "--shard", "-1/4"],
        &dir,
    );
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("`-1` is not a shard number"), "{e}");
}

#[test]
fn the_plain_actor_acts_as_the_trained_network() {
    use affcore::negotiation::ddpg::{Ddpg, DdpgConfig};
    let dir = temp_dir("plain-actor");
    let device = affcore::negotiation::ddpg::learning_device();
    let ddpg = Ddpg::new(DdpgConfig {
        seed: 11,
        ..DdpgConfig::default()
    });
    let path = dir.join("p.safetensors");
    affcore::negotiation::policy_file::save(&ddpg.actor, 0.2, &path).expect("saves");
    let loaded = affcore::negotiation::policy_file::load(&path, &device).expect("loads");
    let plain: &PlainActor = &loaded.plain;
    assert_eq!(plain.max_step, 0.2);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..200 {
        let state = [
            (2.0 * affcore_components::perception::unit(&mut rng) - 1.0) as f32,
            (2.0 * affcore_components::perception::unit(&mut rng) - 1.0) as f32,
            affcore_components::perception::unit(&mut rng) as f32,
            affcore_components::perception::unit(&mut rng) as f32,
        ];
        let a = plain.act(state);
        let b = ddpg.act(state);
        assert!((a - b).abs() < 1e-5, "{state:?}: {a} against {b}");
    }
}
