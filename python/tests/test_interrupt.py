"""Ctrl-C stops a long fit or partial_fit: the engine runs the
interpreter's signal handlers every few thousand samples."""

import signal
import subprocess
import sys
import time

import pytest

PROGRAM = """
import signal
import sys
import numpy as np
import affcore
# A process started in the background by a shell (`.ci/run &`) inherits
# SIGINT ignored, and Python then installs no handler: install Python's own.
signal.signal(signal.SIGINT, signal.default_int_handler)
X = np.random.default_rng(0).normal(size=(50000, 50))
model = affcore.GWR(activation_threshold=0.999, epochs=1000, n_jobs=1)
if sys.argv[1] == "partial_fit":
    model.partial_fit(X[:2])  # fitted; nearly every later row inserts a neuron
print("ready", flush=True)
try:
    getattr(model, sys.argv[1])(X)
except KeyboardInterrupt:
    print("interrupted", "fitted" if hasattr(model, "network_") else "unfitted", flush=True)
    sys.exit(3)
print("finished", flush=True)
"""


@pytest.mark.parametrize("method, left", [("fit", "unfitted"), ("partial_fit", "fitted")])
def test_ctrl_c_stops_training(method, left):
    child = subprocess.Popen(
        [sys.executable, "-c", PROGRAM, method], stdout=subprocess.PIPE, text=True
    )
    try:
        assert child.stdout.readline().strip() == "ready"
        time.sleep(1.0)  # well inside the native call, which runs for minutes
        child.send_signal(signal.SIGINT)
        out, _ = child.communicate(timeout=60)
    finally:
        child.kill()
    assert child.returncode == 3, out
    assert out.split() == ["interrupted", left]
