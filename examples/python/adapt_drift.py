"""The shipped LSTM of reactor 2 adapted to the paper's drift with `lifelong.Adapter`, and its
predictions before and after, plotted. Nothing is trained: the model is models/lstm.json.

The plant is lifelong's own simulation of reactor 2 (`lifelong simulate --scenario
scenarios/paper.toml`): 300 s of the data protocol's excitation while kA drifts from 0.336 to
0.326 over [100, 200] s. Every sample goes through the adapter (the default setting), then a run
of the drifted plant on other inputs (another seed) checks the model before and the model in
force after, over its last 100 s, where kA is 0.326 throughout.

    .ci/venv/bin/python examples/python/adapt_drift.py --out adapt_drift.png

needs target/release/lifelong (or LIFELONG_BIN) and `pip install ./python`.
"""

import argparse
import os
import pathlib
import subprocess
import tempfile

import matplotlib

matplotlib.use("Agg")  # a file, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import lifelong  # noqa: E402

REPOSITORY = pathlib.Path(__file__).resolve().parents[2]
#: Where the check run is scored: after the drift.
CHECK_FROM_S = 200.0


def simulate_plant(binary, seed, out):
    """Reactor 2 through the paper's scenario, inputs drawn with `seed`: (t, u, y) in physical units."""
    subprocess.run([str(binary), "simulate", "--scenario", str(REPOSITORY / "scenarios/paper.toml"),
                    "--seed", str(seed), "--out", str(out)], check=True, capture_output=True)
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    return table[:, 0], table[:, 1:7], table[:, 7:11]


def normalised_mse(model, y_pred, y_true):
    """Mean squared error of the outputs scaled to [-1, 1] by the model's normalisation (the
    units of the paper's tables)."""
    lo = np.array(model.normalisation["output_min"])
    hi = np.array(model.normalisation["output_max"])
    scale = 2.0 / (hi - lo)
    return float(np.mean(((y_pred - y_true) * scale) ** 2))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", default=REPOSITORY / "models/lstm.json", type=pathlib.Path)
    parser.add_argument("--preset", default="default", choices=lifelong.PRESETS)
    parser.add_argument("--out", default="adapt_drift.png", type=pathlib.Path)
    parser.add_argument("--lifelong", type=pathlib.Path,
                        default=os.environ.get("LIFELONG_BIN") or REPOSITORY / "target/release/lifelong")
    args = parser.parse_args()

    model = lifelong.Model.load(args.model)
    with tempfile.TemporaryDirectory() as tmp:
        t, u, y = simulate_plant(args.lifelong, 7, pathlib.Path(tmp) / "drift.csv")
        t_check, u_check, y_check = simulate_plant(args.lifelong, 8, pathlib.Path(tmp) / "check.csv")

    adapter = lifelong.Adapter(model, preset=args.preset)
    updates = [adapter.push(t[k], u[k], y[k]) for k in range(len(t))]
    updates = [up for up in updates if up is not None]
    adapted = adapter.model()
    accepted = sum(up.accepted for up in updates)
    print(f"{len(t)} samples, {len(updates)} windows solved, {accepted} updates in force, "
          f"version {adapter.version}, median solve {np.median([up.solve_ms for up in updates]):.1f} ms")

    before, after = model.simulate(u_check), adapted.simulate(u_check)
    scored = t_check >= CHECK_FROM_S
    mse_before = normalised_mse(model, before[scored], y_check[scored])
    mse_after = normalised_mse(model, after[scored], y_check[scored])
    print(f"check run after the drift (t >= {CHECK_FROM_S:.0f} s): MSE {mse_before * 1e5:.2f}e-5 before, "
          f"{mse_after * 1e5:.2f}e-5 after")

    outputs = model.signals["outputs"]
    fig, axes = plt.subplots(len(outputs), 1, figsize=(8, 2.0 * len(outputs)), sharex=True)
    for i, (ax, signal) in enumerate(zip(axes, outputs)):
        ax.plot(t_check[scored], y_check[scored, i], color="0.6", lw=3, label="plant (kA = 0.326)")
        ax.plot(t_check[scored], before[scored, i], color="tab:red", lw=1, ls="--", label="before (models/lstm.json)")
        ax.plot(t_check[scored], after[scored, i], color="tab:blue", lw=1, label=f"after (version {adapter.version})")
        ax.set_ylabel(f"{signal['name']} [{signal['unit']}]")
    fig.suptitle(f"Open-loop prediction on a check run after the drift: MSE {mse_before * 1e5:.2f}e-5 "
                 f"before, {mse_after * 1e5:.2f}e-5 after", fontsize=9)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="upper center", bbox_to_anchor=(0.5, 0.965),
               ncol=3, fontsize=8, frameon=False)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
