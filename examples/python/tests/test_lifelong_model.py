"""The numpy model of lifelong_model.py on its own: the shipped files' sizes, what it refuses,
one LSTM and one GRU step written out by hand, the normalisation and the error measure.
(Its agreement with `lifelong eval` on whole datasets is services/tests/python_plant.rs's.)"""

import json

import numpy as np
import pytest

from conftest import EXAMPLE, REPOSITORY
from lifelong_model import GatedModel, ModelFile, Normalisation, read_sequence, sequence_mse, sigmoid


@pytest.mark.parametrize(
    "path, family, weights, inputs, outputs",
    [
        (REPOSITORY / "models/lstm.json", "lstm", 724, 6, 4),
        (REPOSITORY / "models/gru.json", "gru", 554, 6, 4),
        (EXAMPLE / "heater-lstm.json", "lstm", 122, 2, 2),
    ],
)
def test_the_shipped_model_files_load_with_their_sizes(path, family, weights, inputs, outputs):
    file = ModelFile.load(path)
    assert file.model.family == family
    assert file.model.theta.shape == (weights,)
    assert (len(file.input_names), len(file.output_names)) == (inputs, outputs)
    prediction = file.predict(np.zeros((5, inputs)) + file.normalisation.input_min)
    assert prediction.shape == (5, outputs) and np.all(np.isfinite(prediction))


def test_weights_of_the_wrong_length_or_not_finite_are_refused():
    model = GatedModel("lstm", 2, 1, 1, np.zeros(GatedModel.param_count("lstm", 2, 1, 1)))
    with pytest.raises(ValueError, match="has 35 weights, not 34"):
        model.set_theta(np.zeros(34))
    bad = np.zeros(35)
    bad[7] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        model.set_theta(bad)
    with pytest.raises(ValueError, match="family 'esn' is not supported"):
        GatedModel("esn", 2, 1, 1, np.zeros(3))


def test_another_format_version_is_refused():
    doc = json.loads((REPOSITORY / "models/lstm.json").read_text(encoding="utf-8"))
    doc["format_version"] = 3
    with pytest.raises(ValueError, match="format_version 3 is not supported"):
        ModelFile(doc)


def scalar_model(family, values):
    """A one-unit, one-input, one-output model whose weights are `values` in the file layout:
    per gate (w, u, b), then the readout (u_y, b_y)."""
    return GatedModel(family, 1, 1, 1, np.array(values, dtype=np.float64))


def test_one_lstm_step_is_the_written_out_equations():
    # Gates f, i, o, c as (w, u, b), then the readout.
    (wf, uf, bf), (wi, ui, bi), (wo, uo, bo), (wc, uc, bc) = (0.3, -0.2, 0.1), (0.5, 0.4, -0.3), (-0.6, 0.2, 0.2), (0.9, -0.7, 0.05)
    uy, by = 1.5, -0.25
    model = scalar_model("lstm", [wf, uf, bf, wi, ui, bi, wo, uo, bo, wc, uc, bc, uy, by])
    c, h, u = 0.4, -0.3, 0.8
    f = 1 / (1 + np.exp(-(wf * u + uf * h + bf)))
    i = 1 / (1 + np.exp(-(wi * u + ui * h + bi)))
    o = 1 / (1 + np.exp(-(wo * u + uo * h + bo)))
    c_next = f * c + i * np.tanh(wc * u + uc * h + bc)
    h_next = o * np.tanh(c_next)
    y = model.simulate([[u], [0.0]], x0=[c, h])
    assert y[0, 0] == pytest.approx(uy * h + by, rel=1e-15)
    assert y[1, 0] == pytest.approx(uy * h_next + by, rel=1e-14)


def test_one_gru_step_is_the_written_out_equations():
    (wz, uz, bz), (wf, uf, bf), (wr, ur, br) = (0.2, 0.6, -0.1), (-0.4, 0.3, 0.2), (0.7, -0.5, 0.1)
    uy, by = -0.8, 0.3
    model = scalar_model("gru", [wz, uz, bz, wf, uf, bf, wr, ur, br, uy, by])
    x, u = 0.35, -0.6
    z = sigmoid(wz * u + uz * x + bz)
    f = sigmoid(wf * u + uf * x + bf)
    x_next = z * x + (1 - z) * np.tanh(wr * u + ur * (f * x) + br)
    y = model.simulate([[u], [0.0]], x0=[x])
    assert y[1, 0] == pytest.approx(uy * x_next + by, rel=1e-14)


def test_the_normalisation_maps_the_ranges_to_minus_one_one_and_back():
    n = Normalisation({"input_min": [0.0, 2.0], "input_max": [10.0, 4.0], "output_min": [-5.0], "output_max": [15.0]})
    assert np.allclose(n.inputs([[0.0, 2.0], [10.0, 4.0], [5.0, 3.0]]), [[-1, -1], [1, 1], [0, 0]])
    y = np.array([[-5.0], [3.2], [15.0]])
    assert np.allclose(n.outputs(y), [[-1.0], [-0.18], [1.0]])
    assert np.allclose(n.denormalise_outputs(n.outputs(y)), y, rtol=0, atol=1e-12)


def test_the_error_measure_skips_the_washout_and_refuses_short_sequences():
    n = Normalisation({"input_min": [0.0], "input_max": [1.0], "output_min": [0.0, 0.0], "output_max": [2.0, 4.0]})
    measured = np.zeros((4, 2))
    predicted = np.array([[9.0, 9.0], [1.0, 2.0], [0.0, 0.0], [1.0, 0.0]])
    # Normalised differences after a washout of 1: output 0 by 1, 0, 1; output 1 by 1, 0, 0.
    assert np.allclose(sequence_mse(predicted, measured, n, 1), [2 / 3, 1 / 3])
    with pytest.raises(ValueError, match="not longer than the washout 4"):
        sequence_mse(predicted, measured, n, 4)


def test_a_sequence_file_without_a_named_column_is_refused(tmp_path):
    path = tmp_path / "seq.csv"
    path.write_text("t,P,T\n0,1,20\n1,2,21\n", encoding="utf-8")
    u, y = read_sequence(path, ["P"], ["T"])
    assert u.tolist() == [[1.0], [2.0]] and y.tolist() == [[20.0], [21.0]]
    with pytest.raises(ValueError, match="no column F, Tw"):
        read_sequence(path, ["P", "F"], ["T", "Tw"])
