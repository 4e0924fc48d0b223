"""Fixtures: the repository's test data and the affcore command line."""

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"


def data(name):
    """A CSV file of the repository's tests/data as a float64 array."""
    return np.loadtxt(DATA / name, delimiter=",", ndmin=2)


@pytest.fixture(scope="session")
def cli():
    """Runs the affcore binary: AFFCORE_BIN, else target/{debug,release}/affcore
    or affcore on PATH. With AFFCORE_BIN set, a missing binary fails the
    tests that need it instead of skipping them."""
    given = os.environ.get("AFFCORE_BIN")
    candidates = [given] if given else [
        REPO / "target" / "debug" / "affcore",
        REPO / "target" / "release" / "affcore",
        shutil.which("affcore"),
    ]
    binary = next((Path(c) for c in candidates if c and Path(c).is_file()), None)
    if binary is None:
        if given:
            pytest.fail(f"AFFCORE_BIN={given}: not a file")
        pytest.skip("no affcore binary (cargo build, or set AFFCORE_BIN)")

    def run(*args):
        done = subprocess.run(
            [str(binary), *map(str, args)], capture_output=True, text=True, cwd=REPO
        )
        assert done.returncode == 0, f"affcore {' '.join(map(str, args))}: {done.stderr}"
        return done.stdout

    return run
