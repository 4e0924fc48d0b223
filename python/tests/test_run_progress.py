"""affcore.run's progress (a tqdm bar, or lines without tqdm) and Ctrl-C,
which stops a run at its next chunk boundary as SIGINT stops the CLI's."""

import signal
import subprocess
import sys
import time

import pytest

import affcore
from conftest import DATA

SCENARIO = DATA / "mood-small.toml"


@pytest.fixture(scope="module")
def quiet(tmp_path_factory):
    return affcore.run(SCENARIO, out=tmp_path_factory.mktemp("quiet"))


def test_progress_without_tqdm_prints_lines_and_changes_nothing(quiet, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "tqdm", None)
    monkeypatch.setitem(sys.modules, "tqdm.auto", None)
    shown = affcore.run(SCENARIO, out=tmp_path / "shown", progress=True)
    err = capsys.readouterr().err.splitlines()
    done = [line for line in err if line.startswith("affcore: ") and "done in" in line]
    assert done, err
    for line in done:
        count = line.split()[1]
        position, length = count.split("/")
        assert position == length and "(100%)" in line, line
    assert shown.summary == quiet.summary
    for name in quiet.files:
        assert (shown.folder / name).read_bytes() == (quiet.folder / name).read_bytes(), name


def test_progress_with_tqdm_draws_its_bar(tmp_path, capsys):
    pytest.importorskip("tqdm")
    affcore.run(SCENARIO, out=tmp_path / "bar", progress=True)
    err = capsys.readouterr().err
    assert "100%|" in err, err
    assert "affcore: " not in err


def test_a_quiet_run_prints_nothing(tmp_path, capfd):
    affcore.run(SCENARIO, out=tmp_path / "quiet")
    out, err = capfd.readouterr()
    assert "%" not in err and "affcore: " not in err


PROGRAM = """
import signal
import sys
from pathlib import Path
import affcore
signal.signal(signal.SIGINT, signal.default_int_handler)
out = Path(sys.argv[1])
print("ready", flush=True)
try:
    affcore.run(None, out=out / "paper")  # the default scenario: minutes
except KeyboardInterrupt:
    print("interrupted", flush=True)
    print("summary" if (out / "paper" / "summary.json").exists() else "no-summary", flush=True)
    # The next run is not stopped by the last one's Ctrl-C.
    run = affcore.run(sys.argv[2], out=out / "after")
    print("after", run.summary["scenario"], flush=True)
    sys.exit(3)
print("finished", flush=True)
"""


def test_ctrl_c_stops_a_run_and_the_next_one_runs(tmp_path):
    child = subprocess.Popen(
        [sys.executable, "-c", PROGRAM, str(tmp_path), str(SCENARIO)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout.readline().strip() == "ready"
        time.sleep(2.0)  # inside the default scenario's training
        started = time.monotonic()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=120)
        took = time.monotonic() - started
    finally:
        child.kill()
    assert child.returncode == 3, (out, err)
    assert out.split() == ["interrupted", "no-summary", "after", "mood-small"], (out, err)
    assert took < 120
