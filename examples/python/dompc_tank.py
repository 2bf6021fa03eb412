#!/usr/bin/env python3
"""Model predictive control with do-mpc on lifelong's quadruple-tank LSTM, exported as ONNX.

The model is the one `lifelong export` writes (or the adapter answers on
lifelong/<plant>/model?format=onnx): its one-step function (x, u) -> (x_next, y) in physical
units. CasADi reads it into symbolic expressions (`casadi.GraphBuilder`, the ONNX import
docs/export.md checks), and those become a discrete-time do-mpc model: do-mpc's own
`ONNXConversion` (5.1.2) does not read the graph, as docs/export.md says why. do-mpc then
builds the MPC (IPOPT, exact derivatives of the network) that takes the two lower tanks' levels
h1, h2 from one steady state to another with the pump voltages v1, v2 in their range.

The plant in this page-long example is the model itself, stepped by onnxruntime: a second,
independent runtime of the same graph, so the closed loop also checks that CasADi's expressions
and onnxruntime agree. Against a real plant, the state would come from an estimator (lifelong's
`Controller` keeps one) and the model from the adapter.

    lifelong export --model models/quadtank/lstm.json --format onnx --out tank.onnx
    .ci/venv/bin/python examples/python/dompc_tank.py --onnx tank.onnx --plot tank-mpc.png
"""

import argparse
import json
import sys
import warnings

import casadi
import numpy as np
import onnxruntime as ort

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # do-mpc warns about its optional extras at import
    import do_mpc
# do-mpc calls numpy on CasADi values, which CasADi 3.8 announces it will change; the result is
# the same here.
warnings.filterwarnings("ignore", category=FutureWarning, module=r"casadi(\..*)?")


class Graph:
    """The exported graph's metadata and an onnxruntime session on it."""

    def __init__(self, path):
        self.path = path
        self.session = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
        meta = self.session.get_modelmeta().custom_metadata_map
        self.input_names = json.loads(meta["input_names"])
        self.output_names = json.loads(meta["output_names"])
        self.tau = float(meta["tau"])
        self.x0 = np.array(json.loads(meta["initial_state"]), dtype=np.float64)
        scaling = json.loads(meta["normalisation"])
        self.u_min = np.array(scaling["input_min"])
        self.u_max = np.array(scaling["input_max"])

    def step(self, x, u):
        """One step of the plant (batch of one): the next state and the output read at x."""
        x_next, y = self.session.run(["x_next", "y"], {"x": x[None, :], "u": np.asarray(u, dtype=np.float64)[None, :]})
        return x_next[0], y[0]

    def settle(self, u, steps=600):
        """The state and output after holding `u` for `steps` samples from the initial state."""
        x = self.x0
        for _ in range(steps):
            x, y = self.step(x, u)
        return x, y


def mpc_for(graph, horizon, input_weight):
    """do-mpc's MPC on the graph's CasADi expressions, tracking the time-varying reference
    `ref` of the outputs, with the inputs kept in the model's training range."""
    builder = casadi.GraphBuilder(graph.path, {})
    builder.bind_dim("N", 1)
    step = builder.create("step", {"symbolic": True})
    model = do_mpc.model.Model("discrete", "MX")
    x = model.set_variable("_x", "x", shape=(graph.x0.size, 1))
    u = model.set_variable("_u", "u", shape=(graph.u_min.size, 1))
    ref = model.set_variable("_tvp", "ref", shape=(len(graph.output_names), 1))
    model.set_rhs("x", step(x=x.T, u=u.T)["x_next"].T)
    # y is read out at x, before u acts; evaluated with u = 0 it is an expression of x alone,
    # as do-mpc's terminal cost must be.
    y = step(x=x.T, u=casadi.DM.zeros(1, graph.u_min.size))["y"].T
    model.set_expression("tracking", casadi.sumsqr(y - ref))
    model.setup()

    mpc = do_mpc.controller.MPC(model)
    mpc.settings.n_horizon = horizon
    mpc.settings.t_step = graph.tau
    mpc.settings.store_full_solution = False
    mpc.settings.nlpsol_opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0}
    tracking = model.aux["tracking"]
    mpc.set_objective(lterm=tracking, mterm=tracking)
    mpc.set_rterm(u=input_weight)
    mpc.bounds["lower", "_u", "u"] = graph.u_min
    mpc.bounds["upper", "_u", "u"] = graph.u_max
    return mpc


def run(graph, steps, horizon, start_u, target_u, input_weight=1e-2):
    """The closed loop from the steady state at `start_u` to the outputs of the steady state at
    `target_u` (reachable by construction). Returns the outputs, inputs and the reference."""
    x, y = graph.settle(start_u)
    _, target = graph.settle(target_u)
    mpc = mpc_for(graph, horizon, input_weight)
    template = mpc.get_tvp_template()

    def reference(_t):
        for k in range(horizon + 1):
            template["_tvp", k, "ref"] = target
        return template

    mpc.set_tvp_fun(reference)
    mpc.setup()
    mpc.x0 = x
    mpc.u0 = np.asarray(start_u, dtype=np.float64)
    mpc.set_initial_guess()
    outputs, inputs = [y], []
    for _ in range(steps):
        u = np.asarray(mpc.make_step(x)).ravel()
        x, y = graph.step(x, u)
        inputs.append(u)
        outputs.append(y)
    return np.array(outputs), np.array(inputs), target


def plot(path, graph, outputs, inputs, target):
    """Levels against the reference, and the pump voltages, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(len(outputs)) * graph.tau
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    for i, name in enumerate(graph.output_names):
        top.plot(t, outputs[:, i], label=name)
        top.axhline(target[i], linestyle="--", linewidth=0.8, color=f"C{i}")
    top.set_ylabel("level (cm)")
    top.legend()
    for i, name in enumerate(graph.input_names):
        bottom.step(t[1:], inputs[:, i], where="post", label=name)
    bottom.set_ylabel("voltage (V)")
    bottom.set_xlabel("t (s)")
    bottom.legend()
    fig.suptitle("do-mpc on lifelong's exported quadruple-tank LSTM")
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main(argv=None):
    p = argparse.ArgumentParser(description="do-mpc MPC on an exported lifelong model (quadruple tank).")
    p.add_argument("--onnx", required=True, metavar="FILE", help="the exported model (lifelong export --format onnx)")
    p.add_argument("--steps", type=int, default=60, help="closed-loop samples (default 60)")
    p.add_argument("--horizon", type=int, default=15, help="prediction horizon in samples (default 15)")
    p.add_argument("--start", type=float, nargs=2, default=[3.0, 3.0], metavar="V", help="inputs of the start (default 3 3)")
    p.add_argument("--target", type=float, nargs=2, default=[3.4, 2.7], metavar="V",
                   help="inputs whose steady-state levels are the reference (default 3.4 2.7)")
    p.add_argument("--plot", metavar="FILE.png", help="write the closed loop as a PNG")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    graph = Graph(args.onnx)
    outputs, inputs, target = run(graph, args.steps, args.horizon, args.start, args.target)
    error = np.abs(outputs - target)
    print(json.dumps({
        "reference": dict(zip(graph.output_names, target.tolist())),
        "initial_error": dict(zip(graph.output_names, error[0].tolist())),
        "final_error": dict(zip(graph.output_names, error[-1].tolist())),
        "input_range": [float(inputs.min()), float(inputs.max())],
    }))
    if args.plot:
        plot(args.plot, graph, outputs, inputs, target)
    return 0


if __name__ == "__main__":
    sys.exit(main())
