#!/usr/bin/env python3
"""Asks a running adapter for the model in force as ONNX, and predicts with onnxruntime.

A program that has onnxruntime needs neither lifelong nor its model file format: the adapter
answers `lifelong/<plant>/model?format=onnx` with the model in force as an ONNX graph (its
one-step function (x, u) -> (x_next, y), inputs and outputs in physical units, the signal names,
τ, the weights version and the initial state in its metadata). This script fetches it (or reads
an exported file with --onnx) and prints the report of `lifelong eval --json` on a split of a
dataset directory, computed by stepping the graph over every sequence of the split. Its numbers
agree with lifelong's to rounding: services/tests/python_plant.rs checks them to 1e-9.

    target/release/lifelong-adapter --model models/lstm.json --plant plant1 --listen tcp/127.0.0.1:7448
    .ci/venv/bin/python examples/python/onnx_predict.py --connect tcp/127.0.0.1:7448 --plant plant1 --data data/paper
"""

import argparse
import json
import sys
import time

import numpy as np
import onnxruntime as ort

from evaluate import split_errors
from lifelong_zenoh import add_session_arguments, zenoh_config


def query_onnx(session, plant, timeout):
    """The bytes of the adapter's answer on lifelong/<plant>/model?format=onnx. The query is
    repeated until `timeout`: a peer connects in the background, and a query sent before the
    link is up reaches nobody. An error reply (an unknown format, say) is raised."""
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        for reply in session.get(f"lifelong/{plant}/model?format=onnx", timeout=max(0.2, min(1.0, left))):
            if reply.ok is not None:
                return bytes(reply.ok.payload.to_bytes())
            raise RuntimeError(f"the adapter refused the query: {reply.err.payload.to_string()}")
        if time.monotonic() >= deadline:
            raise TimeoutError(f"no answer on lifelong/{plant}/model?format=onnx in {timeout} s")
        time.sleep(0.2)


class OnnxModel:
    """An exported model stepped by onnxruntime, from its initial state."""

    def __init__(self, onnx_bytes):
        self.session = ort.InferenceSession(onnx_bytes, providers=["CPUExecutionProvider"])
        meta = self.session.get_modelmeta().custom_metadata_map
        self.input_names = json.loads(meta["input_names"])
        self.output_names = json.loads(meta["output_names"])
        self.version = int(meta.get("weights_version", "0"))
        self.initial_state = np.array(json.loads(meta["initial_state"]), dtype=np.float64)

    def predict(self, inputs):
        """Open-loop outputs (T × n_y) for inputs (T × n_u), physical units. The graph takes a
        batch of states; here the batch is the one sequence, N = 1."""
        x = self.initial_state[None, :]
        outputs = []
        for u in np.asarray(inputs, dtype=np.float64):
            x, y = self.session.run(["x_next", "y"], {"x": x, "u": u[None, :]})
            outputs.append(y[0])
        return np.array(outputs)


def evaluate(model, data_dir, split):
    """The report of `lifelong eval --json` for the graph: its weights version, the split and
    the per-output error of evaluate.py's measure."""
    mse = split_errors(model.predict, model.input_names, model.output_names, data_dir, split)
    return {"version": model.version, "split": split, "mse": mse}


def main(argv=None):
    p = argparse.ArgumentParser(
        description="The model in force from a running adapter, as ONNX, evaluated with onnxruntime.")
    add_session_arguments(p)
    p.add_argument("--onnx", metavar="FILE", help="an exported model (lifelong export) instead of the adapter's")
    p.add_argument("--data", required=True, metavar="DIR", help="dataset directory (dataset.json and the splits)")
    p.add_argument("--split", default="test", choices=["train", "test", "drift"], help="which split (default test)")
    p.add_argument("--save", metavar="FILE", help="also write the model received to FILE")
    p.add_argument("--query-timeout", type=float, default=10.0, metavar="S",
                   help="how long to ask the adapter for the model (default 10 s)")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    if args.onnx:
        with open(args.onnx, "rb") as f:
            onnx_bytes = f.read()
    else:
        import zenoh  # only when asking an adapter

        with zenoh.open(zenoh_config(zenoh, args)) as session:
            onnx_bytes = query_onnx(session, args.plant, args.query_timeout)
    if args.save:
        with open(args.save, "wb") as f:
            f.write(onnx_bytes)
    print(json.dumps(evaluate(OnnxModel(onnx_bytes), args.data, args.split)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
