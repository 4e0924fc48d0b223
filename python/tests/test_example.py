"""The example in docs/examples runs (on fewer samples) and writes its
figure."""

import subprocess
import sys

import pytest

from conftest import REPO


def test_the_perception_gwr_example_runs(tmp_path):
    pytest.importorskip("matplotlib")
    figure = tmp_path / "perception-gwr.png"
    done = subprocess.run(
        [sys.executable, str(REPO / "docs/examples/perception_gwr.py"), "--samples", "3000",
         "--epochs", "2", "--out", str(figure)],
        capture_output=True, text=True,
    )
    assert done.returncode == 0, done.stderr
    assert "held-out people: mean absolute error" in done.stdout
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
