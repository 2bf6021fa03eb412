#!/usr/bin/env python3
"""Follows the model lifelong's adapter keeps up to date, and predicts with it in numpy.

A controller or a monitor in Python needs the model in force, not the one trained months ago.
This program asks the adapter for it (a Zenoh query on lifelong/<plant>/model, answered with
{"version", "seq_end", "t", "file": <model file with the weights in force>}), falls back to a
model file given with --model when nobody answers, then takes every weight update published on
lifelong/<plant>/weights: each carries the whole theta in force, which replaces the model's.

With --check FILE.csv (a sequence file: t, the inputs and the outputs, named as in the model's
signals) it prints, for the model as received and after each update, the open-loop prediction
error on that sequence: the mean squared error of the normalised outputs after the washout,
the measure of `lifelong eval`.

Exits 0 once --updates new versions have arrived, 1 if --timeout passes first.
"""

import argparse
import json
import queue
import sys
import time

import numpy as np

from lifelong_model import ModelFile, read_sequence, sequence_mse
from lifelong_zenoh import add_session_arguments, zenoh_config


def query_model(session, plant, timeout):
    """The adapter's answer on lifelong/<plant>/model, or None. The query is repeated until
    `timeout`: a peer connects in the background, and a query sent before the link is up
    reaches nobody."""
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        for reply in session.get(f"lifelong/{plant}/model", timeout=max(0.2, min(1.0, left))):
            if reply.ok is not None:
                return json.loads(bytes(reply.ok.payload.to_bytes()))
        if time.monotonic() >= deadline:
            return None
        time.sleep(0.2)


class Follower:
    """The model in force and its version, and the check sequence's error under it."""

    def __init__(self, file, version, check, washout):
        self.file = file
        self.version = version
        self.check = check
        self.washout = washout

    def error(self):
        """Per-output MSE on the check sequence (normalised outputs), or None without one."""
        if self.check is None:
            return None
        inputs, outputs = self.check
        return sequence_mse(self.file.predict(inputs), outputs, self.file.normalisation, self.washout)

    def describe(self):
        """The error as printed: its average over the outputs, then each output's."""
        e = self.error()
        if e is None:
            return ""
        each = " ".join(f"{n} {v:.4e}" for n, v in zip(self.file.output_names, e))
        return f", check mse {np.mean(e):.4e} ({each})"

    def update(self, weights):
        """Applies one weights message; returns False when it is not newer than the model."""
        if weights["model"] != self.file.model.family:
            raise ValueError(f"a {weights['model']} update for a {self.file.model.family} model")
        if weights["version"] <= self.version:
            return False
        self.file.model.set_theta(weights["theta"])
        self.version = weights["version"]
        return True


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="Fetch the model in force from lifelong's adapter, follow its weight updates "
        "and predict with it in numpy.",
        epilog="Without --connect, connects to tcp/127.0.0.1:7448, where lifelong-adapter listens.",
    )
    add_session_arguments(p)
    p.add_argument("--updates", type=int, default=1, metavar="N", help="exit after N weight updates (default 1)")
    p.add_argument("--timeout", type=float, default=60.0, metavar="S",
                   help="give up after S seconds without the N updates (default 60)")
    p.add_argument("--query-timeout", type=float, default=5.0, metavar="S",
                   help="how long to ask for the model in force before using --model (default 5)")
    p.add_argument("--model", metavar="FILE.json", help="model file to start from when the adapter does not answer")
    p.add_argument("--check", metavar="FILE.csv", help="sequence on which to print each model's prediction error")
    p.add_argument("--washout", type=int, default=20, metavar="N",
                   help="samples of the check sequence not counted, while the state settles (default 20)")
    args = p.parse_args(argv)
    if args.updates < 0:
        p.error("--updates must be >= 0")
    if args.mode == "client" and args.listen:
        p.error("a client does not listen")
    if not args.connect and not args.listen:
        args.connect = ["tcp/127.0.0.1:7448"]
    return args


def run(args):
    import zenoh

    session = zenoh.open(zenoh_config(zenoh, args))
    try:
        # Subscribe before asking, so that no update falls between the answer and the first
        # message; updates not newer than the answer are ignored.
        received = queue.Queue()

        def on_weights(sample):
            # Zenoh's thread only hands the message over: a slow consumer must not stall it.
            received.put(bytes(sample.payload.to_bytes()))

        sub = session.declare_subscriber(f"lifelong/{args.plant}/weights", on_weights)
        answer = query_model(session, args.plant, args.query_timeout)
        if answer is not None:
            doc = answer["file"]
            file = ModelFile(json.loads(doc) if isinstance(doc, str) else doc)
            version = answer["version"]
            print(f"model: version {version} (seq_end {answer['seq_end']}, t {answer['t']}) "
                  f"from lifelong/{args.plant}/model", flush=True)
        elif args.model:
            file = ModelFile.load(args.model)
            version = 0
            print(f"model: version 0 from {args.model} (no answer on lifelong/{args.plant}/model)",
                  flush=True)
        else:
            print(f"subscriber.py: no answer on lifelong/{args.plant}/model and no --model", file=sys.stderr)
            return 2
        check = None
        if args.check:
            check = read_sequence(args.check, file.input_names, file.output_names)
        follower = Follower(file, version, check, args.washout)
        m = file.model
        print(f"{m.family}, {m.hidden} units, {m.theta.size} weights{follower.describe()}", flush=True)

        deadline = time.monotonic() + args.timeout
        updates = 0
        while updates < args.updates:
            left = deadline - time.monotonic()
            if left <= 0:
                print(f"subscriber.py: {updates} of {args.updates} updates in {args.timeout} s", file=sys.stderr)
                return 1
            try:
                payload = received.get(timeout=min(left, 0.5))
            except queue.Empty:
                continue
            weights = json.loads(payload)
            if not follower.update(weights):
                continue
            updates += 1
            state = "accepted" if weights["accepted"] else "refused, previous weights kept"
            print(f"update: version {weights['version']} (seq_end {weights['seq_end']}, t {weights['t']}, "
                  f"{state}){follower.describe()}", flush=True)
        sub.undeclare()
        return 0
    finally:
        session.close()


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return run(args)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
