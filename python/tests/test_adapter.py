"""lifelong.Adapter: the same samples give the same weights as `lifelong adapt-offline`, bit for
bit; the model in force, checkpoints, and what it refuses."""

import json
import subprocess

import numpy as np
import pytest

import lifelong
from shared import LSTM, REFERENCE, lifelong_binary

#: Samples of the reference recording that the tests feed (it holds 600, 50 windows of the
#: paper's N = 10 after its 10 s warm-up).
SAMPLES = 600


def bits(values):
    """The values' IEEE 754 bits, to compare floats exactly."""
    return np.asarray(values, dtype=np.float64).view(np.uint64)


def float_bits(value):
    """One optional float's bits."""
    return None if value is None else int(bits([value])[0])


@pytest.fixture(scope="module")
def io():
    """The reference recording's io samples."""
    return lifelong.recorded_io(REFERENCE)


def feed(adapter, io, start=0, stop=SAMPLES):
    """Pushes samples start..stop of `io` with their recorded seq; returns the updates."""
    updates = []
    for k in range(start, stop):
        update = adapter.push(io["t"][k], io["u"][k], io["y"][k], seq=int(io["seq"][k]))
        if update is not None:
            updates.append(update)
    return updates


def adapt_offline(preset, out):
    """`lifelong adapt-offline` on the reference recording, its updates written to `out`."""
    return subprocess.run(
        [str(lifelong_binary()), "adapt-offline", "--recording", str(REFERENCE), "--model", str(LSTM),
         "--preset", preset, "--out", str(out)],
        capture_output=True, text=True)


def assert_same_update(got, want):
    """Every field of the weights message but the wall-clock solve time, floats bit for bit."""
    assert (got.version, got.seq_end, got.accepted, got.guarded, got.iterations, got.termination) == (
        want["version"], want["seq_end"], want["accepted"], want["guarded"], want["iterations"],
        want["termination"])
    assert float_bits(got.t) == float_bits(want["t"])
    assert float_bits(got.cost_before) == float_bits(want.get("cost_before"))
    assert float_bits(got.cost_after) == float_bits(want.get("cost_after"))
    np.testing.assert_array_equal(bits(got.theta), bits(want["theta"]))
    candidate = want.get("candidate")
    assert (got.candidate is None) == (candidate is None)
    if candidate is not None:
        np.testing.assert_array_equal(bits(got.candidate), bits(candidate))
    assert got.solve_ms >= 0


def test_recorded_io_reads_the_reference_recording(io):
    assert len(io["t"]) == SAMPLES
    assert io["u"].shape == (SAMPLES, 6) and io["y"].shape == (SAMPLES, 4)
    np.testing.assert_array_equal(io["seq"], np.arange(SAMPLES))


@pytest.mark.parametrize("preset", ["paper", "default"])
def test_the_adapter_gives_adapt_offline_s_weights_bit_for_bit(preset, io, tmp_path):
    out = tmp_path / "updates.jsonl"
    run = adapt_offline(preset, out)
    if preset == "paper":
        # The recording was made with the paper's setting: adapt-offline reproduces it too.
        assert run.returncode == 0, run.stdout + run.stderr
        assert "50 of 50 recorded versions reproduced bit for bit" in run.stdout
    # With another setting adapt-offline's check against the recording fails, after it wrote
    # the updates it produced, which are what is compared here.
    want = [json.loads(line) for line in out.read_text(encoding="utf-8").splitlines()]
    adapter = lifelong.Adapter(lifelong.Model.load(LSTM), preset=preset)
    got = feed(adapter, io)
    assert len(want) == 50
    assert [u.version for u in got] == [w["version"] for w in want]
    for g, w in zip(got, want):
        assert_same_update(g, w)
    print(f"{preset}: {len(got)} updates, {sum(u.accepted for u in got)} accepted, weights equal bit for bit")


def test_the_model_in_force_carries_the_weights_in_force(io):
    model = lifelong.Model.load(LSTM)
    adapter = lifelong.Adapter(model, preset="paper")
    assert adapter.version == 0
    np.testing.assert_array_equal(bits(adapter.theta), bits(model.theta))
    updates = feed(adapter, io, stop=200)
    last = updates[-1]
    assert adapter.version == last.version
    in_force = adapter.model()
    np.testing.assert_array_equal(bits(in_force.theta), bits(adapter.theta))
    np.testing.assert_array_equal(bits(in_force.theta), bits(last.theta))
    assert any(u.accepted for u in updates)
    assert not np.array_equal(in_force.theta, model.theta)
    assert in_force.signals == model.signals
    assert adapter.counters["used"] == 200


def test_a_restored_checkpoint_continues_as_if_uninterrupted(io, tmp_path):
    model = lifelong.Model.load(LSTM)
    settings = {"horizon": 20}
    whole = feed(lifelong.Adapter(model, preset="paper", settings=settings), io, stop=400)
    first = lifelong.Adapter(model, preset="paper", settings=settings)
    before = feed(first, io, stop=250)
    first.checkpoint(tmp_path / "adapter.checkpoint.json")
    resumed = lifelong.Adapter(model, preset="paper", settings=settings)
    resumed.restore(tmp_path / "adapter.checkpoint.json")
    assert resumed.version == first.version
    # Without a seq, the next sample is the one after the checkpoint's last.
    after = [resumed.push(io["t"][k], io["u"][k], io["y"][k]) for k in range(250, 400)]
    after = [u for u in after if u is not None]
    assert [u.version for u in before + after] == [u.version for u in whole]
    for g, w in zip(before + after, whole):
        np.testing.assert_array_equal(bits(g.theta), bits(w.theta))
    other = lifelong.Adapter(model, preset="default")
    with pytest.raises(ValueError, match="other adapter settings"):
        other.restore(tmp_path / "adapter.checkpoint.json")
    with pytest.raises(FileNotFoundError):
        other.restore(tmp_path / "absent.json")


def test_settings_replace_the_preset_s_and_unknown_ones_are_refused():
    model = lifelong.Model.load(LSTM)
    paper = lifelong.Adapter(model, preset="paper").settings
    assert (paper["horizon"], paper["mu"], paper["prior"]) == (10, 0.1, {"kind": "scalar"})
    changed = lifelong.Adapter(model, preset="paper", settings={"mu": 1.0, "horizon": 5}).settings
    assert changed == {**paper, "mu": 1.0, "horizon": 5}
    assert lifelong.Adapter(model).settings != paper
    assert lifelong.PRESETS == ["default", "paper"]
    with pytest.raises(ValueError, match="unknown preset 'fast'"):
        lifelong.Adapter(model, preset="fast")
    with pytest.raises(ValueError, match="unknown field `horizn`"):
        lifelong.Adapter(model, settings={"horizn": 5})
    with pytest.raises(ValueError, match="horizon must be at least 1"):
        lifelong.Adapter(model, settings={"horizon": 0})
    with pytest.raises(ValueError, match="mu must be finite"):
        lifelong.Adapter(model, settings={"mu": -1.0})
    with pytest.raises(ValueError):
        lifelong.Adapter(model, settings={"mu": float("nan")})
    with pytest.raises(ValueError, match="settings must be a dict"):
        lifelong.Adapter(model, settings=[1, 2])


def test_refused_samples_raise_value_error_and_leave_the_adapter_as_it_was(io):
    adapter = lifelong.Adapter(lifelong.Model.load(LSTM), preset="paper")
    u, y = io["u"][0], io["y"][0]
    with pytest.raises(ValueError, match=r"sample refused \(dimension\): u has 5 values and y 4, the model takes 6 and 4"):
        adapter.push(0.0, u[:5], y)
    with pytest.raises(ValueError, match=r"u must be a 1-D array, got shape \(1, 6\)"):
        adapter.push(0.0, u[None, :], y)
    nan = y.copy()
    nan[1] = np.nan
    with pytest.raises(ValueError, match=r"sample refused \(non_finite\)"):
        adapter.push(0.0, u, nan, seq=0)
    with pytest.raises(ValueError, match=r"sample refused \(non_finite\)"):
        adapter.push(float("inf"), u, y, seq=0)
    with pytest.raises(ValueError, match=r"sample refused \(malformed\): t: negative time -1"):
        adapter.push(-1.0, u, y, seq=0)
    assert adapter.push(0.0, u, y, seq=0) is None
    with pytest.raises(ValueError, match=r"sample refused \(duplicate\)"):
        adapter.push(0.0, u, y, seq=0)
    counters = adapter.counters
    assert counters["used"] == 1 and counters["rejected"]["dimension"] == 1
    assert counters["rejected"]["non_finite"] == 2 and counters["rejected"]["duplicate"] == 1
