"""adapt_drift.py, run as a user runs it: the shipped LSTM adapted with `lifelong.Adapter` to the
paper's drift predicts the drifted plant better than before, and the plot is written.

It needs the Python package (`pip install ./python`, which .ci/run does) and the lifelong binary
(target/release/lifelong or LIFELONG_BIN)."""

import os
import pathlib
import re
import subprocess
import sys

import pytest

from conftest import EXAMPLE, REPOSITORY


def lifelong():
    """The lifelong binary, which simulates the plant; fails the test when there is none."""
    path = pathlib.Path(os.environ.get("LIFELONG_BIN") or REPOSITORY / "target/release/lifelong")
    if not path.exists():
        pytest.fail(f"no {path}: build it with `cargo build --release` (or set LIFELONG_BIN)")
    return path


def test_the_adapted_model_predicts_the_drifted_plant_better_and_the_plot_is_written(tmp_path):
    out = tmp_path / "adapt_drift.png"
    run = subprocess.run([sys.executable, str(EXAMPLE / "adapt_drift.py"), "--out", str(out),
                          "--lifelong", str(lifelong())], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    print(run.stdout)
    found = re.search(r"MSE ([0-9.]+)e-5 before, ([0-9.]+)e-5 after", run.stdout)
    assert found, run.stdout
    before, after = float(found[1]), float(found[2])
    # Measured: 58.76e-5 before, 0.94e-5 after.
    assert after < before / 10
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
