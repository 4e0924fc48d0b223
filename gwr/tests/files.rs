//! Saved networks: round trips, atomic writes and clear errors.

use std::path::Path;

use affcore_gwr::{GwrParams, Network, TrainConfig, train};

use crate::common::{data, names_in};

fn trained(contexts: usize) -> Network<f64> {
    let params = GwrParams {
        contexts,
        ..GwrParams::reference()
    };
    let config = TrainConfig {
        epochs: 2,
        ..TrainConfig::default()
    };
    train(params, 0, &data("gwr-blobs.csv"), &config, |_| {})
        .expect("trains")
        .0
}

#[test]
fn a_saved_network_loads_identically_and_continues_identically() {
    let temp = tempfile::tempdir().expect("a temporary folder");
    let dir = temp.path();
    for contexts in [0, 3] {
        let mut original = trained(contexts);
        let path = dir.join(format!("k{contexts}.gwr.json"));
        affcore_gwr::file::save(&original, &path).expect("saves");
        let mut loaded = affcore_gwr::file::load::<f64>(&path).expect("loads");
        assert_eq!(loaded.weights(), original.weights());
        assert_eq!(loaded.habituation(), original.habituation());
        assert_eq!(loaded.edges().edges(), original.edges().edges());
        assert_eq!(loaded.previous_bmu(), original.previous_bmu());
        // The context state travels with the file: learning continues exactly.
        let (mut g1, mut g2) = (Vec::new(), Vec::new());
        for x in data("gwr-blobs.csv").iter().take(500) {
            let a = original.step(x, &mut g1).expect("steps");
            let b = loaded.step(x, &mut g2).expect("steps");
            assert_eq!(a, b);
        }
        assert_eq!(loaded.weights(), original.weights());
        assert_eq!(loaded.edges().edges(), original.edges().edges());
    }
    // f32 round trip.
    let params = GwrParams::reference();
    let samples = data("gwr-blobs.csv").convert::<f32>();
    let net = train(params, 0, &samples, &TrainConfig::default(), |_| {})
        .expect("trains")
        .0;
    let path = dir.join("f32.gwr.json");
    affcore_gwr::file::save(&net, &path).expect("saves");
    assert_eq!(
        affcore_gwr::file::precision_of(&path).expect("reads"),
        "f32"
    );
    assert_eq!(affcore_gwr::file::load::<f32>(&path).expect("loads"), net);
    assert_eq!(
        names_in(dir),
        ["f32.gwr.json", "k0.gwr.json", "k3.gwr.json"],
        "no temporary file is left behind"
    );
}

#[cfg(unix)]
#[test]
fn a_saved_network_has_a_new_files_mode_not_a_temporary_files() {
    use std::os::unix::fs::PermissionsExt as _;
    let temp = tempfile::tempdir().expect("a temporary folder");
    let plain = temp.path().join("plain");
    std::fs::File::create(&plain).expect("creates");
    let path = temp.path().join("net.gwr.json");
    affcore_gwr::file::save(&trained(0), &path).expect("saves");
    let mode = |p: &Path| std::fs::metadata(p).expect("metadata").permissions().mode() & 0o777;
    assert_eq!(
        mode(&path),
        mode(&plain),
        "the umask's mode, as File::create"
    );
}

fn load_error(text: &str) -> String {
    affcore_gwr::file::parse::<f64>(text, Path::new("net.gwr.json"))
        .expect_err("must be refused")
        .to_string()
}

#[test]
fn a_broken_network_file_is_a_clear_error() {
    let good = serde_json::to_value(affcore_gwr::file::to_file(&trained(0))).expect("serialises");
    let with = |field: &str, value: serde_json::Value| {
        let mut v = good.clone();
        v[field] = value;
        v.to_string()
    };
    let text = good.to_string();
    let cases = [
        (
            text[..text.len() / 2].to_owned(),
            "not an affcore network file",
        ),
        ("{\"hello\": 1}".to_owned(), "unknown field `hello`"),
        (with("format", "other".into()), "field `format`"),
        (with("version", 9.into()), "field `version` is 9"),
        (with("precision", "f16".into()), "field `precision`"),
        (
            with("weights", serde_json::json!([1.0, 2.0])),
            "field `weights`",
        ),
        (
            with("edges", serde_json::json!([[0, 999, 1]])),
            "field `edges`: edge 0 (0, 999)",
        ),
        (
            with("edges", serde_json::json!([[0, 1, 1], [1, 0, 2]])),
            "edge 1 is (1, 0): the smaller index comes first",
        ),
        (
            with("edges", serde_json::json!([[0, 1, 1], [0, 1, 2]])),
            "edge 1 (0, 1) follows (0, 1)",
        ),
        (
            with("edges", serde_json::json!([[0, 2, 1], [0, 1, 2]])),
            "edges are sorted",
        ),
        (
            with("edges", serde_json::json!([[1, 1, 1]])),
            "no edge to itself",
        ),
        (with("neurons", 3.into()), "field `neurons` is 3"),
        (
            with("previous_bmu", serde_json::json!([0.0])),
            "field `previous_bmu`",
        ),
        // Sizes whose products overflow: refused, not multiplied.
        (
            with("dim", serde_json::json!(1u64 << 63)),
            "x 9223372036854775808 dims is larger than any network",
        ),
        (
            with("dim", serde_json::json!(u64::MAX)),
            "larger than any network",
        ),
        (
            with("label_dim", serde_json::json!(1u64 << 62)),
            "field `label_dim`",
        ),
    ];
    for (text, want) in cases {
        let err = load_error(&text);
        assert!(err.starts_with("net.gwr.json: "), "{err}");
        assert!(err.contains(want), "{err:?} should mention {want:?}");
    }
    let mut v = good.clone();
    v["habituation"][0] = serde_json::json!(2.0);
    assert!(load_error(&v.to_string()).contains("field `habituation`: value 0 is 2"));
    let mut v = good.clone();
    v["params"]["activation-threshold"] = serde_json::json!(7.0);
    assert!(load_error(&v.to_string()).contains("activation-threshold"));
    let missing =
        affcore_gwr::file::load::<f64>(Path::new("/nonexistent/x.gwr.json")).expect_err("no file");
    assert!(missing.to_string().starts_with("/nonexistent/x.gwr.json: "));
}
