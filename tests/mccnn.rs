//! The MCCNN: training on generated clips, held-out CCC, resuming from a
//! checkpoint, the model file's checks, features and the readout, one
//! channel alone, and the data folder's checks.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use affcore::learning::mccnn::data::{Dataset, SplitBy, read_clips, split};
use affcore::learning::mccnn::file::{load_checkpoint, load_model, parse_model, save_model};
use affcore::learning::mccnn::train::{Modalities, checkpoint_path, evaluate, train, untrained};
use affcore::learning::mccnn::{Architecture, DataSplit, Mccnn, MccnnConfig};

use affcore::engine::runner::RunSummary;
use affcore::experiments::media::{MediaResults, StimulusSource};
use affcore::experiments::mood::MoodResults;

use crate::cli::{affcore, ok};
use crate::common::{read_json, temp_dir};

/// 80 generated clips of 1 s (two chunks each) by 4 actors.
fn clips() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = temp_dir("mccnn-data");
        affcore::io::media::write_synthetic(&dir, 80, 3, 4, 1.0).expect("writes clips");
        dir
    })
}

fn dataset() -> &'static Dataset {
    static DATA: OnceLock<Dataset> = OnceLock::new();
    DATA.get_or_init(|| Dataset::load(clips()).expect("loads"))
}

fn config(epochs: usize) -> MccnnConfig {
    MccnnConfig {
        epochs,
        batch: 8,
        seed: 5,
        ..MccnnConfig::default()
    }
}

/// The model trained for 8 epochs, written once for the tests that need one.
fn trained() -> &'static Path {
    static MODEL: OnceLock<PathBuf> = OnceLock::new();
    MODEL.get_or_init(|| {
        let path = temp_dir("mccnn-model").join("model.safetensors");
        let t = train(dataset(), &config(8), &path, false, |_| {}).expect("trains");
        assert_eq!(t.model.header.training.epochs_done, 8);
        path
    })
}

/// Eight epochs on 48 training clips read arousal and valence of 16
/// held-out clips well (CCC above 0.8 each, the target on generated data;
/// an untrained network scores near 0),
/// and `eval` reproduces the score the training reported.
#[test]
fn training_on_generated_clips_reads_held_out_affect() {
    let model = load_model(trained()).expect("loads");
    let t = &model.header.training;
    assert_eq!(t.history.len(), 8);
    assert!(t.history[7].loss < t.history[0].loss, "{:?}", t.history);
    let scores = evaluate(trained(), clips(), DataSplit::Test, Modalities::Both).expect("scores");
    assert_eq!(scores.clips, 16, "20 % of 80 clips are held out");
    assert_eq!(scores.chunks, 32);
    assert!(
        scores.ccc_arousal > 0.8 && scores.ccc_valence > 0.8,
        "{scores:?}"
    );
    let blank = temp_dir("mccnn-untrained").join("m.safetensors");
    let mut untrained = untrained(Architecture::default(), 5);
    untrained.header.training.data_fingerprint = dataset().fingerprint();
    untrained.header.training.config.seed = 5;
    save_model(&untrained, &blank).expect("saves");
    let before = evaluate(&blank, clips(), DataSplit::Test, Modalities::Both).expect("scores");
    assert!(
        before.ccc_arousal.abs() < 0.3 && before.ccc_valence.abs() < 0.3,
        "{before:?}"
    );
}

/// Either channel alone still reads affect (modality dropout): the face
/// channel both dimensions, the voice at least arousal.
#[test]
fn either_channel_alone_reads_affect() {
    let face = evaluate(trained(), clips(), DataSplit::Test, Modalities::Face).expect("face");
    let audio = evaluate(trained(), clips(), DataSplit::Test, Modalities::Audio).expect("audio");
    assert!(face.ccc_arousal > 0.4 && face.ccc_valence > 0.4, "{face:?}");
    assert!(audio.ccc_arousal > 0.4, "{audio:?}");
    let both = evaluate(trained(), clips(), DataSplit::Test, Modalities::Both).expect("both");
    assert!(both.mean() > audio.mean(), "{both:?} {audio:?}");
    // A missing modality is the same as no input on that channel.
    let net = Mccnn::new(load_model(trained()).expect("loads"));
    let chunk = &dataset().chunks[0];
    let alone = net.predict([(chunk.face.as_deref(), None)]);
    let masked = net.predict_chunks(&[chunk], Modalities::Face);
    assert_eq!(alone, masked);
    let both = net.predict_chunks(&[chunk], Modalities::Both);
    assert_ne!(alone.affect, both.affect);
}

/// Training stopped after one epoch and resumed to two ends with the model
/// of an uninterrupted run, bit for bit; a checkpoint of other settings is
/// refused.
#[test]
fn a_resumed_run_ends_with_the_uninterrupted_model() {
    let dir = temp_dir("mccnn-resume");
    let small = |epochs| MccnnConfig {
        architecture: Architecture {
            face_filters: [2, 4],
            audio_filters: [2, 4],
        },
        ..config(epochs)
    };
    let whole = dir.join("whole.safetensors");
    let a = train(dataset(), &small(2), &whole, false, |_| {}).expect("trains");
    let parts = dir.join("parts.safetensors");
    train(dataset(), &small(1), &parts, false, |_| {}).expect("first epoch");
    let ck = load_checkpoint(&checkpoint_path(&parts)).expect("checkpoint");
    assert_eq!(ck.header.training.epochs_done, 1);
    let b = train(dataset(), &small(2), &parts, true, |_| {}).expect("resumes");
    assert_eq!(b.resumed_from, 1);
    assert_eq!(a.model.params, b.model.params);
    assert_eq!(a.model.header.training, b.model.header.training);
    assert_eq!(
        std::fs::read(&whole).expect("reads"),
        std::fs::read(&parts).expect("reads"),
        "the same bytes"
    );
    let mut other = small(2);
    other.learning_rate = 0.01;
    let err = format!(
        "{:#}",
        train(dataset(), &other, &parts, true, |_| {}).expect_err("refused")
    );
    assert!(err.contains("other settings"), "{err}");
}

/// A corrupt or mismatched model file is an error naming the file and the
/// field, never a panic.
#[test]
fn broken_model_files_are_named() {
    let dir = temp_dir("mccnn-files");
    let model = untrained(Architecture::default(), 1);
    let good = dir.join("good.safetensors");
    save_model(&model, &good).expect("saves");
    let bytes = std::fs::read(&good).expect("reads");
    assert_eq!(parse_model(&bytes, "good").expect("parses"), model);
    let err = |data: &[u8]| {
        format!(
            "{}",
            parse_model(data, "m.safetensors").expect_err("refused")
        )
    };
    let e = err(&bytes[..bytes.len() / 2]);
    assert!(
        e.contains("m.safetensors") && e.contains("not a safetensors"),
        "{e}"
    );
    // A tensor the architecture does not have (a checkpoint's optimiser
    // state in a model file).
    let e = err(&crate::common::with_extra_tensor(
        &bytes,
        "adam.m.face.conv1.weight",
    ));
    assert!(
        e.contains("m.safetensors")
            && e.contains("adam.m.face.conv1.weight")
            && e.contains("not a tensor of this architecture"),
        "{e}"
    );
    // Another architecture in the header than in the tensors.
    let wrong = dir.join("wrong.safetensors");
    save_model(&model, &wrong).expect("saves");
    let text = std::fs::read(&wrong).expect("reads");
    let mut patched = text.clone();
    // The header's first `[8,16]` is the face channel's filters.
    let from = b"[8,16]";
    let to = b"[4,16]";
    let at = patched
        .windows(from.len())
        .position(|w| w == from)
        .expect("header");
    patched[at..at + from.len()].copy_from_slice(to);
    let e = err(&patched);
    assert!(
        e.contains("face.conv1.weight") && e.contains("shape"),
        "{e}"
    );
    // A NaN weight.
    let mut nan = model.clone();
    nan.params[2][7] = f32::NAN;
    let p = dir.join("nan.safetensors");
    save_model(&nan, &p).expect("saves");
    let e = format!("{}", load_model(&p).expect_err("refused"));
    assert!(
        e.contains("face.excitatory.weight") && e.contains("NaN"),
        "{e}"
    );
    // A checkpoint given as a model, and another program's safetensors.
    let ck = dir.join("c.safetensors");
    train(
        dataset(),
        &MccnnConfig {
            architecture: Architecture {
                face_filters: [1, 1],
                audio_filters: [1, 1],
            },
            ..config(1)
        },
        &ck,
        false,
        |_| {},
    )
    .expect("trains");
    let e = format!(
        "{}",
        load_model(&checkpoint_path(&ck)).expect_err("refused")
    );
    assert!(e.contains("kind") && e.contains("checkpoint"), "{e}");
    let policy = dir.join("policy.safetensors");
    let actor = affcore::learning::ddpg::Ddpg::new(Default::default()).actor;
    affcore::learning::policy_file::save(&actor, 0.1, &policy).expect("saves");
    let e = format!("{}", load_model(&policy).expect_err("refused"));
    assert!(
        e.contains("affcore-mccnn") && e.contains("not an MCCNN"),
        "{e}"
    );
    let out = affcore(
        &[
            "mccnn",
            "eval",
            "--model",
            policy.to_str().expect("utf-8"),
            "--data",
            clips().to_str().expect("utf-8"),
        ],
        &dir,
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("policy.safetensors"));
}

/// `mccnn eval --json` prints the keys; `mccnn features` writes a
/// 200-column row per chunk, and the output layer applied to those rows
/// (the Perception-GWR's readout) gives the network's own predictions.
#[test]
fn eval_and_features_from_the_command_line() {
    let dir = temp_dir("mccnn-cli");
    let (model, data) = (
        trained().to_str().expect("utf-8"),
        clips().to_str().expect("utf-8"),
    );
    let scores: affcore::learning::mccnn::train::Scores = serde_json::from_str(&ok(&affcore(
        &["mccnn", "eval", "--model", model, "--data", data, "--json"],
        &dir,
    )))
    .expect("the scores as JSON");
    assert_eq!(scores.clips, 16);
    assert!(scores.ccc_arousal.is_finite() && scores.ccc_valence.is_finite());
    ok(&affcore(
        &[
            "mccnn", "features", "--model", model, "--data", data, "--out", "f",
        ],
        &dir,
    ));
    let features = affcore::io::csv::read_csv(&dir.join("f/features.csv")).expect("features");
    assert_eq!(features.dim(), 200);
    assert_eq!(features.len(), dataset().chunks.len());
    let rows = std::fs::read_to_string(dir.join("f/chunks.csv")).expect("chunks");
    let net = Mccnn::new(load_model(trained()).expect("loads"));
    let readout = net.readout();
    for (f, line) in features.iter().zip(rows.lines().skip(1)) {
        let cols: Vec<&str> = line.split(',').collect();
        let predicted = [cols[4], cols[5]].map(|v| v.parse::<f64>().expect("number"));
        let av = readout.apply(f);
        assert!(
            (av[0] - predicted[0]).abs() < 1e-3 && (av[1] - predicted[1]).abs() < 1e-3,
            "{av:?} vs {predicted:?}"
        );
    }
    // burn's wgpu backend is a build option.
    if !cfg!(feature = "mccnn-wgpu") {
        let out = affcore(
            &[
                "mccnn",
                "eval",
                "--model",
                model,
                "--data",
                data,
                "--backend",
                "wgpu",
            ],
            &dir,
        );
        assert!(!out.status.success());
        assert!(String::from_utf8_lossy(&out.stderr).contains("--features mccnn-wgpu"));
    }
    // Other data than the model's: the held-out split is unknown.
    let other = temp_dir("mccnn-other");
    affcore::io::media::write_synthetic(&other, 5, 9, 2, 1.0).expect("writes");
    let out = affcore(
        &[
            "mccnn",
            "eval",
            "--model",
            model,
            "--data",
            other.to_str().expect("utf-8"),
        ],
        &dir,
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--split all"));
    ok(&affcore(
        &[
            "mccnn",
            "eval",
            "--model",
            model,
            "--data",
            other.to_str().expect("utf-8"),
            "--split",
            "all",
        ],
        &dir,
    ));
}

/// The split is 60/20/20 by clip, disjoint, the same for the same seed;
/// the front ends give the same chunks on one thread or two.
#[test]
fn clips_split_60_20_20_and_load_the_same_on_any_thread_count() {
    let clips = read_clips(clips()).expect("reads");
    let [a, b, c] = split(&clips, 7, SplitBy::Clip);
    assert_eq!((a.len(), b.len(), c.len()), (48, 16, 16));
    let mut all: Vec<usize> = a.iter().chain(&b).chain(&c).copied().collect();
    all.sort_unstable();
    assert_eq!(all, (0..80).collect::<Vec<_>>());
    assert_eq!(split(&clips, 7, SplitBy::Clip), [a, b, c.clone()]);
    assert_ne!(split(&clips, 8, SplitBy::Clip)[2], c);
    // By actor: 4 actors make 2 / 1 / 1 actors, each wholly in one split.
    let parts = split(&clips, 7, SplitBy::Actor);
    let actors = |p: &[usize]| {
        let mut a: Vec<&str> = p.iter().map(|&i| clips[i].actor.as_str()).collect();
        a.sort_unstable();
        a.dedup();
        a
    };
    assert_eq!(parts.each_ref().map(|p| actors(p).len()), [2, 1, 1]);
    assert_eq!(parts.iter().map(Vec::len).sum::<usize>(), 80);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let one = pool.install(|| Dataset::load(crate::mccnn::clips()).expect("loads"));
    assert_eq!(one.chunks, dataset().chunks);
}

/// A labels file with a bad header, a label out of range, a missing file or
/// a clip without media is refused with the file, line and field.
#[test]
fn bad_labels_files_are_named() {
    let dir = temp_dir("mccnn-labels");
    std::fs::create_dir_all(dir.join("c")).expect("dir");
    std::fs::copy(
        clips().join("clips/clip-0000/audio.wav"),
        dir.join("c/a.wav"),
    )
    .expect("copies");
    let check = |text: &str, needles: &[&str]| {
        std::fs::write(dir.join("labels.csv"), text).expect("writes");
        let e = format!("{:#}", read_clips(&dir).expect_err("refused"));
        for n in needles {
            assert!(e.contains(n), "{e} lacks {n}");
        }
    };
    let header = "clip,actor,arousal,valence,audio,frames\n";
    check("clip,arousal\n", &["labels.csv:1", "header"]);
    check(
        &format!("{header}x,1,1.5,0,c/a.wav,\n"),
        &["labels.csv:2", "arousal", "1.5"],
    );
    check(
        &format!("{header}x,1,0,zero,c/a.wav,\n"),
        &["valence", "zero"],
    );
    check(
        &format!("{header}x,1,0,0,c/b.wav,\n"),
        &["audio", "c/b.wav", "does not exist"],
    );
    check(&format!("{header}x,1,0,0,,\n"), &["neither"]);
    check(
        &format!("{header}x,1,0,0,c/a.wav,\nx,1,0,0,c/a.wav,\n"),
        &["labels.csv:3", "second clip"],
    );
    // Audio only is a valid clip: its chunks have no face.
    std::fs::write(
        dir.join("labels.csv"),
        format!("{header}x,1,0.5,-0.5,c/a.wav,\n"),
    )
    .expect("writes");
    let d = Dataset::load(&dir).expect("loads");
    assert_eq!(d.chunks.len(), 2);
    assert!(
        d.chunks
            .iter()
            .all(|c| c.face.is_none() && c.audio.is_some())
    );
}

/// The mood experiment on media: clips generated, the MCCNN trained, the
/// Perception-GWR on its features (labelled by its output layer), the
/// social cores on recorded clips of their band, the nine robots on the
/// held-out clips; the same files on one thread and two (`mccnn.json`
/// differs only in the training time and the folder).
#[test]
fn the_mood_experiment_runs_on_media_perception() {
    let dir = crate::cli::run_on_one_and_two_threads("mood-media-small.toml", "mccnn-mood");
    crate::cli::same_in_both(
        &dir,
        &[
            "results.json",
            "mood_samples.csv",
            "perception-gwr.gwr.json",
            "excitatory.gwr.json",
            "media/mccnn.safetensors",
            "media/clips/labels.csv",
        ],
    );
    let out = dir.join("one");
    let media: MediaResults = read_json(&out.join("media/mccnn.json"));
    assert_eq!(media.clips, [24, 8, 8]);
    // The files it names are where the run's outputs went, not where the
    // run wrote them before moving them into place.
    let model = &media.model;
    assert!(
        model.ends_with("one/media/mccnn.safetensors") && dir.join(model).is_file(),
        "{model:?}"
    );
    for f in ["media/mccnn.json", "summary.json", "report.md"] {
        let text = std::fs::read_to_string(out.join(f)).expect("reads");
        assert!(
            !text.contains(affcore::io::output::STAGE_PREFIX),
            "{f} names the stage"
        );
    }
    assert_eq!(media.epochs[0], 4);
    assert!(!checkpoint_path(&out.join("media/mccnn.safetensors")).exists());
    assert!(
        !out.join("media/clips/clips").exists() && out.join("media/clips/labels.csv").exists(),
        "the generated media are removed once read, their labels kept"
    );
    let summary: RunSummary = read_json(&out.join("summary.json"));
    let perception = &summary.networks[0];
    assert_eq!(perception.name, "perception-gwr");
    // 24 training clips of 2 s: 4 chunks each (50 frames: 4 faces of 12).
    assert_eq!(perception.samples, 96);
    assert_eq!(
        perception.readout.as_ref().map(|r| r.ccc_arousal),
        Some(media.test[0].ccc_arousal)
    );
    let bands = [("excitatory", 0.0, 1.0), ("inhibitory", -1.0, 0.0)];
    for (i, (name, lo, hi)) in bands.iter().enumerate() {
        let net = &summary.networks[1 + i];
        assert_eq!(net.name, *name);
        let a = net.prototype_arousal.expect("prototype arousal");
        let mid = 0.5 * (a.min + a.max);
        assert!((*lo..=*hi).contains(&mid), "{name}: {a:?}");
    }
    let results: MoodResults = read_json(&out.join("results.json"));
    assert_eq!(results.source, StimulusSource::Media);
    assert_eq!(results.clips, 8, "every held-out clip");
    assert_eq!(results.chunks, 4);
    assert_eq!(results.conditions.len(), 9);
    let report = std::fs::read_to_string(out.join("report.md")).expect("report");
    assert!(report.contains("## Media perception (MCCNN)"), "{report}");
    assert!(report.contains("held-out recorded"), "{report}");
}

/// A scenario's media fields are checked before anything runs.
#[test]
fn media_scenario_mistakes_are_named() {
    let dir = temp_dir("mccnn-scenario");
    let base =
        std::fs::read_to_string(crate::common::data_path("mood-media-small.toml")).expect("reads");
    let check = |text: &str, needles: &[&str]| {
        let path = dir.join("s.toml");
        std::fs::write(&path, text).expect("writes");
        let e = format!(
            "{:#}",
            affcore::experiments::load_scenario(&path)
                .map_err(anyhow::Error::from)
                .and_then(|l| l.plan(None).map_err(anyhow::Error::from))
                .expect_err("refused")
        );
        for n in needles {
            assert!(e.contains(n), "{e} lacks {n}");
        }
    };
    let without_media = base.replace(
        "[media]\nsynth = { clips = 40, seed = 3, actors = 4, seconds = 2 }\ntrain = { epochs = 4, batch = 8, seed = 1 }\n",
        "",
    );
    assert_ne!(without_media, base);
    check(&without_media, &["data.media", "no `[media]` section"]);
    check(
        &base.replace("synth = {", "data = \"missing\"\nsynth = {"),
        &["media.data", "media.synth", "exactly one"],
    );
    check(
        &base.replace(
            "synth = { clips = 40, seed = 3, actors = 4, seconds = 2 }",
            "data = \"nowhere\"",
        ),
        &["media.data", "nowhere", "no such folder"],
    );
    check(
        &base.replace("epochs = 4, batch = 8", "epochs = 4, batch = 0"),
        &["media.train", "batch"],
    );
    check(
        &format!("{base}\n[pretrain]\nperception = \"perception-gwr\"\nepisodes = 10\n"),
        &["pretrain.perception", "features"],
    );
}
