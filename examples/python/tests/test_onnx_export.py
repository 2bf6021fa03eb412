"""`lifelong export --format onnx` checked by runtimes lifelong did not write: the `onnx`
package's checker reads every shipped model's graph, and onnxruntime steps it over lifelong's own
simulation of the model (the check vector `lifelong export --check-vector` writes) and matches
it to 1e-9 relative, outputs at every sample and the state after the first and the last step,
two sequences stepped at once as a batch of two.

The binary is target/release/lifelong (or LIFELONG_BIN); a missing one fails the tests, since
they cannot run without it."""

import json
import os
import pathlib
import subprocess

import numpy as np
import onnx
import onnxruntime as ort
import pytest

from conftest import REPOSITORY

#: Relative agreement asked of onnxruntime and lifelong.
AGREEMENT = 1e-9

MODELS = sorted(p.relative_to(REPOSITORY / "models") for p in (REPOSITORY / "models").rglob("*.json"))


def lifelong():
    """The lifelong binary; fails the test, saying how to build it, when there is none."""
    path = pathlib.Path(os.environ.get("LIFELONG_BIN") or REPOSITORY / "target/release/lifelong")
    if not path.exists():
        pytest.fail(f"no {path}: build it with `cargo build --release` (or set LIFELONG_BIN)")
    return path


def export(model, out_dir, normalised=False):
    """Exports `model` (a path under models/) and returns the graph's bytes and the check vector."""
    onnx_path = out_dir / "model.onnx"
    check_path = out_dir / "check.json"
    args = [lifelong(), "export", "--model", REPOSITORY / "models" / model, "--format", "onnx",
            "--out", onnx_path, "--check-vector", check_path]
    if normalised:
        args.append("--normalised")
    subprocess.run([str(a) for a in args], check=True, capture_output=True)
    return onnx_path.read_bytes(), json.loads(check_path.read_text(encoding="utf-8"))


def relative_error(actual, expected):
    """Largest |a - e| / max(|e|, 1): relative for values above 1 in size, absolute below, where
    the states and the normalised signals (all of size about 1) would make a relative measure
    of a value near 0 meaningless."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    return float(np.max(np.abs(actual - expected) / np.maximum(np.abs(expected), 1.0)))


def step_all(session, check):
    """Steps both sequences of the check vector together; returns the largest relative error of
    the outputs, the first states and the final states."""
    sequences = check["sequences"]
    x = np.array([s["x0"] for s in sequences], dtype=np.float64)
    worst = {"y": 0.0, "first_state": 0.0, "final_state": 0.0}
    samples = len(sequences[0]["inputs"])
    for k in range(samples):
        u = np.array([s["inputs"][k] for s in sequences], dtype=np.float64)
        x, y = session.run(["x_next", "y"], {"x": x, "u": u})
        worst["y"] = max(worst["y"], relative_error(y, [s["outputs"][k] for s in sequences]))
        if k == 0:
            worst["first_state"] = relative_error(x, [s["first_state"] for s in sequences])
    worst["final_state"] = relative_error(x, [s["final_state"] for s in sequences])
    return worst


@pytest.mark.parametrize("normalised", [False, True], ids=["physical", "normalised"])
@pytest.mark.parametrize("model", MODELS, ids=[str(m) for m in MODELS])
def test_onnxruntime_steps_the_exported_model_as_lifelong_simulates_it(model, normalised, tmp_path):
    graph, check = export(model, tmp_path, normalised)
    onnx.checker.check_model(onnx.load_from_string(graph), full_check=True)
    session = ort.InferenceSession(graph, providers=["CPUExecutionProvider"])
    worst = step_all(session, check)
    print(f"{model} ({check['io_scaling']}): {len(graph)} bytes, max relative error {worst}")
    assert all(e < AGREEMENT for e in worst.values()), worst


@pytest.mark.parametrize("model", ["quadtank/lstm.json", "quadtank/nnarx.json"])
def test_the_graph_says_its_shapes_and_metadata(model, tmp_path):
    # Model files that name their signals (reactor 2's shipped ones, of format version 1, do not).
    graph, check = export(model, tmp_path)
    session = ort.InferenceSession(graph, providers=["CPUExecutionProvider"])
    doc = json.loads((REPOSITORY / "models" / model).read_text(encoding="utf-8"))
    signals = doc["signals"]
    n_x = len(check["sequences"][0]["x0"])
    n_u, n_y = len(signals["inputs"]), len(signals["outputs"])
    shapes = {v.name: (v.type, v.shape) for v in session.get_inputs() + session.get_outputs()}
    assert shapes == {
        "x": ("tensor(double)", ["N", n_x]),
        "u": ("tensor(double)", ["N", n_u]),
        "x_next": ("tensor(double)", ["N", n_x]),
        "y": ("tensor(double)", ["N", n_y]),
    }
    meta = session.get_modelmeta().custom_metadata_map
    assert json.loads(meta["input_names"]) == [s["name"] for s in signals["inputs"]]
    assert json.loads(meta["output_names"]) == [s["name"] for s in signals["outputs"]]
    assert json.loads(meta["output_units"]) == [s["unit"] for s in signals["outputs"]]
    assert float(meta["tau"]) == signals["tau"]
    assert meta["weights_version"] == "0"
    assert meta["io_scaling"] == "physical"
    assert json.loads(meta["initial_state"]) == check["sequences"][0]["x0"]
    assert json.loads(meta["normalisation"]) == doc["normalisation"]
    assert onnx.load_from_string(graph).opset_import[0].version == 17
