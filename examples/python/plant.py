#!/usr/bin/env python3
"""A heated tank simulated in Python, publishing its samples to lifelong over Zenoh.

It shows that any process speaking the io message can be a plant for the lifelong services: the
adapter, the recorder and the import of recordings know nothing of this plant beyond its signal
description, plant.toml.

The plant: water flows at F [L/s] through a tank of V = 10 L at inflow temperature 15 degC; a
heating jacket (wall temperature Tw) takes the heater's power P [kW] and passes it to the water
through the heat-transfer coefficient kw; the tank loses a little heat to the 20 degC room.

    Cw dTw/dt = P - kw (Tw - T)
    C  dT/dt  = kw (Tw - T) - kl (T - Ta) + rho c F (Tin - T)

Inputs u = [P, F], outputs y = [T, Tw], sampled every tau = 1 s with the inputs held over the
sample (zero-order hold) and integrated by classical Runge-Kutta, ten steps per sample. As for
the project's own simulators, y_k is measured at t_k = k tau, before u_k acts.

With --drift the jacket fouls: kw falls linearly from 0.5 to 0.35 kW/K over 100 s from
--drift-start on, the kind of slow change the adapter is there to follow.

One io message per sample on lifelong/<plant>/io: {"seq", "t", "u", "y", "run"}, seq from 0,
t = k tau, "run" drawn at every start so that an adapter sees a restart as one.
"""

import argparse
import json
import math
import os
import random
import sys
import time

from lifelong_zenoh import add_session_arguments, zenoh_config

TAU = 1.0
SUBSTEPS = 10
V_L = 10.0  # tank volume [L]
RHO_C = 4.18  # heat capacity of water per litre [kJ/(L K)]
C_WATER = RHO_C * V_L  # [kJ/K]
C_WALL = 2.0  # heating jacket [kJ/K]
KW_NOMINAL = 0.5  # jacket to water [kW/K]
KW_FOULED = 0.35  # after the drift [kW/K]
KL = 0.01  # tank to room [kW/K]
T_IN = 15.0  # inflow [degC]
T_AMBIENT = 20.0  # room [degC]
DRIFT_SECONDS = 100.0

# The input ranges of plant.toml, in the order of its inputs.
INPUT_RANGES = [(0.0, 20.0), (0.2, 1.0)]
INPUT_NAMES = ["P", "F"]
OUTPUT_NAMES = ["T", "Tw"]
HOLD_MIN, HOLD_MAX = 10, 50


def kw_at(t, drift, drift_start):
    """The heat-transfer coefficient at time t: nominal, or on the fouling ramp."""
    if not drift or t <= drift_start:
        return KW_NOMINAL
    s = min((t - drift_start) / DRIFT_SECONDS, 1.0)
    return KW_NOMINAL + s * (KW_FOULED - KW_NOMINAL)


def derivative(x, u, kw):
    """dx/dt of the state x = [T, Tw] under the input u = [P, F]."""
    temp, wall = x
    power, flow = u
    to_water = kw * (wall - temp)
    d_wall = (power - to_water) / C_WALL
    d_temp = (to_water - KL * (temp - T_AMBIENT) + RHO_C * flow * (T_IN - temp)) / C_WATER
    return [d_temp, d_wall]


def step(x, u, t, drift, drift_start):
    """The state one sample later: RK4 over the sample with the input held, kw evaluated at
    each stage's own time so a drift acts inside the sample too."""
    h = TAU / SUBSTEPS
    for i in range(SUBSTEPS):
        t0 = t + i * h

        def f(state, dt):
            return derivative(state, u, kw_at(t0 + dt, drift, drift_start))

        k1 = f(x, 0.0)
        k2 = f([a + 0.5 * h * b for a, b in zip(x, k1)], 0.5 * h)
        k3 = f([a + 0.5 * h * b for a, b in zip(x, k2)], 0.5 * h)
        k4 = f([a + h * b for a, b in zip(x, k3)], h)
        x = [a + h / 6.0 * (p + 2.0 * q + 2.0 * r + s) for a, p, q, r, s in zip(x, k1, k2, k3, k4)]
    return x


class Excitation:
    """Independent piecewise-constant inputs: each level uniform in its input's range, held for
    a whole number of samples uniform in [10, 50]. Only random.random() is drawn, whose sequence
    for a seed Python keeps the same across versions, so a seed gives the same run anywhere."""

    def __init__(self, seed):
        self.rng = random.Random(seed)
        self.levels = [0.0] * len(INPUT_RANGES)
        self.left = [0] * len(INPUT_RANGES)

    def next(self):
        for i, (lo, hi) in enumerate(INPUT_RANGES):
            if self.left[i] == 0:
                self.levels[i] = lo + (hi - lo) * self.rng.random()
                self.left[i] = HOLD_MIN + int(self.rng.random() * (HOLD_MAX - HOLD_MIN + 1))
            self.left[i] -= 1
        return list(self.levels)


def simulate(samples, seed, drift=False, drift_start=200.0, noise=0.0):
    """Yields (k, t, u, y) for k = 0 .. samples-1, from the plant at rest in the room.

    Measurement noise, white and Gaussian with standard deviation `noise` [K], is added to the
    published outputs only (seeded from `seed` too, on its own stream)."""
    excitation = Excitation(seed)
    noise_rng = random.Random(f"noise-{seed}")
    x = [T_AMBIENT, T_AMBIENT]
    for k in range(samples):
        t = k * TAU
        u = excitation.next()
        y = [v + noise * noise_rng.gauss(0.0, 1.0) for v in x] if noise > 0 else list(x)
        yield k, t, u, y
        x = step(x, u, t, drift, drift_start)


def wait_for_tokens(session, plant, services, timeout):
    """Waits until each named service holds its liveliness token lifelong/<plant>/alive/<name>:
    a lifelong service declares it only once its subscribers are up, so from then on no sample
    passes it by. Returns the services still missing at the timeout."""
    missing = {f"lifelong/{plant}/alive/{s}" for s in services}
    deadline = time.monotonic() + timeout
    while missing and time.monotonic() < deadline:
        for reply in session.liveliness().get(f"lifelong/{plant}/alive/*", timeout=0.3):
            if reply.ok is not None:
                missing.discard(str(reply.ok.key_expr))
        if missing:
            time.sleep(0.1)
    return sorted(missing)


def wait_taken(session, plant, last_seq, timeout):
    """Waits until the adapter's metrics report the last sample taken: samples still queued
    when a session closes are lost, so a plant that stops waits for them to be delivered."""
    import queue

    seen = queue.Queue()

    def on_metrics(sample):
        try:
            seen.put(json.loads(bytes(sample.payload.to_bytes())).get("last_seq"))
        except ValueError:
            pass

    sub = session.declare_subscriber(f"lifelong/{plant}/metrics", on_metrics)
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            try:
                taken = seen.get(timeout=0.2)
                if taken is not None and taken >= last_seq:
                    return True
            except queue.Empty:
                pass
        return False
    finally:
        sub.undeclare()


def write_csv(path, rows):
    """The run as a sequence file: t, the inputs, the outputs, named as in plant.toml."""
    with open(path, "w", encoding="utf-8") as f:
        f.write(",".join(["t"] + INPUT_NAMES + OUTPUT_NAMES) + "\n")
        for _, t, u, y in rows:
            f.write(",".join(repr(float(v)) for v in [t] + u + y) + "\n")


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="A heated tank (inputs P [kW], F [L/s]; outputs T, Tw [degC]; tau = 1 s) "
        "publishing one io sample per step on lifelong/<plant>/io over Zenoh.",
        epilog="Without --listen or --connect, listens on tcp/127.0.0.1:7447 as lifelong-sim does.",
    )
    add_session_arguments(p)
    p.add_argument("--samples", type=int, default=600, metavar="N", help="samples to publish (default 600)")
    p.add_argument("--rate", type=float, default=1.0, metavar="HZ",
                   help="samples per second of wall-clock time (default 1, real time; 0: as fast "
                   "as the subscribers take them)")
    p.add_argument("--seed", type=int, default=1, help="seed of the excitation and the noise (default 1)")
    p.add_argument("--drift", action="store_true", help="foul the jacket: kw 0.5 -> 0.35 kW/K over 100 s")
    p.add_argument("--drift-start", type=float, default=200.0, metavar="S",
                   help="plant time at which the fouling starts [s] (default 200)")
    p.add_argument("--noise", type=float, default=0.0, metavar="SIGMA",
                   help="standard deviation of the measurement noise [K] (default 0)")
    p.add_argument("--wait", type=float, default=0.0, metavar="S",
                   help="seconds to wait before the first sample, for subscribers to connect")
    p.add_argument("--wait-for", default="", metavar="SERVICES",
                   help="wait for these services' liveliness tokens before the first sample "
                   "(e.g. adapter,recorder); with adapter, also for it to take the last sample")
    p.add_argument("--wait-timeout", type=float, default=30.0, metavar="S",
                   help="give up waiting for --wait-for after this long (default 30 s)")
    p.add_argument("--csv", metavar="FILE", help="also write the run as a sequence file (plant.toml's columns)")
    p.add_argument("--offline", action="store_true", help="no Zenoh: only simulate (with --csv)")
    args = p.parse_args(argv)
    if args.samples < 1:
        p.error("--samples must be at least 1")
    if args.rate < 0 or not math.isfinite(args.rate):
        p.error("--rate must be a finite number >= 0")
    if args.noise < 0:
        p.error("--noise must be >= 0")
    if args.mode == "client" and args.listen:
        p.error("a client does not listen: give --connect")
    if args.mode == "client" and not args.connect:
        p.error("a client needs --connect")
    if not args.listen and not args.connect:
        args.listen = ["tcp/127.0.0.1:7447"]
    args.wait_for = [s for s in args.wait_for.split(",") if s]
    return args


def publish(args, rows):
    """Opens the session, waits as asked, publishes every row, waits for the adapter if asked,
    and closes. Returns the exit code."""
    import zenoh

    session = zenoh.open(zenoh_config(zenoh, args, timestamps=True))
    try:
        # The token a simulator holds: an adapter serving a pattern of plants makes this plant's
        # state when it appears.
        token = session.liveliness().declare_token(f"lifelong/{args.plant}/alive/sim")
        # Block, not drop, when the link is busy: a recorder must keep every sample.
        io = session.declare_publisher(f"lifelong/{args.plant}/io",
                                       congestion_control=zenoh.CongestionControl.BLOCK)
        if args.wait > 0:
            time.sleep(args.wait)
        if args.wait_for:
            missing = wait_for_tokens(session, args.plant, args.wait_for, args.wait_timeout)
            if missing:
                print(f"plant.py: gave up waiting for {', '.join(missing)}", file=sys.stderr)
                return 1
        run = int.from_bytes(os.urandom(8), "little") >> 1
        start = time.monotonic()
        last = None
        for k, t, u, y in rows:
            if args.rate > 0:
                due = start + k / args.rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            elif k % 100 == 99:
                # Flat out, a breath now and then lets the session's threads drain the queue.
                time.sleep(0.001)
            io.put(json.dumps({"seq": k, "t": t, "u": u, "y": y, "run": run}))
            last = k
        elapsed = time.monotonic() - start
        print(f"plant.py: published {last + 1} samples on lifelong/{args.plant}/io in {elapsed:.2f} s",
              flush=True)
        if "adapter" in args.wait_for and not wait_taken(session, args.plant, last, args.wait_timeout):
            print("plant.py: the adapter did not report the last sample taken", file=sys.stderr)
            return 1
        # Publications still queued in the session leave before it closes.
        time.sleep(0.5)
        io.undeclare()
        token.undeclare()
        return 0
    finally:
        session.close()


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    rows = list(simulate(args.samples, args.seed, args.drift, args.drift_start, args.noise))
    if args.csv:
        write_csv(args.csv, rows)
    if args.offline:
        return 0
    try:
        return publish(args, rows)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
