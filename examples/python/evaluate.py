#!/usr/bin/env python3
"""`lifelong eval --json` in numpy: the error measure of an LSTM or GRU model file on a split of
a dataset directory, computed by lifelong_model.py's forward pass.

Its numbers agree with the Rust command's to rounding (about 1e-12 relative); the test
services/tests/python_plant.rs checks them to 1e-9, which is what shows that the Python forward pass is
lifelong's and that a Python program may trust the weights the adapter publishes.
"""

import argparse
import json
import os
import sys

import numpy as np

from lifelong_model import ModelFile, Normalisation, read_sequence, sequence_mse


def evaluate(model_path, data_dir, split):
    """The report `lifelong eval --json` prints: family, weights, split and the per-output MSE
    (normalised by the dataset's normalisation, after its washout) averaged over the split's
    sequences, with "avg" their mean over the outputs."""
    file = ModelFile.load(model_path)
    mse = split_errors(file.predict, file.input_names, file.output_names, data_dir, split)
    return {"model": file.model.family, "n_params": int(file.model.theta.size), "split": split, "mse": mse}


def split_errors(predict, input_names, output_names, data_dir, split):
    """The per-output MSE of `predict` (physical inputs T × n_u to outputs T × n_y) on a split
    of a dataset directory, as `lifelong eval` measures it, with "avg" the mean over outputs."""
    with open(os.path.join(data_dir, "dataset.json"), encoding="utf-8") as f:
        manifest = json.load(f)
    entry = next((s for s in manifest["splits"] if s["split"] == split), None)
    if entry is None:
        raise ValueError(f"{data_dir} has no {split} split")
    measure = Normalisation(manifest["normalisation"])
    washout = manifest["washout_samples"]
    per_sequence = []
    for name in entry["files"]:
        inputs, outputs = read_sequence(os.path.join(data_dir, name), input_names, output_names)
        per_sequence.append(sequence_mse(predict(inputs), outputs, measure, washout))
    mean = np.mean(per_sequence, axis=0)
    mse = {n: float(v) for n, v in zip(output_names, mean)}
    mse["avg"] = float(np.mean(mean))
    return mse


def main(argv=None):
    p = argparse.ArgumentParser(description="lifelong eval --json, computed in numpy (LSTM and GRU models).")
    p.add_argument("--model", required=True, metavar="FILE", help="model file (from lifelong train)")
    p.add_argument("--data", required=True, metavar="DIR", help="dataset directory (dataset.json and the splits)")
    p.add_argument("--split", default="test", choices=["train", "test", "drift"], help="which split (default test)")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    print(json.dumps(evaluate(args.model, args.data, args.split)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
