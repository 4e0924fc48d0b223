//! `affcore run` on the large-scale GWR experiment, at a small size: the
//! results file's schema, the same network and labels for any thread
//! count, the back-end choice, and the GPU's agreement where there is one.

use affcore::experiments::large_gwr::{BackendResult, LargeGwrResults};

use crate::cli::{affcore, ok};
use crate::common::{data_path, read_json, temp_dir};

fn results(dir: &std::path::Path, out: &str) -> LargeGwrResults {
    read_json(&dir.join(out).join("results.json"))
}

fn backend<'a>(r: &'a LargeGwrResults, name: &str) -> Option<&'a BackendResult> {
    r.backends.iter().find(|b| b.name == name)
}

#[test]
fn the_large_gwr_experiment_labels_on_every_backend() {
    let dir = temp_dir("large-gwr");
    let scenario = data_path("large-gwr-small.toml");
    let scenario = scenario.to_str().expect("utf-8");
    for (threads, out) in [("1", "one"), ("2", "two")] {
        ok(&affcore(
            &[
                "run",
                scenario,
                "--threads",
                threads,
                "--out",
                out,
                "--backend",
                "cpu",
            ],
            &dir,
        ));
    }
    let (one, two) = (results(&dir, "one"), results(&dir, "two"));
    assert_eq!(one.neurons, 1500, "the map grows to its cap");
    assert_eq!(one.queries, 12000);
    assert_eq!(one.dim, 200);
    assert_eq!(
        (one.neurons, one.mean_distance, one.neurons_hit),
        (two.neurons, two.mean_distance, two.neurons_hit),
        "the labelling differs between 1 and 2 threads"
    );
    let (a, b) = (&one.training, &two.training);
    assert_eq!(
        (a.stats.steps, a.stats.batched, a.stats.direct, a.edges),
        (b.stats.steps, b.stats.batched, b.stats.direct, b.edges),
        "the training differs between 1 and 2 threads"
    );
    assert!(one.training.stats.batched > 3000);
    let cpu = backend(&one, "cpu").expect("a cpu entry");
    assert_eq!(cpu.queries, 12000);
    assert!(cpu.queries_per_second > 0.0);
    assert!(cpu.gflops > 0.0);
    assert!(
        backend(&one, "wgpu").is_none(),
        "--backend cpu uses the CPU alone"
    );
    // The batched labels are the sequential search's, distances included.
    let seq = &one.sequential;
    assert_eq!(seq.queries, 500);
    assert_eq!(seq.bmu_agreement, 1.0, "{seq:?}");
    assert!(seq.max_relative_distance_difference < 1e-6, "{seq:?}");
    let report = std::fs::read_to_string(dir.join("one").join("report.md")).expect("report");
    assert!(report.contains("## Large-scale GWR"), "{report}");
    assert!(
        report.contains("Against the sequential search of a GWR step, on the first 500 queries: BMU agreement 1.0000"),
        "{report}"
    );

    // Auto: the CPU labels everything unless a real GPU is found; any
    // adapter also labels the comparison sample.
    ok(&affcore(&["run", scenario, "--out", "auto"], &dir));
    let auto = results(&dir, "auto");
    let gpu_required = std::env::var("AFFCORE_REQUIRE_GPU").as_deref() == Ok("1");
    match backend(&auto, "wgpu") {
        Some(w) => {
            let agreement = w.bmu_agreement_with_cpu;
            assert!(agreement >= 0.999, "GPU agreement {agreement}");
            assert!(!w.adapter.is_empty());
            // The GPU trains the same network.
            ok(&affcore(
                &["run", scenario, "--out", "gpu", "--backend", "wgpu"],
                &dir,
            ));
            let gpu = results(&dir, "gpu");
            assert_eq!(gpu.training.backend, "wgpu");
            assert_eq!(gpu.neurons, one.neurons);
            assert_eq!(gpu.training.edges, one.training.edges);
            let (a, b) = (gpu.mean_distance, one.mean_distance);
            assert!((a - b).abs() <= 1e-6 * b, "{a} vs {b}");
            assert_eq!(backend(&gpu, "cpu").expect("cpu check").queries, 500);
            assert!(
                gpu.sequential.bmu_agreement >= 0.999,
                "{:?}",
                gpu.sequential
            );
        }
        None => assert!(
            !gpu_required,
            "AFFCORE_REQUIRE_GPU=1 but auto found no adapter"
        ),
    }
}

#[test]
fn a_bad_large_gwr_section_names_the_field() {
    let dir = temp_dir("large-gwr-bad");
    std::fs::write(
        dir.join("bad.toml"),
        "name = \"bad\"\n[large-gwr]\nsamples = 100\nneurons = 50\nqueries = 10\nbackend = \"tpu\"\n",
    )
    .expect("writes");
    let out = affcore(&["run", "bad.toml"], &dir);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("backend") && err.contains("tpu"), "{err}");
    std::fs::write(
        dir.join("gamma.toml"),
        "name = \"gamma\"\n[large-gwr]\nsamples = 100\nneurons = 50\nqueries = 10\nparams = { contexts = 2 }\n",
    )
    .expect("writes");
    let out = affcore(&["run", "gamma.toml"], &dir);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("params.contexts") && err.contains("large-gwr"),
        "{err}"
    );
    // `check` finds it without running anything.
    let out = affcore(&["check", "gamma.toml"], &dir);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("params.contexts") && err.contains("large-gwr"),
        "{err}"
    );
    let out = affcore(&["run", "bad.toml", "--backend", "tpu"], &dir);
    assert!(!out.status.success());
}
