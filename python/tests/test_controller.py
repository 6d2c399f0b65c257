"""tsov.Controller: the generated controllers compiled into the package."""

import math

import numpy as np
import pytest

import tsov


def test_models_are_the_generated_fish():
    assert {"robotic_fish", "robotic_fish_default", "robotic_fish_beat"} <= set(tsov.models())
    with pytest.raises(ValueError, match="no generated controller `pendulum`"):
        tsov.Controller("pendulum")
    with pytest.raises(ValueError, match="no controller `nope`"):
        tsov.Controller("robotic_fish", controller="nope")


def test_names_and_dimensions():
    c = tsov.Controller("robotic_fish", controller="hov")
    assert (c.name, c.controller, c.nx, c.nu, c.np) == ("robotic_fish", "hov", 6, 2, 11)
    assert c.state_names == ["X", "Y", "psi", "u", "v", "omega"]
    assert c.mode == "hov"
    lo, hi = c.input_bounds
    assert lo.tolist() == [0.0, -0.2] and hi.tolist() == [0.5, 0.2]
    assert repr(c) == 'tsov.Controller("robotic_fish", controller="hov")'


def test_a_closed_loop_reaches_the_target():
    c = tsov.Controller("robotic_fish_default", settings={"tol_step": 1e-6, "tol_stat": 1e-6})
    c.set_target(4.0, 0.0)
    lo, hi = c.input_bounds
    x = np.zeros(c.nx)
    for _ in range(100):
        u, info = c.step(x)
        assert u.dtype == np.float64 and u.shape == (2,)
        assert np.all(lo <= u) and np.all(u <= hi)
        assert info["status"] in {"solved", "max_iterations", "min_step"}
        assert info["mode"] in c.mode_names
        for _ in range(10):  # the model's own dynamics, explicit Euler
            x = x + 0.1 * c.dynamics(x, u)
    assert math.hypot(x[0] - 4.0, x[1]) < 0.05, x


def test_errors_raise_and_change_nothing():
    c = tsov.Controller("robotic_fish_default")
    with pytest.raises(ValueError, match="item 2 is NaN"):
        c.step([0, 0, float("nan"), 0, 0, 0])
    with pytest.raises(ValueError, match="expected 6 numbers, got 2"):
        c.step([0, 0])
    with pytest.raises(ValueError, match="finite"):
        c.set_target(float("inf"), 0.0)
    with pytest.raises(KeyError, match="no parameter `nope`"):
        c.set_param("nope", 1.0)
    with pytest.raises(ValueError, match="no parameter with index 99"):
        c.set_param(99, 1.0)
    with pytest.raises(KeyError, match="no mode `fly`"):
        c.set_mode("fly")
    before = c.settings
    with pytest.raises(ValueError, match="tol_step"):
        c.set_settings({"tol_step": -1.0})
    with pytest.raises(KeyError, match="no setting `tol_stepp`"):
        c.set_settings({"tol_stepp": 1e-6})
    with pytest.raises(TypeError, match="must be a bool"):
        c.set_settings({"rti": "yes"})
    assert c.settings == before


def test_parameters_modes_settings_and_reset():
    c = tsov.Controller("robotic_fish_default")
    c.set_target([1.0, -2.0])
    p = c.params
    assert (p[c.param_names.index("X_T")], p[c.param_names.index("Y_T")]) == (1.0, -2.0)
    c.set_param("tau", 9.0)
    assert c.params[c.param_names.index("tau")] == 9.0
    c.set_mode("stage2")
    assert c.mode == "stage2"
    c.set_settings({"max_iter": 5, "rti": True})
    assert c.settings["max_iter"] == 5 and c.settings["rti"] is True
    assert set(c.settings) == set(tsov.setting_names())
    u, info = c.step(np.zeros(6))
    assert info["iterations"] <= 5
    assert c.predicted_states().shape == (c.horizon + 1, c.nx)
    assert c.controls().shape == (c.tc, c.nu)
    c.reset()
    assert c.mode == "stage1"
    assert c.params[c.param_names.index("tau")] == 9.0
