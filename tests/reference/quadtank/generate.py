#!/usr/bin/env python3
"""Reference vectors for the quadruple tank (Johansson, IEEE TCST 2000, minimum-phase point P-).

Integrates the four-tank ODE with scipy's DOP853 (rtol = atol = 1e-12), restarted at every
sample boundary because the zero-order-hold input jumps there, and additionally split at the
breakpoints of the k1 drift ramp wherever they fall inside a sample.

Row k of every CSV is t_k = k * TAU, the input u_k = (v1, v2) held on [t_k, t_k + TAU), and the
outputs (h1, h2) at t_k, i.e. the state before u_k acts (row 0 holds the initial state).

Usage:  python generate.py            (writes the three CSVs next to this script)
"""

import math
import os
import sys

import numpy as np
import scipy
from scipy.integrate import solve_ivp

SEED = 20000
TAU = 2.0
X0 = (12.4, 12.7, 1.8, 1.4)

NOMINAL = dict(
    A1=28.0, A2=32.0, A3=28.0, A4=32.0,
    a1=0.071, a2=0.057, a3=0.071, a4=0.057,
    g=981.0, k1=3.33, k2=3.35, gamma1=0.70, gamma2=0.60,
)

# k1 ramp of the "pump 1 wears" drift: 3.33 -> 2.83 over t in [1000, 2000] s.
DRIFT_T0, DRIFT_T1 = 1000.0, 2000.0
DRIFT_K1_0, DRIFT_K1_1 = 3.33, 2.83

RTOL = 1e-12
ATOL = 1e-12


def k1_nominal(t):
    return NOMINAL["k1"]


def k1_drift(t):
    if t <= DRIFT_T0:
        return DRIFT_K1_0
    if t >= DRIFT_T1:
        return DRIFT_K1_1
    s = (t - DRIFT_T0) / (DRIFT_T1 - DRIFT_T0)
    return DRIFT_K1_0 + s * (DRIFT_K1_1 - DRIFT_K1_0)


def derivative(h, v, p, k1):
    """dh/dt, literally the four balances with q_i = a_i sqrt(2 g max(h_i, 0))."""
    q = [p["a%d" % (i + 1)] * math.sqrt(2.0 * p["g"] * max(h[i], 0.0)) for i in range(4)]
    v1, v2 = v
    k2, g1, g2 = p["k2"], p["gamma1"], p["gamma2"]
    return [
        (-q[0] + q[2] + g1 * k1 * v1) / p["A1"],
        (-q[1] + q[3] + g2 * k2 * v2) / p["A2"],
        (-q[2] + (1.0 - g2) * k2 * v2) / p["A3"],
        (-q[3] + (1.0 - g1) * k1 * v1) / p["A4"],
    ]


def excitation(rng, n, lo, hi, hold_lo=10, hold_hi=100):
    """Piecewise-constant levels uniform in [lo, hi], each held a whole number of samples
    uniform in [hold_lo, hold_hi] (inclusive). Channel 1 is drawn completely, then channel 2."""
    u = np.empty((n, 2))
    for ch in range(2):
        k = 0
        while k < n:
            level = rng.uniform(lo, hi)
            hold = int(rng.integers(hold_lo, hold_hi + 1))
            u[k:k + hold, ch] = level
            k += hold
    return u


def simulate(u, x0, p, k1_of_t, breakpoints=()):
    """Returns the states at t_k = k * TAU, k = 0 .. len(u) - 1, plus integration statistics."""
    n = len(u)
    x = np.empty((n, 4))
    x[0] = x0
    stats = dict(nfev=0, min_level=[float(v) for v in x0], hit_zero=[False] * 4)
    for k in range(n - 1):
        t0, t1 = k * TAU, (k + 1) * TAU
        cuts = [t0] + [b for b in breakpoints if t0 < b < t1] + [t1]
        y = np.array(x[k])
        for a, b in zip(cuts[:-1], cuts[1:]):
            sol = solve_ivp(
                lambda t, h: derivative(h, u[k], p, k1_of_t(t)),
                (a, b), y, method="DOP853", rtol=RTOL, atol=ATOL,
            )
            if sol.status != 0:
                raise RuntimeError("solve_ivp failed at t=%g: %s" % (a, sol.message))
            stats["nfev"] += sol.nfev
            for i in range(4):
                m = float(sol.y[i].min())
                stats["min_level"][i] = min(stats["min_level"][i], m)
                if m <= 0.0:
                    stats["hit_zero"][i] = True
            y = sol.y[:, -1]
        x[k + 1] = y
    return x, stats


def write_csv(path, u, x):
    with open(path, "w") as f:
        f.write("t,v1,v2,h1,h2\n")
        for k in range(len(u)):
            row = (k * TAU, u[k, 0], u[k, 1], x[k, 0], x[k, 1])
            f.write(",".join(repr(float(v)) for v in row) + "\n")


CASES = [
    # name, samples, voltage range, k1(t), drift breakpoints
    ("quadtank-nominal", 1000, (2.0, 4.0), k1_nominal, ()),
    ("quadtank-k1-drift", 1500, (2.0, 4.0), k1_drift, (DRIFT_T0, DRIFT_T1)),
    ("quadtank-low-levels", 400, (0.0, 1.5), k1_nominal, ()),
]


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    print("python %s, numpy %s, scipy %s" % (sys.version.split()[0], np.__version__, scipy.__version__))
    print("seed %d (file i uses numpy.random.default_rng([%d, i]))" % (SEED, SEED))
    for index, (name, n, (lo, hi), k1_of_t, bps) in enumerate(CASES):
        rng = np.random.default_rng([SEED, index])
        u = excitation(rng, n, lo, hi)
        x, st = simulate(u, X0, NOMINAL, k1_of_t, bps)
        path = os.path.join(here, name + ".csv")
        write_csv(path, u, x)
        print("%s: %d rows, nfev %d, min levels h1..h4 = %s, any level <= 0: %s"
              % (name + ".csv", n, st["nfev"],
                 ", ".join("%.6g" % m for m in st["min_level"]),
                 any(st["hit_zero"])))


if __name__ == "__main__":
    main()
