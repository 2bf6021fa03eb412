"""lifelong's LSTM and GRU plant models in numpy: a model file read, its forward pass, and the
error measure, so that a Python program can use the weights the adapter publishes.

Everything follows the Rust implementation exactly (src/models/lstm.rs, src/models/gru.rs,
src/evaluation.rs, src/data/error_measure.rs), so the predictions agree with `lifelong eval` to
rounding: the same layout of theta, the same initial state (zeros), y_k read from the state x_k
before u_k acts, and the same normalisation z = 2 (v - lo) / (hi - lo) - 1.

Layout of theta (both families): for each gate in order (LSTM: f, i, o, c; GRU: z, f, r) its
input weights W (hidden x inputs), recurrent weights U (hidden x hidden) and bias b (hidden),
row-major; then the readout U_y (outputs x hidden) and b_y (outputs).
"""

import csv
import json

import numpy as np

GATES = {"lstm": 4, "gru": 3}

# The signals a format 1 model file stands for: reactor 2's (src/signals.rs `reactor2`).
REACTOR2_SIGNALS = {
    "name": "reactor2",
    "tau": 0.1,
    "inputs": [{"name": n} for n in ["H1", "xA1", "xB1", "T1", "F20", "Q2"]],
    "outputs": [{"name": n} for n in ["H2", "xA2", "xB2", "T2"]],
}


def sigmoid(a):
    """The logistic function, as the Rust code writes it."""
    return 1.0 / (1.0 + np.exp(-a))


class GatedModel:
    """An LSTM or a GRU: its sizes and theta, split into per-gate blocks on every change of
    theta so that each step is a few matrix-vector products."""

    def __init__(self, family, hidden, n_inputs, n_outputs, theta):
        if family not in GATES:
            raise ValueError(f"family '{family}' is not supported here (lstm, gru)")
        self.family = family
        self.hidden = hidden
        self.n_inputs = n_inputs
        self.n_outputs = n_outputs
        self.set_theta(theta)

    @staticmethod
    def param_count(family, hidden, n_inputs, n_outputs):
        """Length of theta for these sizes."""
        return GATES[family] * (hidden * n_inputs + hidden * hidden + hidden) + n_outputs * (hidden + 1)

    def set_theta(self, theta):
        """Takes new weights (a weights message's theta): checks their length and finiteness
        and splits them into W, U, b per gate and the readout."""
        theta = np.asarray(theta, dtype=np.float64)
        nu, nh, ny = self.n_inputs, self.hidden, self.n_outputs
        expected = self.param_count(self.family, nh, nu, ny)
        if theta.shape != (expected,):
            raise ValueError(f"{self.family} with {nh} units, {nu} inputs and {ny} outputs has "
                             f"{expected} weights, not {theta.size}")
        if not np.all(np.isfinite(theta)):
            raise ValueError("theta has a value that is not finite")
        self.theta = theta
        gate = nh * nu + nh * nh + nh
        self.w, self.u, self.b = [], [], []
        for g in range(GATES[self.family]):
            o = g * gate
            self.w.append(theta[o:o + nh * nu].reshape(nh, nu))
            self.u.append(theta[o + nh * nu:o + nh * nu + nh * nh].reshape(nh, nh))
            self.b.append(theta[o + nh * nu + nh * nh:o + gate])
        o = GATES[self.family] * gate
        self.uy = theta[o:o + ny * nh].reshape(ny, nh)
        self.by = theta[o + ny * nh:o + ny * nh + ny]

    def initial_state(self):
        """Zeros, as every family's initial state in Rust: LSTM [c; h], GRU x."""
        n = 2 * self.hidden if self.family == "lstm" else self.hidden
        return np.zeros(n)

    def simulate(self, inputs, x0=None):
        """Open-loop outputs (normalised) for normalised inputs of shape (samples, n_inputs):
        y_k from x_k, then x_{k+1} = f(x_k, u_k)."""
        x = self.initial_state() if x0 is None else np.array(x0, dtype=np.float64)
        inputs = np.asarray(inputs, dtype=np.float64)
        outputs = np.empty((inputs.shape[0], self.n_outputs))
        step = self._lstm_step if self.family == "lstm" else self._gru_step
        for k, u in enumerate(inputs):
            outputs[k] = self._readout(x)
            x = step(x, u)
        return outputs

    def _readout(self, x):
        h = x[self.hidden:] if self.family == "lstm" else x
        return self.uy @ h + self.by

    def _lstm_step(self, x, u):
        # c+ = f*c + i*tanh(W_c u + U_c h + b_c), h+ = o*tanh(c+), gates sigmoid(W u + U h + b).
        nh = self.hidden
        c, h = x[:nh], x[nh:]
        f, i, o = (sigmoid(self.w[g] @ u + self.u[g] @ h + self.b[g]) for g in range(3))
        cand = np.tanh(self.w[3] @ u + self.u[3] @ h + self.b[3])
        c_next = f * c + i * cand
        return np.concatenate([c_next, o * np.tanh(c_next)])

    def _gru_step(self, x, u):
        # x+ = z*x + (1 - z)*tanh(W_r u + U_r (f*x) + b_r), z and f sigmoid(W u + U x + b).
        z = sigmoid(self.w[0] @ u + self.u[0] @ x + self.b[0])
        f = sigmoid(self.w[1] @ u + self.u[1] @ x + self.b[1])
        r = np.tanh(self.w[2] @ u + self.u[2] @ (f * x) + self.b[2])
        return z * x + (1.0 - z) * r


class Normalisation:
    """The file's map between plant units and the model's [-1, 1]."""

    def __init__(self, spec):
        self.input_min = np.asarray(spec["input_min"], dtype=np.float64)
        self.input_max = np.asarray(spec["input_max"], dtype=np.float64)
        self.output_min = np.asarray(spec["output_min"], dtype=np.float64)
        self.output_max = np.asarray(spec["output_max"], dtype=np.float64)

    def inputs(self, u):
        return 2.0 * (np.asarray(u) - self.input_min) / (self.input_max - self.input_min) - 1.0

    def outputs(self, y):
        return 2.0 * (np.asarray(y) - self.output_min) / (self.output_max - self.output_min) - 1.0

    def denormalise_outputs(self, z):
        return self.output_min + 0.5 * (np.asarray(z) + 1.0) * (self.output_max - self.output_min)


class ModelFile:
    """A lifelong model file: the signals, the model and its normalisation. A file of format 1
    has no signals and is a reactor 2 model, as lifelong reads it."""

    def __init__(self, doc):
        version = doc.get("format_version")
        if version not in (1, 2):
            raise ValueError(f"model file format_version {version} is not supported (1, 2)")
        m = doc["model"]
        self.signals = doc.get("signals", REACTOR2_SIGNALS)
        self.model = GatedModel(m["family"], int(m["config"]["hidden"]), int(m["n_inputs"]),
                                int(m["n_outputs"]), m["theta"])
        self.normalisation = Normalisation(doc["normalisation"])
        self.input_names = [s["name"] for s in self.signals["inputs"]]
        self.output_names = [s["name"] for s in self.signals["outputs"]]

    @classmethod
    def load(cls, path):
        with open(path, encoding="utf-8") as f:
            return cls(json.load(f))

    def predict(self, inputs):
        """The open-loop prediction in plant units of a sequence of inputs in plant units, from
        the model's initial state (src/evaluation.rs `predict`)."""
        z = self.model.simulate(self.normalisation.inputs(inputs))
        return self.normalisation.denormalise_outputs(z)


def read_sequence(path, input_names, output_names):
    """A sequence file's inputs and outputs, shape (samples, n), by column name."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    missing = [n for n in input_names + output_names if n not in header]
    if missing:
        raise ValueError(f"{path}: no column {', '.join(missing)} (header: {','.join(header)})")
    data = np.array([[float(v) for v in row] for row in rows[1:] if row], dtype=np.float64)
    cols = {n: i for i, n in enumerate(header)}
    return data[:, [cols[n] for n in input_names]], data[:, [cols[n] for n in output_names]]


def sequence_mse(predicted, measured, normalisation, washout):
    """Per-output MSE of the normalised outputs after `washout` samples
    (src/data/error_measure.rs `sequence_mse`)."""
    if len(predicted) <= washout:
        raise ValueError(f"sequence of {len(predicted)} samples is not longer than the washout {washout}")
    d = normalisation.outputs(predicted[washout:]) - normalisation.outputs(measured[washout:])
    return np.mean(d * d, axis=0)
