"""tsov.solve and tsov.simulate: any spec through the interpreter and the reference solver."""

import math

import numpy as np
import pytest

import tsov
from conftest import FIXTURES

UNICYCLE = FIXTURES / "unicycle.nmpc"


def test_solve_returns_arrays_and_a_status():
    r = tsov.solve(UNICYCLE, [0.0, 0.0, 0.0], target=[1.0, 0.5])
    assert r["status"] == "solved"
    assert r["controls"].shape == (10,)
    assert r["trajectory"].shape == (21, 3) and r["outputs"].shape == (21, 2)
    assert r["output_names"] == ["ex", "ey"]
    parts = r["cost_parts"]
    assert math.isclose(r["cost"], sum(parts.values()), rel_tol=1e-12)


def test_simulate_drives_the_unicycle_to_its_target():
    r = tsov.simulate(UNICYCLE, target=[1.0, 0.5], duration=30.0)
    assert r["t"].shape == (151,) and r["x"].shape == (151, 3) and r["u"].shape == (150, 2)
    assert len(r["status"]) == 150 and len(r["mode"]) == 150
    x = r["x"][-1]
    assert math.hypot(x[0] - 1.0, x[1] - 0.5) < 0.05, x
    assert np.all(np.abs(r["u"][:, 0]) <= 0.5) and np.all(np.abs(r["u"][:, 1]) <= 1.0)


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="state: expected 3 numbers"):
        tsov.solve(UNICYCLE, [0.0])
    with pytest.raises(KeyError, match="no parameter `Z`"):
        tsov.solve(UNICYCLE, [0.0] * 3, params={"Z": 1.0})
    with pytest.raises(ValueError, match="no mode `stop`"):
        tsov.solve(UNICYCLE, [0.0] * 3, mode="stop")
    with pytest.raises(ValueError, match="duration"):
        tsov.simulate(UNICYCLE, duration=-1.0)
