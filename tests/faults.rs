//! Faults: a run killed while it records, reruns into the same folder,
//! interrupted recordings recovered, writes onto what is not a file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::cli::{affcore, ok};
use crate::common::{data_path, temp_dir};

/// The error output of a command that must fail.
fn refused(args: &[&str], dir: &Path) -> String {
    let r = affcore(args, dir);
    assert!(!r.status.success(), "{args:?} succeeded");
    String::from_utf8_lossy(&r.stderr).into_owned()
}

/// Every file under `root` with its bytes, leaving out interrupted runs'
/// stages.
fn snapshot(root: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut folders = vec![root.to_owned()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).expect("outputs") {
            let path = entry.expect("entry").path();
            let name = path.file_name().expect("name").to_string_lossy();
            if name.starts_with(affcore::io::output::STAGE_PREFIX) {
                continue;
            }
            if path.is_dir() {
                folders.push(path);
            } else {
                let bytes = std::fs::read(&path).expect("reads");
                files.insert(path.strip_prefix(root).expect("inside").to_owned(), bytes);
            }
        }
    }
    files
}

/// The small study with `n` participants in each condition: long enough
/// to be killed while it records.
fn long_study(dir: &Path, n: usize) -> PathBuf {
    let text = std::fs::read_to_string(data_path("study-small.toml")).expect("scenario");
    let text = text
        .replace(
            "patient-high-arousal = 4",
            &format!("patient-high-arousal = {n}"),
        )
        .replace(
            "impatient-low-arousal = 3",
            &format!("impatient-low-arousal = {n}"),
        )
        .replace("name = \"study-small\"", "name = \"study-long\"");
    let path = dir.join("study-long.toml");
    std::fs::write(&path, text).expect("writes");
    path
}

/// The stages of interrupted runs in `out`.
fn stages(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out)
        .expect("out")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name().is_some_and(|n| {
                n.to_string_lossy()
                    .starts_with(affcore::io::output::STAGE_PREFIX)
            })
        })
        .collect();
    v.sort();
    v
}

/// Waits (up to 300 s) until the run `child` writes into `out` has a
/// recording of more than `bytes` in its stage; returns the stage.
fn recording_over(child: &mut std::process::Child, out: &Path, bytes: u64) -> PathBuf {
    let started = Instant::now();
    loop {
        let found = stages(out).into_iter().find(|s| {
            std::fs::metadata(s.join("recording.mcap.partial")).is_ok_and(|m| m.len() > bytes)
        });
        if let Some(stage) = found {
            return stage;
        }
        if let Some(status) = child.try_wait().expect("waits") {
            panic!("the long run ended ({status}) before its recording reached {bytes} bytes");
        }
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "no recording after 300 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Messages in a recording read strictly (footer, summary and end magic
/// required, as the official readers' default mode does).
fn strict_messages(path: &Path) -> Result<usize, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let summary = mcap::Summary::read(&bytes)
        .map_err(|e| e.to_string())?
        .ok_or("no summary")?;
    let mut n = 0;
    for m in mcap::MessageStream::new(&bytes).map_err(|e| e.to_string())? {
        m.map_err(|e| e.to_string())?;
        n += 1;
    }
    let counted = summary.stats.map_or(0, |s| s.message_count as usize);
    if counted != n {
        return Err(format!(
            "statistics count {counted} messages, the file holds {n}"
        ));
    }
    Ok(n)
}

/// A fresh folder with the small study run into its `out`.
fn small_study_run(tag: &str) -> (PathBuf, PathBuf) {
    let dir = temp_dir(tag);
    let out = dir.join("out");
    let small = data_path("study-small.toml");
    ok(&affcore(
        &[
            "run",
            small.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
        ],
        &dir,
    ));
    (dir, out)
}

#[test]
fn a_killed_run_leaves_the_earlier_results_whole_and_its_recording_recoverable() {
    // The earlier results: the small study with its recording and NICO's
    // commands.
    let (dir, out) = small_study_run("faults-kill");
    let out_arg = out.to_str().expect("utf-8");
    let small = data_path("study-small.toml");
    let before = snapshot(&out);
    assert!(
        before.contains_key(Path::new("recording.mcap")),
        "{:?}",
        before.keys()
    );
    assert!(before.contains_key(Path::new("nico-commands.jsonl")));
    // A longer study into the same folder, killed once its recording has
    // written a few chunks.
    let long = long_study(&dir, 2_000);
    let mut child = Command::new(env!("CARGO_BIN_EXE_affcore"))
        .args(["run", long.to_str().expect("utf-8"), "--out", out_arg])
        .current_dir(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("starts");
    let partial = recording_over(&mut child, &out, 3 << 20).join("recording.mcap.partial");
    child.kill().expect("killed");
    child.wait().expect("reaped");
    // The earlier results are byte for byte as they were.
    assert_eq!(
        snapshot(&out),
        before,
        "the killed run changed the earlier results"
    );
    // The cut recording does not open strictly; recovered, it does.
    assert!(strict_messages(&partial).is_err());
    let said = ok(&affcore(
        &["recover", partial.to_str().expect("utf-8")],
        &dir,
    ));
    let recovered = partial.with_file_name("recording.mcap");
    // Cut inside a record or between records (the writer keeps a chunk in
    // memory until it is whole), never complete.
    assert!(
        said.contains("reading stopped at") || said.contains("ended without its summary"),
        "{said}"
    );
    let n = strict_messages(&recovered).expect("the recovered recording opens");
    assert!(n > 1000, "{n} messages");
    assert!(said.contains(&format!("recovered {n} messages")), "{said}");
    // Recovering again refuses to overwrite without --force.
    let again = affcore(&["recover", partial.to_str().expect("utf-8")], &dir);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    // A complete recording recovers as itself, message for message.
    let complete = out.join("recording.mcap");
    let copy = dir.join("copy.mcap");
    let said = ok(&affcore(
        &[
            "recover",
            complete.to_str().expect("utf-8"),
            "--out",
            copy.to_str().expect("utf-8"),
        ],
        &dir,
    ));
    assert!(said.contains("the input was complete"), "{said}");
    assert_eq!(strict_messages(&copy), strict_messages(&complete));
    // A rerun names the interrupted run's folder and leaves it alone.
    let rerun = affcore(
        &["run", small.to_str().expect("utf-8"), "--out", out_arg],
        &dir,
    );
    ok(&rerun);
    let stderr = String::from_utf8_lossy(&rerun.stderr);
    assert!(stderr.contains("interrupted run"), "{stderr}");
    assert!(partial.exists());
    assert_eq!(
        snapshot(&out),
        before,
        "the same run again gives the same files"
    );
}

/// SIGTERM stops a study at its next chunk: the recording is closed as a
/// complete file in the run's stage (it opens strictly, without `affcore
/// recover`), the earlier results stay as they were, and the exit code is
/// 143 (128 + SIGTERM).
#[test]
fn a_study_stopped_by_sigterm_closes_its_recording_and_exits_143() {
    let (dir, out) = small_study_run("faults-sigterm");
    let before = snapshot(&out);
    let long = long_study(&dir, 2_000);
    let mut child = Command::new(env!("CARGO_BIN_EXE_affcore"))
        .args([
            "run",
            long.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
        ])
        .current_dir(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let stage = recording_over(&mut child, &out, 1 << 20);
    crate::common::terminate(&child);
    let ended = child.wait_with_output().expect("ends");
    let said = String::from_utf8_lossy(&ended.stderr);
    assert_eq!(ended.status.code(), Some(143), "{said}");
    assert!(
        said.contains("stopped by SIGTERM at a chunk boundary")
            && said.contains(&stage.display().to_string()),
        "{said}"
    );
    assert_eq!(
        snapshot(&out),
        before,
        "the stopped run changed the results"
    );
    assert!(!stage.join("recording.mcap.partial").exists());
    let n = strict_messages(&stage.join("recording.mcap")).expect("a complete recording");
    assert!(n > 1000, "{n} messages");
}

#[test]
fn a_run_stopped_while_its_networks_train_exits_143() {
    use std::io::BufRead as _;
    let dir = temp_dir("faults-sigterm-training");
    // Training long enough to be stopped in it (900,000 steps).
    let text = std::fs::read_to_string(data_path("crowd-small.toml"))
        .expect("scenario")
        .replacen("epochs = 3\n", "epochs = 300\n", 1);
    std::fs::write(dir.join("long.toml"), text).expect("writes");
    let mut child = Command::new(env!("CARGO_BIN_EXE_affcore"))
        .args(["run", "long.toml", "--out", "out", "--threads", "1"])
        .env("AFFCORE_PROGRESS_SECONDS", "0")
        .current_dir(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let mut stderr = std::io::BufReader::new(child.stderr.take().expect("stderr"));
    let mut said = String::new();
    while !said.contains(" samples at ") {
        let mut line = String::new();
        assert!(
            stderr.read_line(&mut line).expect("reads") > 0,
            "ended before training: {said}"
        );
        said.push_str(&line);
    }
    crate::common::terminate(&child);
    std::io::Read::read_to_string(&mut stderr, &mut said).expect("reads");
    let status = child.wait().expect("ends");
    // Before, a stop in training was boxed where it could not be found:
    // the run exited 1 as if it had failed.
    assert_eq!(status.code(), Some(143), "{said}");
    assert!(said.contains("stopped by SIGTERM"), "{said}");
    assert!(!dir.join("out/summary.json").exists());
}

/// A symbolic link planted where a recording's `.partial` goes (outside
/// the output folder, where no stage protects it) is replaced, never
/// written through.
#[test]
fn a_link_planted_at_a_partial_recording_is_not_written_through() {
    let dir = temp_dir("faults-planted-partial");
    let victim = dir.join("victim.txt");
    std::fs::write(&victim, "not a recording").expect("writes");
    std::os::unix::fs::symlink(&victim, dir.join("study.mcap.partial")).expect("links");
    let small = data_path("study-small.toml");
    ok(&affcore(
        &[
            "run",
            small.to_str().expect("utf-8"),
            "--out",
            "out",
            "--record",
            "study.mcap",
        ],
        &dir,
    ));
    assert_eq!(
        std::fs::read_to_string(&victim).expect("reads"),
        "not a recording"
    );
    assert!(strict_messages(&dir.join("study.mcap")).expect("a recording") > 100);
    assert!(std::fs::symlink_metadata(dir.join("study.mcap.partial")).is_err());
}

#[test]
fn a_rerun_replaces_the_files_of_the_earlier_run_and_keeps_the_users() {
    let (dir, out) = small_study_run("faults-rerun");
    let out_arg = out.to_str().expect("utf-8");
    let small = data_path("study-small.toml");
    std::fs::write(out.join("my-notes.txt"), "mine").expect("writes");
    // A scenario without the study: the study's files go, the user's stay.
    let text = std::fs::read_to_string(&small).expect("scenario");
    let cut = text.find("[pretrain]").expect("pretrain section");
    let networks_only = dir.join("networks-only.toml");
    std::fs::write(&networks_only, &text[..cut]).expect("writes");
    ok(&affcore(
        &[
            "run",
            networks_only.to_str().expect("utf-8"),
            "--out",
            out_arg,
        ],
        &dir,
    ));
    let files = snapshot(&out);
    assert!(files.contains_key(Path::new("my-notes.txt")));
    assert!(files.contains_key(Path::new("summary.json")));
    for gone in [
        "recording.mcap",
        "nico-commands.jsonl",
        "results.json",
        "pretrain/policy.safetensors",
    ] {
        assert!(
            !files.contains_key(Path::new(gone)),
            "{gone} left from the earlier run"
        );
    }
    assert!(
        !out.join("pretrain").exists(),
        "an empty folder left behind"
    );
    assert!(stages(&out).is_empty());
}

#[test]
fn a_failed_run_says_where_its_partial_outputs_are() {
    let dir = temp_dir("faults-failed");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).expect("out");
    std::fs::write(out.join("summary.json"), "earlier").expect("writes");
    // The recording's folder cannot be made (a file is in its way): the run
    // fails at the study, after the networks and the pre-training.
    std::fs::write(dir.join("in-the-way"), "x").expect("writes");
    let small = data_path("study-small.toml");
    let run = affcore(
        &[
            "run",
            small.to_str().expect("utf-8"),
            "--out",
            "out",
            "--record",
            "in-the-way/study.mcap",
        ],
        &dir,
    );
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("in-the-way") && err.contains("partial outputs are in"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(out.join("summary.json")).expect("kept"),
        b"earlier"
    );
    // The partial outputs: the pre-trained policy, not moved into place.
    let staged = stages(&out);
    assert_eq!(staged.len(), 1, "{staged:?}");
    assert!(staged[0].join("pretrain/policy.safetensors").is_file());
    assert!(!out.join("pretrain").exists());
}

#[test]
fn writes_refuse_what_is_not_a_regular_file() {
    use std::os::unix::net::UnixListener;
    let dir = temp_dir("faults-special");
    let socket = dir.join("a.sock");
    let _listener = UnixListener::bind(&socket).expect("socket");
    // A network saved onto a socket, a folder; the run's recording onto a
    // socket; an output folder that is a file.
    let blobs = data_path("gwr-blobs.csv");
    for target in [socket.clone(), dir.clone()] {
        let r = affcore(
            &[
                "gwr",
                "train",
                "--data",
                blobs.to_str().expect("utf-8"),
                "--save",
                target.to_str().expect("utf-8"),
            ],
            &dir,
        );
        assert!(!r.status.success(), "{}", target.display());
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            err.contains(&target.display().to_string()) && err.contains("not a regular file"),
            "{err}"
        );
    }
    assert!(std::fs::symlink_metadata(&socket).is_ok_and(|m| !m.is_file()));
    let small = data_path("study-small.toml");
    let err = refused(
        &[
            "run",
            small.to_str().expect("utf-8"),
            "--out",
            "out",
            "--record",
            socket.to_str().expect("utf-8"),
        ],
        &dir,
    );
    assert!(err.contains("a socket"), "{err}");
    std::fs::write(dir.join("plain"), "x").expect("writes");
    let err = refused(
        &["run", small.to_str().expect("utf-8"), "--out", "plain"],
        &dir,
    );
    assert!(
        err.contains("plain") && err.contains("is not a folder"),
        "{err}"
    );
    // Through a symbolic link the target is written and the link kept.
    let target = dir.join("target.json");
    std::fs::write(&target, "old").expect("writes");
    let link = dir.join("link.json");
    std::os::unix::fs::symlink(&target, &link).expect("link");
    affcore::io::output::write_atomic(&link, b"new").expect("writes through the link");
    assert!(
        std::fs::symlink_metadata(&link)
            .expect("link")
            .file_type()
            .is_symlink()
    );
    assert_eq!(std::fs::read(&target).expect("target"), b"new");
}

#[test]
fn recover_refuses_what_is_not_a_recording() {
    let dir = temp_dir("faults-recover");
    std::fs::write(dir.join("notes.mcap"), b"plain text").expect("writes");
    let err = refused(&["recover", "notes.mcap"], &dir);
    assert!(
        err.contains("notes.mcap") && err.contains("not an MCAP"),
        "{err}"
    );
    let err = refused(&["recover", "missing.mcap"], &dir);
    assert!(err.contains("missing.mcap"), "{err}");
    assert_eq!(
        affcore::io::recover::default_output(Path::new("a/b.mcap.partial")),
        Path::new("a/b.mcap")
    );
    assert_eq!(
        affcore::io::recover::default_output(Path::new("b.mcap")),
        Path::new("b.recovered.mcap")
    );
}

#[test]
fn inputs_too_large_to_hold_are_refused_before_they_are_read() {
    let dir = temp_dir("faults-large");
    // A scenario of one 2 MiB array.
    let mut text = String::from("name = \"big\"\nseed = [");
    while text.len() < 2 << 20 {
        text.push_str("1, ");
    }
    text.push_str("1]\n");
    std::fs::write(dir.join("big.toml"), text).expect("writes");
    let err = refused(&["check", "big.toml"], &dir);
    assert!(
        err.contains("big.toml") && err.contains("at most 1048576 bytes"),
        "{err}"
    );
    // 10^12 generated clips.
    let err = refused(
        &[
            "mccnn",
            "synth",
            "--out",
            "clips",
            "--clips",
            "1000000000000",
        ],
        &dir,
    );
    assert!(
        err.contains("`--clips` = 1000000000000") && err.contains("memory"),
        "{err}"
    );
    assert!(!dir.join("clips").exists());
    // The same in a scenario's [media] section: `check` refuses it.
    let media = std::fs::read_to_string(data_path("mood-media-small.toml"))
        .expect("scenario")
        .replace("clips = 40,", "clips = 1000000000000,");
    std::fs::write(dir.join("media.toml"), media).expect("writes");
    let err = refused(&["check", "media.toml"], &dir);
    assert!(err.contains("`media.synth.clips` = 1000000000000"), "{err}");
    // The filters of the MCCNN's layers come as two numbers, 8,16.
    let train_with = |filters: &str| {
        let args = ["mccnn", "train", "--data", "none", "--out", "m.safetensors"];
        let mut args: Vec<&str> = args.to_vec();
        args.extend(["--face-filters", filters]);
        affcore(&args, &dir)
    };
    let r = train_with("8");
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("--face-filters 8: two numbers"),
        "{err}"
    );
    let r = train_with("4,8");
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("none") && !err.contains("--face-filters"),
        "{err}"
    );
}

#[test]
fn endless_files_endless_trainings_and_impossible_pools_are_refused() {
    let dir = temp_dir("faults-endless");
    // A device whose size says nothing: read up to the bound, then refused
    // (it was read for ever).
    let err = refused(&["check", "/dev/zero"], &dir);
    assert!(
        err.contains("/dev/zero") && err.contains("at most 1048576 bytes"),
        "{err}"
    );
    std::fs::write(dir.join("rows.csv"), "a,b\n1,2\n3,4\n5,6\n").expect("writes");
    // 10^12 epochs: each epoch's figures would take 32 TB (the allocation
    // aborted), and in a scenario `check` passed them.
    let err = refused(
        &[
            "gwr",
            "train",
            "--data",
            "rows.csv",
            "--epochs",
            "1000000000000",
        ],
        &dir,
    );
    assert!(
        err.contains("`--epochs` = 1000000000000") && err.contains("memory"),
        "{err}"
    );
    let scenario = std::fs::read_to_string(data_path("crowd-small.toml")).expect("scenario");
    assert!(scenario.contains("epochs = 3\n"));
    for (epochs, says) in [
        ("10000000", "multiply-adds"),
        ("18446744073709551615", "memory"),
    ] {
        let text = scenario.replacen("epochs = 3\n", &format!("epochs = {epochs}\n"), 1);
        std::fs::write(dir.join("epochs.toml"), text).expect("writes");
        // The largest count overflowed a product and panicked in `run`.
        for command in ["check", "run"] {
            let args: &[&str] = if command == "run" {
                &["run", "epochs.toml", "--out", "out"]
            } else {
                &["check", "epochs.toml"]
            };
            let err = refused(args, &dir);
            assert!(
                err.contains(&format!("field `epochs` = {epochs}")) && err.contains(says),
                "{command} {epochs}: {err}"
            );
            assert!(!err.contains("panicked"), "{err}");
        }
    }
    // An error that shows its cause and also gives it as its source says
    // it once (it was said twice).
    std::fs::create_dir(dir.join("folder")).expect("creates");
    let err = refused(
        &["gwr", "train", "--data", "rows.csv", "--save", "folder"],
        &dir,
    );
    assert_eq!(err.matches("is not a regular file").count(), 1, "{err}");
    // 100,000 worker threads: the pool's spawn failed and aborted.
    let err = refused(&["run", "epochs.toml", "--threads", "100000"], &dir);
    assert!(
        err.contains("'100000' for '--threads") && err.contains("must be 1 to 1024"),
        "{err}"
    );
    // An empty or short access token let in anyone who guessed it.
    for token in ["", "short", "has space in it!"] {
        let err = refused(
            &[
                "run",
                "epochs.toml",
                "--live",
                "127.0.0.1:0",
                "--live-token",
                token,
            ],
            &dir,
        );
        assert!(err.contains("at least 16 characters"), "{token:?}: {err}");
    }
    assert!(!dir.join("out").exists());
}

#[test]
fn learning_rates_that_would_diverge_are_refused_by_check() {
    let dir = temp_dir("faults-diverged");
    let text = std::fs::read_to_string(data_path("pretrain-small.toml")).expect("scenario");
    let text = text.replace(
        "[pretrain]",
        "[pretrain]\nddpg = { actor-lr = 1e30, critic-lr = 1e30 }",
    );
    std::fs::write(dir.join("d.toml"), text).expect("writes");
    // Refused before anything trains (before, the run diverged minutes
    // in); the guard against divergence is tested beside the pre-training.
    let err = refused(&["run", "d.toml", "--out", "out"], &dir);
    assert!(
        err.contains("field `pretrain.ddpg.actor-lr` = 1e30: must lie in [0, 1]"),
        "{err}"
    );
    assert!(!dir.join("out/pretrain").exists());
    let err = refused(&["check", "d.toml"], &dir);
    assert!(err.contains("`pretrain.ddpg.actor-lr`"), "{err}");
}

/// Inputs the fuzz targets found (`fuzz/`), each refused with its field.
#[test]
fn inputs_the_fuzzers_found_are_refused() {
    // A policy whose weights are finite but so large that its offers
    // overflow to NaN.
    let device = affcore::learning::ddpg::learning_device();
    let path = data_path("fuzz/policy-overflowing-weight.safetensors");
    let err = affcore::learning::policy_file::load(&path, &device)
        .err()
        .expect("refused");
    let err = format!("{err:#}");
    assert!(
        err.contains("policy-overflowing-weight.safetensors")
            && err.contains("field `actor.")
            && err.contains("lie within +-1e6"),
        "{err}"
    );
    // A float WAV whose samples are finite but far past full scale.
    let path = data_path("fuzz/wav-float-past-full-scale.wav");
    let err = format!(
        "{:#}",
        affcore::io::media::read_wav(&path).expect_err("refused")
    );
    assert!(
        err.contains("wav-float-past-full-scale.wav") && err.contains("past +-16"),
        "{err}"
    );
    // A shard file whose part is not below its count.
    let path = data_path("fuzz/shard-part-past-count.json");
    let dir = temp_dir("faults-fuzz-found");
    let err = refused(
        &["merge", "--out", "m", path.to_str().expect("utf-8")],
        &dir,
    );
    assert!(
        err.contains("shard-part-past-count.json") && err.contains("field `shard`"),
        "{err}"
    );
}

/// The library's run says what kind of failure it met: a refusal before
/// anything is written, an output that cannot be written, or a run that
/// started and failed (naming the experiment and where its partial outputs
/// are), with the system's error where a file was the cause.
#[test]
fn a_runs_errors_say_their_kind() {
    use affcore::engine::runner::{RunError, RunOptions, run};
    let dir = temp_dir("faults-kinds");
    let study = affcore::experiments::load_scenario(&data_path("study-small.toml")).expect("loads");
    let options = |out: &str| RunOptions {
        out: Some(dir.join(out)),
        ..RunOptions::default()
    };
    // An option that the scenario has nothing for: refused, nothing written.
    let e = run(
        &study,
        &RunOptions {
            shard: Some(affcore::experiments::crowd::Shard::parse("0/2").expect("shard")),
            ..options("shard")
        },
    )
    .expect_err("refused");
    assert!(matches!(e, RunError::Plan(_)), "{e:?}");
    assert!(
        e.to_string()
            .contains("--shard: the scenario has no `[crowd]`"),
        "{e}"
    );
    assert!(e.io_error().is_none());
    assert!(!dir.join("shard").exists());
    // An output folder that is a file.
    std::fs::write(dir.join("a-file"), "x").expect("writes");
    let e = run(&study, &options("a-file")).expect_err("refused");
    assert!(
        matches!(&e, RunError::Output { path, .. } if path.ends_with("a-file")),
        "{e:?}"
    );
    // A diverged pre-training (rewards of 1e300: finite, so `check` takes
    // them, but the critic's targets overflow): the run started, failed in
    // `pretrain`, and no file was the cause.
    let text = std::fs::read_to_string(data_path("pretrain-small.toml")).expect("scenario");
    let diverged = dir.join("diverged.toml");
    std::fs::write(
        &diverged,
        text.replace(
            "[pretrain]",
            "[pretrain]\nrewards = { offer = 1e300, accepted = 1e300, aborted = 1e300 }",
        ),
    )
    .expect("writes");
    let loaded = affcore::experiments::load_scenario(&diverged).expect("loads");
    let e = run(&loaded, &options("diverged")).expect_err("fails");
    match &e {
        RunError::Unfinished {
            section, partial, ..
        } => {
            assert_eq!(*section, Some("pretrain"));
            assert!(partial.starts_with(dir.join("diverged")), "{partial:?}");
        }
        other => panic!("{other:?}"),
    }
    assert!(e.io_error().is_none());
    assert!(format!("{e:#}").contains("pre-training diverged"), "{e:#}");
    // The recording's folder cannot be made: the study fails on a file,
    // whose system error the run's error carries.
    let e = run(
        &study,
        &RunOptions {
            record: Some(dir.join("a-file/study.mcap")),
            ..options("recorded")
        },
    )
    .expect_err("fails");
    assert!(
        matches!(
            e,
            RunError::Unfinished {
                section: Some("study"),
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.io_error().is_some(), "{e:?}");
}

/// The file readers' errors say their kind: the system's error where a
/// file cannot be read, the field where one is out of range, the shard
/// or line where the content is wrong.
#[test]
fn the_file_readers_errors_say_their_kind() {
    use affcore::experiments::crowd::{ShardError, read_shards};
    use affcore::io::nico::{NicoFileError, parse_limits};
    use affcore::io::recover::{RecoverError, recover};
    use affcore::learning::mccnn::{DataError, Dataset};
    let dir = temp_dir("faults-reader-kinds");
    // Recovery: a missing input, a file that is not MCAP, an output that
    // exists.
    let e = recover(&dir.join("none.mcap"), &dir.join("out.mcap"), false).expect_err("missing");
    assert!(
        matches!(&e, RecoverError::Io(io) if io.source.kind() == std::io::ErrorKind::NotFound),
        "{e:?}"
    );
    std::fs::write(dir.join("text.mcap"), "not a recording").expect("writes");
    let e = recover(&dir.join("text.mcap"), &dir.join("out.mcap"), false).expect_err("not mcap");
    assert!(matches!(e, RecoverError::NotMcap { .. }), "{e:?}");
    // NICO's limits: not JSON, and a limit out of order with its field.
    let e = parse_limits("{", "limits.json").expect_err("not json");
    assert!(matches!(e, NicoFileError::Format { .. }), "{e:?}");
    let e = parse_limits(
        r#"{"motors": {"head_z": {"angle_limit": [10, -10]}}}"#,
        "limits.json",
    )
    .expect_err("reversed");
    match &e {
        NicoFileError::Invalid { field, .. } => assert_eq!(field, "motors.head_z.angle_limit"),
        other => panic!("{other:?}"),
    }
    assert!(
        e.to_string()
            .starts_with("limits.json: field `motors.head_z.angle_limit` = [10, -10]"),
        "{e}"
    );
    // Shards: a missing file, and a file that is not a shard.
    let e = read_shards(&[dir.join("none.json")]).expect_err("missing");
    assert!(matches!(e, ShardError::Io(_)), "{e:?}");
    std::fs::write(dir.join("bad.json"), "[1, 2]").expect("writes");
    let e = read_shards(&[dir.join("bad.json")]).expect_err("not a shard");
    assert!(matches!(e, ShardError::Format { .. }), "{e:?}");
    // A data folder whose labels name a column out of range, with its line.
    let data = dir.join("clips");
    std::fs::create_dir_all(&data).expect("folder");
    std::fs::write(
        data.join("labels.csv"),
        "clip,actor,arousal,valence,audio,frames\nc1,a,2.0,0.0,,\n",
    )
    .expect("writes");
    let e = Dataset::load(&data).err().expect("refused");
    match &e {
        DataError::Labels { at, field, .. } => {
            assert!(at.ends_with("labels.csv:2"), "{at}");
            assert_eq!(*field, Some("arousal"));
        }
        other => panic!("{other:?}"),
    }
}

/// A file read whole that the process could not hold three times over is
/// refused before it is read, naming the file, its size and the bound: a
/// CSV, a network file and a recording to recover, under a 4 KiB
/// `AFFCORE_MEMORY_LIMIT`.
#[test]
fn files_too_large_for_the_memory_the_process_has_are_refused_before_they_are_read() {
    let dir = temp_dir("faults-file-caps");
    let csv = data_path("gwr-blobs.csv");
    let net = dir.join("net.gwr.json");
    let out = crate::cli::affcore(
        &[
            "gwr",
            "train",
            "--data",
            csv.to_str().expect("utf-8"),
            "--epochs",
            "1",
            "--save",
            "net.gwr.json",
        ],
        &dir,
    );
    crate::cli::ok(&out);
    let recording = dir.join("r.mcap");
    std::fs::write(&recording, vec![0u8; 64 * 1024]).expect("writes");
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_affcore"))
            .args(args)
            .current_dir(&dir)
            .env("AFFCORE_MEMORY_LIMIT", "4K")
            .output()
            .expect("runs")
    };
    for (args, file) in [
        (
            vec!["gwr", "train", "--data", csv.to_str().expect("utf-8")],
            "gwr-blobs.csv",
        ),
        (
            vec!["gwr", "info", "--model", net.to_str().expect("utf-8")],
            "net.gwr.json",
        ),
        (
            vec!["recover", recording.to_str().expect("utf-8")],
            "r.mcap",
        ),
    ] {
        let out = run(&args);
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(65), "{args:?}: {e}");
        assert!(
            e.contains(file)
                && e.contains("reading it takes about")
                && e.contains("AFFCORE_MEMORY_LIMIT allows 4.0 KiB"),
            "{args:?}: {e}"
        );
    }
    // The same files read under the machine's own bound.
    let out = crate::cli::affcore(&["gwr", "info", "--model", "net.gwr.json"], &dir);
    crate::cli::ok(&out);
}

/// The memory a check plans against is the smallest the process has: an
/// address-space limit (`ulimit -v`) and `AFFCORE_MEMORY_LIMIT` with units
/// refuse a crowd the machine alone would hold, naming the limit; a
/// malformed limit is refused, not ignored.
#[test]
fn the_limits_the_process_has_bound_what_a_check_plans() {
    let dir = temp_dir("faults-limits");
    let text = std::fs::read_to_string(data_path("crowd-small.toml")).expect("reads");
    // 20,000 sessions at about 175 KiB each: 3.3 GiB, which this machine
    // holds but a 1 GiB limit does not.
    let scenario = dir.join("crowd.toml");
    std::fs::write(&scenario, text.replace("sessions = 60", "sessions = 20000")).expect("writes");
    let s = scenario.to_str().expect("utf-8");
    let check = |limit: Option<&str>, ulimit_kib: Option<u64>| {
        let script = match ulimit_kib {
            Some(kib) => format!("ulimit -v {kib} && exec \"$0\" check \"$1\""),
            None => "exec \"$0\" check \"$1\"".to_owned(),
        };
        let mut command = Command::new("sh");
        command
            .args(["-c", &script, env!("CARGO_BIN_EXE_affcore"), s])
            .current_dir(&dir)
            .env_remove("AFFCORE_MEMORY_LIMIT");
        if let Some(limit) = limit {
            command.env("AFFCORE_MEMORY_LIMIT", limit);
        }
        command.output().expect("runs")
    };
    // Without a limit of its own the machine's bound holds it (where the
    // machine has the room: under a tighter cgroup it is refused, naming
    // the cgroup).
    if affcore::resources::available_memory().is_some_and(|m| m > 4 << 30) {
        let out = check(None, None);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let out = check(Some("1G"), None);
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(65), "{e}");
    assert!(
        e.contains("field `crowd.sessions` = 20000: needs about 3.3 GiB")
            && e.contains("AFFCORE_MEMORY_LIMIT allows 1.0 GiB"),
        "{e}"
    );
    let out = check(Some("16X"), None);
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(65), "{e}");
    assert!(
        e.contains("AFFCORE_MEMORY_LIMIT = \"16X\": not a size"),
        "{e}"
    );
    // An address space of 2.5 GiB, of which the binary maps about 1 GiB
    // at its start.
    let out = check(None, Some(5 << 19));
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(65), "{e}");
    assert!(
        e.contains("needs about 3.3 GiB")
            && e.contains("the address-space limit (ulimit -v) leaves"),
        "{e}"
    );
}
