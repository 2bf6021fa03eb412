"""lifelong.Model: a model file loaded, simulated as lifelong simulates it, saved, and what it
refuses."""

import json
import subprocess

import numpy as np
import pytest

import lifelong
from shared import LSTM, REPOSITORY, lifelong_binary

SHIPPED = sorted((REPOSITORY / "models").rglob("*.json"))


def bits(values):
    """The values' IEEE 754 bits, to compare floats exactly."""
    return np.asarray(values, dtype=np.float64).view(np.uint64)


def test_load_gives_the_file_s_signals_and_weights():
    # The shipped LSTM is a format 1 file, without signals: reactor 2's, as the library reads it.
    model = lifelong.Model.load(LSTM)
    signals = model.signals
    assert signals["name"] == "reactor2" and signals["tau"] == 0.1 == model.tau
    assert [s["name"] for s in signals["inputs"]] == ["H1", "xA1", "xB1", "T1", "F20", "Q2"]
    assert [s["name"] for s in signals["outputs"]] == ["H2", "xA2", "xB2", "T2"]
    assert all(s["unit"] for s in signals["inputs"] + signals["outputs"])
    assert (model.family, model.n_inputs, model.n_outputs) == ("lstm", 6, 4)
    assert model.theta.dtype == np.float64
    text = json.loads(LSTM.read_text(encoding="utf-8"))
    np.testing.assert_array_equal(bits(model.theta), bits(text["model"]["theta"]))


def test_a_file_with_signals_gives_them_as_written():
    path = next(p for p in SHIPPED if json.loads(p.read_text(encoding="utf-8")).get("signals"))
    written = json.loads(path.read_text(encoding="utf-8"))["signals"]
    signals = lifelong.Model.load(path).signals
    for side in ("inputs", "outputs"):
        assert [s["name"] for s in signals[side]] == [s["name"] for s in written[side]]
        assert [s.get("unit") for s in signals[side]] == [s.get("unit") for s in written[side]]
    assert signals["tau"] == written["tau"]


@pytest.mark.parametrize("path", SHIPPED, ids=[str(p.relative_to(REPOSITORY / "models")) for p in SHIPPED])
def test_simulate_is_lifelong_s_own_simulation_bit_for_bit(path, tmp_path):
    # The check vector's first sequence is lifelong's open-loop prediction (physical units, from
    # the model's initial state) of random inputs within the normalisation's ranges, written
    # with every digit: `lifelong eval` scores the same prediction (`evaluation::predict`).
    check = tmp_path / "check.json"
    subprocess.run(
        [str(lifelong_binary()), "export", "--model", str(path), "--format", "onnx",
         "--out", str(tmp_path / "model.onnx"), "--check-vector", str(check)],
        check=True, capture_output=True)
    sequence = json.loads(check.read_text(encoding="utf-8"))["sequences"][0]
    model = lifelong.Model.load(path)
    y = model.simulate(np.asarray(sequence["inputs"]))
    assert y.shape == (len(sequence["inputs"]), model.n_outputs)
    np.testing.assert_array_equal(bits(y), bits(sequence["outputs"]))


#: The reactor 2 models `lifelong dataset`'s data fits (the quadruple tank's take other signals).
REACTOR2 = ["lstm.json", "gru.json", "esn.json", "nnarx.json"]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """A reactor 2 dataset directory (`lifelong dataset --seed 3`: 36 test and 35 drift sequences
    of 1000 samples)."""
    out = tmp_path_factory.mktemp("data") / "data"
    subprocess.run([str(lifelong_binary()), "dataset", "--out", str(out), "--seed", "3"],
                   check=True, capture_output=True)
    return out


@pytest.mark.parametrize("name", REACTOR2)
def test_simulate_gives_lifelong_eval_s_errors(name, dataset):
    # `lifelong eval --json` on the drift split against the same measure computed from
    # Model.simulate: MSE of the outputs normalised by the dataset's normalisation, after its
    # washout, averaged over the sequences. Only the order of the sums differs.
    path = REPOSITORY / "models" / name
    run = subprocess.run([str(lifelong_binary()), "eval", "--model", str(path), "--data", str(dataset),
                          "--split", "drift", "--json"], check=True, capture_output=True, text=True)
    want = json.loads(run.stdout)["mse"]
    manifest = json.loads((dataset / "dataset.json").read_text(encoding="utf-8"))
    norm, washout = manifest["normalisation"], manifest["washout_samples"]
    lo, hi = np.array(norm["output_min"]), np.array(norm["output_max"])
    files = next(s["files"] for s in manifest["splits"] if s["split"] == "drift")
    model = lifelong.Model.load(path)
    per_sequence = []
    for file in files:
        table = np.loadtxt(dataset / file, delimiter=",", skiprows=1)
        u, y = table[:, 1:1 + model.n_inputs], table[:, 1 + model.n_inputs:]
        error = 2.0 * (model.simulate(u) - y) / (hi - lo)
        per_sequence.append(np.mean(error[washout:] ** 2, axis=0))
    got = np.mean(per_sequence, axis=0)
    names = [s["name"] for s in model.signals["outputs"]]
    relative = max(abs(g - want[n]) / want[n] for g, n in zip(got, names))
    print(f"{name}: {len(files)} sequences, largest relative difference from lifelong eval {relative:.1e}")
    assert relative < 1e-12  # measured: 4e-16 to 6e-16, the ESN 5.5e-14


def test_simulate_takes_lists_and_integers():
    model = lifelong.Model.load(LSTM)
    u = np.tile([[1, 0, 0, 300, 1, 0]], (5, 1))
    np.testing.assert_array_equal(model.simulate(u.tolist()), model.simulate(u.astype(np.float64)))


def test_save_writes_the_model_back_and_with_theta_changes_only_the_weights(tmp_path):
    model = lifelong.Model.load(LSTM)
    model.save(tmp_path / "copy.json")
    copy = lifelong.Model.load(tmp_path / "copy.json")
    assert copy.to_json() == model.to_json()
    theta = model.theta * 1.01
    changed = model.with_theta(theta)
    np.testing.assert_array_equal(bits(changed.theta), bits(theta))
    assert changed.signals == model.signals
    np.testing.assert_array_equal(bits(model.theta), bits(copy.theta))


def test_wrong_shapes_and_non_finite_inputs_raise_value_error():
    model = lifelong.Model.load(LSTM)
    with pytest.raises(ValueError, match=r"u must be a T x 6 array, got shape \(6,\)"):
        model.simulate(np.zeros(6))
    with pytest.raises(ValueError, match=r"got shape \(3, 5\)"):
        model.simulate(np.zeros((3, 5)))
    u = np.ones((4, 6))
    u[2, 3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        model.simulate(u)
    with pytest.raises(ValueError, match="expected length"):
        model.with_theta(model.theta[:-1])
    with pytest.raises(ValueError, match="non-finite"):
        model.with_theta(np.full_like(model.theta, np.inf))


def test_bad_files_raise_the_library_s_reason(tmp_path):
    with pytest.raises(FileNotFoundError, match="absent.json"):
        lifelong.Model.load(tmp_path / "absent.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"format_version": 2}', encoding="utf-8")
    with pytest.raises(ValueError, match="bad.json: not a valid model file"):
        lifelong.Model.load(bad)
    with pytest.raises(ValueError, match="format_version 9 is not supported"):
        lifelong.Model.from_json(
            lifelong.Model.load(LSTM).to_json().replace('"format_version": 2', '"format_version": 9', 1))
    with pytest.raises(OSError):
        lifelong.Model.load(LSTM).save(tmp_path / "no-such-dir" / "m.json")
