"""CasADi reads the exported ONNX graph into its own symbolic expressions (`casadi.GraphBuilder`
with `symbolic`: an MX function, not a call into onnxruntime), the form an MPC written with
CasADi or do-mpc needs, and its one-step map matches lifelong's simulation to 1e-9 relative over
the whole check vector, for each family."""

import casadi
import numpy as np
import pytest

from test_onnx_export import AGREEMENT, export, relative_error

FAMILIES = ["lstm.json", "gru.json", "esn.json", "nnarx.json", "quadtank/nnarx.json"]


def casadi_step(path, batch):
    """The graph at `path` as a CasADi function of `x` and `u` for `batch` rows."""
    builder = casadi.GraphBuilder(str(path), {})
    builder.bind_dim("N", batch)
    return builder.create("step", {"symbolic": True})


@pytest.mark.parametrize("model", FAMILIES)
def test_casadi_builds_a_symbolic_step_that_matches_lifelong(model, tmp_path):
    _, check = export(model, tmp_path)
    sequences = check["sequences"]
    step = casadi_step(tmp_path / "model.onnx", len(sequences))
    assert step.class_name() == "MXFunction"
    assert (step.name_in(), step.name_out()) == (["x", "u"], ["x_next", "y"])
    x = np.array([s["x0"] for s in sequences])
    worst = 0.0
    for k in range(len(sequences[0]["inputs"])):
        u = np.array([s["inputs"][k] for s in sequences])
        out = step(x=x, u=u)
        x = np.array(out["x_next"])
        worst = max(worst, relative_error(np.array(out["y"]), [s["outputs"][k] for s in sequences]))
    worst = max(worst, relative_error(x, [s["final_state"] for s in sequences]))
    print(f"{model}: CasADi max relative error {worst:.3e}")
    assert worst < AGREEMENT


def test_the_symbolic_step_has_exact_derivatives():
    """Its Jacobian exists as an expression (what an MPC's solver asks for) and agrees with a
    central difference of the step itself."""
    import pathlib
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        _, check = export("quadtank/lstm.json", tmp)
        step = casadi_step(tmp / "model.onnx", 1)
    x = casadi.MX.sym("x", 1, len(check["sequences"][0]["x0"]))
    u = casadi.MX.sym("u", 1, len(check["sequences"][0]["inputs"][0]))
    y = step(x=x, u=u)["y"]
    jacobian = casadi.Function("dy_du", [x, u], [casadi.jacobian(casadi.vec(y), casadi.vec(u))])
    x0 = np.array([check["sequences"][1]["x0"]])
    u0 = np.array([check["sequences"][1]["inputs"][0]])
    # y is read out before u acts: dy/du is zero; d x_next / du is not.
    assert np.all(np.array(jacobian(x0, u0)) == 0.0)
    x_next = step(x=x, u=u)["x_next"]
    dxdu = np.array(casadi.Function("dx_du", [x, u], [casadi.jacobian(casadi.vec(x_next), casadi.vec(u))])(x0, u0))
    h = 1e-6
    numeric = np.column_stack([
        (np.array(step(x=x0, u=u0 + h * e)["x_next"]) - np.array(step(x=x0, u=u0 - h * e)["x_next"])).ravel() / (2 * h)
        for e in np.eye(u0.shape[1])
    ])
    assert np.abs(dxdu).max() > 0.0
    assert np.allclose(dxdu, numeric, rtol=1e-5, atol=1e-8)
