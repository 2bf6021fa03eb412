"""do-mpc on the exported quadruple-tank LSTM (examples/python/dompc_tank.py): the MPC built on
CasADi's import of the graph takes the levels to a reachable reference within the inputs' range,
the plant being the same graph stepped by onnxruntime; and do-mpc's own ONNX conversion does not
read the graph, for the reasons docs/export.md gives (a test that fails, and says to update the
page, the day it does)."""

import warnings

import numpy as np
import onnx
import pytest

import dompc_tank
from test_onnx_export import export

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import do_mpc

# do-mpc calls numpy on CasADi values, which CasADi 3.8 warns it will treat differently one day.
pytestmark = pytest.mark.filterwarnings("ignore::FutureWarning:casadi.*")


@pytest.fixture(scope="module")
def tank_onnx(tmp_path_factory):
    out = tmp_path_factory.mktemp("tank")
    export("quadtank/lstm.json", out)
    return out / "model.onnx"


def test_do_mpc_tracks_a_step_of_the_levels_on_the_exported_model(tank_onnx):
    graph = dompc_tank.Graph(str(tank_onnx))
    outputs, inputs, target = dompc_tank.run(graph, steps=40, horizon=10, start_u=[3.0, 3.0], target_u=[3.4, 2.7])
    initial = np.abs(outputs[0] - target)
    final = np.abs(outputs[-1] - target)
    print(f"do-mpc: levels off by {initial} cm at the start, {final} cm after 40 samples")
    assert initial.max() > 0.3, "the reference is a real step away from the start"
    assert final.max() < 1e-3 * initial.max(), (initial, final)
    slack = 1e-6
    assert np.all(inputs >= graph.u_min - slack) and np.all(inputs <= graph.u_max + slack)
    assert np.abs(np.diff(inputs, axis=0)).max() > 0.0, "the controller moves the inputs"


def test_do_mpc_s_own_onnx_conversion_does_not_read_the_graph(tank_onnx):
    """Its operations lack Div and read Slice's bounds from attributes (the form before opset
    10), where opset 17 gives them as inputs; and its Sub does not broadcast a constant vector
    of shape [n] over a row [1, n]. CasADi's GraphBuilder reads all of these."""
    import casadi

    converter = do_mpc.sysid.ONNXConversion(onnx.load(str(tank_onnx)))
    graph = dompc_tank.Graph(str(tank_onnx))
    x = casadi.MX.sym("x", 1, graph.x0.size)
    u = casadi.MX.sym("u", 1, graph.u_min.size)
    with pytest.raises(Exception) as refused:
        converter.convert(x=x, u=u)
    assert "Dimension mismatch" in str(refused.value) or "Div" in str(refused.value), refused.value
    operations = do_mpc.sysid._onnxconversion.ONNXOperations
    assert not hasattr(operations, "Div")
