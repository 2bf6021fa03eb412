"""The Python plant of plant.py on its own: its steady state is the energy balance's, its runs
are the same for a seed, and the fouling drift acts only from its start."""

import itertools

import pytest

import plant


def run(samples, seed, **kwargs):
    return list(plant.simulate(samples, seed, **kwargs))


def test_held_inputs_settle_at_the_energy_balance_s_steady_state():
    power, flow = 8.0, 0.5
    x = [plant.T_AMBIENT, plant.T_AMBIENT]
    for k in range(3000):
        x = plant.step(x, [power, flow], k * plant.TAU, drift=False, drift_start=0.0)
    # dTw/dt = 0: P = kw (Tw - T); dT/dt = 0: P = kl (T - Ta) + rho c F (T - Tin).
    temp = (power + plant.KL * plant.T_AMBIENT + plant.RHO_C * flow * plant.T_IN) / (plant.KL + plant.RHO_C * flow)
    assert x[0] == pytest.approx(temp, rel=1e-9)
    assert x[1] == pytest.approx(temp + power / plant.KW_NOMINAL, rel=1e-9)


def test_a_seed_gives_the_same_run_and_another_seed_another():
    assert run(300, 5, noise=0.1) == run(300, 5, noise=0.1)
    assert run(300, 5) != run(300, 6)


def test_the_inputs_stay_in_their_ranges_and_are_held_ten_to_fifty_samples():
    inputs = [u for _, _, u, _ in run(2000, 11)]
    for i, (lo, hi) in enumerate(plant.INPUT_RANGES):
        column = [u[i] for u in inputs]
        assert all(lo <= v <= hi for v in column)
        holds = [len(list(g)) for _, g in itertools.groupby(column)]
        assert all(plant.HOLD_MIN <= n <= plant.HOLD_MAX for n in holds[:-1])


def test_the_fouling_changes_nothing_before_its_start_and_lowers_the_transfer_after():
    clean, fouled = run(400, 3), run(400, 3, drift=True, drift_start=150.0)
    # y_k is measured at t_k = k tau: up to y_150 the runs agree; the sample after acts under
    # the fouling already, which begins inside it.
    assert [s[3] for s in clean[:151]] == [s[3] for s in fouled[:151]]
    assert clean[151][3] != fouled[151][3]
    assert plant.kw_at(149.0, True, 150.0) == plant.KW_NOMINAL
    assert plant.kw_at(200.0, True, 150.0) == pytest.approx(0.425)
    assert plant.kw_at(400.0, True, 150.0) == plant.KW_FOULED
