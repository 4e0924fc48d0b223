"""Scenario runs from Python: affcore.run gives what ``affcore run`` writes,
and read_run reads a run's folder back."""

import json

import numpy as np
import pytest

import affcore
from conftest import DATA, REPO

STUDY = DATA / "study-small.toml"


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return affcore.run(STUDY, out=tmp_path_factory.mktemp("study"), threads=2)


def test_a_run_from_python_is_the_cli_run(study, cli, tmp_path):
    cli("run", STUDY, "--out", tmp_path / "cli", "--threads", "1")
    for name in ["summary.json", "results.json", "negotiations.csv", "perception-gwr.gwr.json"]:
        assert (study.folder / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name


def test_read_run_gives_the_outputs_as_objects(study):
    assert study.summary["scenario"] == "study-small"
    assert {n["name"] for n in study.summary["networks"]} == set(study.networks)
    assert study.results["results"]["participants"] == 7
    assert "pretrain/results" in study.results
    table = study.tables["negotiations"]
    pandas = pytest.importorskip("pandas")
    assert isinstance(table, pandas.DataFrame)
    assert set(table["condition"]) >= {"baseline"}
    assert len(table) == 2 * study.results["results"]["participants"]
    perception = study.network("perception-gwr")
    assert isinstance(perception, affcore.GWR)
    assert perception.precision == "f32" and perception.labels_.shape[1] == 2
    summary = next(n for n in study.summary["networks"] if n["name"] == "perception-gwr")
    assert perception.n_neurons_ == summary["neurons"]
    assert isinstance(study.network("patient"), affcore.GammaGWR)
    assert "# " in study.report
    again = affcore.read_run(study.folder)
    assert again.files == study.files and again.summary == study.summary
    with pytest.raises(KeyError, match="the run has networks"):
        study.network("nobody")


def test_read_run_reads_nothing_outside_the_run(study, tmp_path):
    import shutil

    outside = tmp_path / "secret.json"
    outside.write_text('{"secret": 1}')
    for entry, message in [
        (str(outside), "entry 0 .* relative"),
        ("../secret.json", "entry 0 .* without `..`"),
        ("pretrain/../../secret.json", "entry 0 .* without `..`"),
        (3, "entry 0 = 3"),
    ]:
        run = tmp_path / "planted"
        shutil.rmtree(run, ignore_errors=True)
        shutil.copytree(study.folder, run)
        (run / affcore._runs.MANIFEST).write_text(json.dumps([entry, "summary.json"]))
        with pytest.raises(ValueError, match=message):
            affcore.read_run(run)
    (run / affcore._runs.MANIFEST).write_text('{"files": []}')
    with pytest.raises(ValueError, match="a list of file names"):
        affcore.read_run(run)
    # A link inside the folder that leads out of it, listed or not.
    (run / affcore._runs.MANIFEST).write_text(json.dumps(["summary.json", "linked.json"]))
    (run / "linked.json").symlink_to(outside)
    with pytest.raises(ValueError, match="leads outside the run's folder"):
        affcore.read_run(run)
    (run / affcore._runs.MANIFEST).unlink()
    with pytest.raises(ValueError, match="leads outside the run's folder"):
        affcore.read_run(run)


def test_a_seed_replaces_the_scenarios(tmp_path):
    run = affcore.run(DATA / "mood-small.toml", out=tmp_path / "seeded", seed=3)
    assert run.summary["seed"] == 3


def test_a_recording_is_ros_2_by_default_or_json_when_asked(study, tmp_path):
    def profile(path):
        # The MCAP header record after the magic: opcode, length, profile.
        data = path.read_bytes()
        n = int.from_bytes(data[17:21], "little")
        return data[8], data[21 : 21 + n]

    run = affcore.run(STUDY, out=tmp_path / "json", record=tmp_path / "json.mcap", record_encoding="json")
    assert profile(tmp_path / "json.mcap") == (1, b"")
    assert run.results["results"]["recording"]["encoding"] == "json"
    affcore.run(STUDY, out=tmp_path / "ros2", record=tmp_path / "ros2.mcap")
    assert profile(tmp_path / "ros2.mcap") == (1, b"ros2")


def test_run_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.toml"):
        affcore.run(tmp_path / "nothing.toml", out=tmp_path / "out")
    bad = tmp_path / "bad.toml"
    bad.write_text((REPO / "tests/data/study-small.toml").read_text() + "\n[mystery]\nx = 1\n")
    # Not a scenario: the file's own mistake, named with its line.
    with pytest.raises(ValueError, match="(?s)bad.toml: invalid scenario.*unknown field `mystery`"):
        affcore.run(bad, out=tmp_path / "out")
    with pytest.raises(ValueError, match='backend: "gpu" is not one of'):
        affcore.run(STUDY, backend="gpu")
    with pytest.raises(ValueError, match='record_encoding: "cdr" is not one of'):
        affcore.run(STUDY, record=tmp_path / "r.mcap", record_encoding="cdr")
    with pytest.raises(ValueError, match="shard: "):
        affcore.run(STUDY, shard="3")
    # A scenario that reads but does not make a run with these options.
    with pytest.raises(ValueError, match="--shard: the scenario has no `\\[crowd\\]` to split"):
        affcore.run(STUDY, out=tmp_path / "out", shard="0/2")
    # An output folder that is a file: nothing is run.
    (tmp_path / "a-file").write_text("x")
    with pytest.raises(OSError, match="a-file"):
        affcore.run(STUDY, out=tmp_path / "a-file")
    # A recording whose folder cannot be made (a file is in its way): the
    # run fails at the study, after training and pre-training, and says
    # where its partial outputs are.
    with pytest.raises(OSError, match="(?s)partial outputs are in.*a-file"):
        affcore.run(STUDY, out=tmp_path / "out", record=tmp_path / "a-file" / "study.mcap")
    with pytest.raises(FileNotFoundError, match="summary.json: not there"):
        affcore.read_run(tmp_path)


def test_a_network_trained_in_python_runs_in_a_scenario(tmp_path):
    decay = np.loadtxt(DATA / "decay-patient.csv", delimiter=",", ndmin=2)
    core = affcore.GammaGWR(base="time-perception", contexts=None, epochs=10, precision="f32")
    core.fit(decay).save(tmp_path / "patient.gwr.json")
    text = (DATA / "mood-small.toml").read_text()
    trained = ('name = "patient"\nbase = "time-perception"\nepochs = 10\n'
               "data = { decay = { tau = 0.01, steps = 100 } }")
    assert trained in text
    saved = f'name = "patient"\nbase = "time-perception"\ndata = {{ network = "patient.gwr.json" }}'
    (tmp_path / "saved.toml").write_text(text.replace(trained, saved))
    run = affcore.run(tmp_path / "saved.toml", out=tmp_path / "out")
    patient = next(n for n in run.summary["networks"] if n["name"] == "patient")
    assert patient["loaded"] == "patient.gwr.json" and patient["qe"] is None
    assert (run.folder / "patient.gwr.json").read_bytes() == (tmp_path / "patient.gwr.json").read_bytes()
    assert run.network("patient").network_ == core.network_
    # A network of other parameters is refused, naming the field.
    affcore.GammaGWR(base="time-perception", contexts=3, precision="f32").fit(decay).save(
        tmp_path / "patient.gwr.json"
    )
    with pytest.raises(ValueError, match="`contexts` = 3, but base \"time-perception\""):
        affcore.run(tmp_path / "saved.toml", out=tmp_path / "out2")


def test_read_recording_gives_a_table_per_topic(tmp_path):
    pd = pytest.importorskip("pandas")
    for encoding, log in [("ros2", "/rosout"), ("json", "/log")]:
        path = tmp_path / f"{encoding}.mcap"
        affcore.run(STUDY, out=tmp_path / encoding, record=path, record_encoding=encoding)
        recording = affcore.read_recording(path)
        assert recording.metadata["run"][0]["epoch"] == "2020-01-01T00:00:00Z"
        assert len(recording.metadata["session"]) == 21
        mood = recording["/session/p00_baseline/mood"]
        assert isinstance(mood, pd.DataFrame)
        assert {"log_time", "affect.arousal", "affect.valence", "neurons"} <= set(mood.columns)
        assert str(mood.index.dtype) == "datetime64[ns, UTC]"
        assert mood.index[0] >= pd.Timestamp("2020-01-01", tz="UTC")
        assert (mood["log_time"].diff().dropna() > 0).all()
        assert recording.types["/session/p00_baseline/mood"] == "affcore_msgs/msg/Mood"
        assert log in recording and "/clock" in recording
        # A session's tables by its id or its topics' token.
        tables = recording.session("p00-baseline")
        assert tables["mood"] is mood and "offer" in tables
        if encoding == "ros2":
            assert (mood["header.frame_id"] == "p00_baseline/nico").all()
            stamp = mood["header.stamp.sec"] * 10**9 + mood["header.stamp.nanosec"]
            assert (stamp == mood["log_time"]).all()
    only = affcore.read_recording(path, topics=["/clock"])
    assert list(only.topics) == ["/clock"]
    with pytest.raises(KeyError, match="the recording has topics"):
        only["/session/p00_baseline/mood"]


def test_read_recording_errors_name_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.mcap"):
        affcore.read_recording(tmp_path / "nothing.mcap")
    cut = tmp_path / "cut.mcap"
    affcore.run(STUDY, out=tmp_path / "run", record=tmp_path / "whole.mcap")
    data = (tmp_path / "whole.mcap").read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="cut.mcap: not a finished MCAP recording.*affcore recover"):
        affcore.read_recording(cut)
    with pytest.raises(TypeError, match="a list of topic names"):
        affcore.read_recording(tmp_path / "whole.mcap", topics="/clock")


def test_the_package_leaves_out_the_gpu_back_end_unless_asked(tmp_path, capfd):
    # CI builds the package as a user does, without features; a build with
    # `--features wgpu` says so in AFFCORE_PYTHON_FEATURES.
    import os

    asked = os.environ.get("AFFCORE_PYTHON_FEATURES", "").split()
    assert sorted(affcore._native.FEATURES) == sorted(asked)
    if "wgpu" in asked:
        return
    run = affcore.run(DATA / "large-gwr-small.toml", out=tmp_path / "large", backend="wgpu")
    err = capfd.readouterr().err
    assert "the `wgpu` feature is off" in err and "runs on the CPU" in err, err
    assert run.summary["scenario"] == "large-gwr-small"
