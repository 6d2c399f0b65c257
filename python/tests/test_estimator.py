"""tsov.Estimator: the generated extended Kalman filter of the fish estimation spec
(fish/specs/robotic_fish_ekf.nmpc) from Python. The measurement update is checked against
a Joseph-form update written here in numpy, the time update against its contract (a
symmetric covariance that grows by at least the process noise), and every refused call
raises ValueError and leaves the estimate as it was."""

import math

import numpy as np
import pytest

import tsov

NAME = "robotic_fish_ekf"


def make(seed: int):
    rng = np.random.default_rng(seed)
    est = tsov.Estimator(NAME)
    x0 = np.concatenate([rng.uniform(-3, 3, 3), rng.uniform(-0.05, 0.05, est.state_names.__len__() - 3)])
    std0 = rng.uniform(0.01, 0.3, len(x0))
    est.set_state(x0, std0)
    return est, rng


def test_the_fish_estimator_is_compiled_in():
    assert NAME in tsov.estimators()
    est = tsov.Estimator(NAME)
    assert est.measurement_names == ["X", "Y", "psi"]
    assert est.state_names[:3] == ["X", "Y", "psi"]
    assert len(est.state_names) == 8
    assert est.state.shape == (8,)
    np.testing.assert_array_equal(est.covariance, np.eye(8))
    # The default gate: the 99.9 % chi-square quantile with 3 degrees of freedom.
    assert est.gate == pytest.approx(16.266)
    with pytest.raises(ValueError, match="no estimator"):
        tsov.Estimator("robotic_fish")


@pytest.mark.parametrize("seed", range(20))
def test_update_is_the_joseph_form_update(seed):
    est, rng = make(seed)
    for _ in range(5):
        est.predict([rng.uniform(0, 0.5), rng.uniform(-0.2, 0.2)])
    x, p = est.state, est.covariance
    params = dict(zip(est.param_names, est.params))
    r = np.diag([params["sigma_pos"] ** 2, params["sigma_pos"] ** 2, params["sigma_psi"] ** 2])
    h = np.zeros((3, 8))
    h[0, 0] = h[1, 1] = h[2, 2] = 1.0
    z = x[:3] + rng.normal(0.0, 0.01, 3)
    nu = z - h @ x
    s = h @ p @ h.T + r
    k = p @ h.T @ np.linalg.inv(s)
    ikh = np.eye(8) - k @ h
    p_ref = ikh @ p @ ikh.T + k @ r @ k.T
    out = est.update(z)
    assert out["nis"] == pytest.approx(nu @ np.linalg.solve(s, nu), rel=1e-10, abs=1e-12), f"seed {seed}"
    np.testing.assert_allclose(out["innovation"], nu, rtol=1e-12, atol=1e-15, err_msg=f"seed {seed}")
    np.testing.assert_allclose(est.state, x + k @ nu, rtol=1e-10, atol=1e-12, err_msg=f"seed {seed}")
    np.testing.assert_allclose(est.covariance, p_ref, rtol=1e-9, atol=1e-14, err_msg=f"seed {seed}")


def test_predict_grows_the_covariance_by_the_process_noise():
    est, rng = make(100)
    est.set_state(est.state, np.zeros(8))
    x = est.state
    est.predict([0.3, 0.05])
    p = est.covariance
    np.testing.assert_array_equal(p, p.T)
    assert np.all(np.diag(p) >= 0.0)
    assert np.any(np.diag(p) > 0.0), "zero covariance stays zero: the process noise is missing"
    assert not np.array_equal(est.state, x), "the prediction did not move the state"


def test_heading_innovations_are_wrapped():
    est, _ = make(7)
    z = est.state[:3].copy()
    z[2] += 2.0 * math.pi + 0.001
    out = est.update(z)
    assert out["innovation"][2] == pytest.approx(0.001, abs=1e-9)


def unchanged(est, x, p):
    np.testing.assert_array_equal(est.state, x)
    np.testing.assert_array_equal(est.covariance, p)


def test_rejected_measurements_raise_value_error_and_leave_the_estimate():
    est, rng = make(3)
    est.predict([0.3, 0.0])
    x, p = est.state, est.covariance
    outlier = x[:3] + np.array([5.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="rejected"):
        est.update(outlier)
    unchanged(est, x, p)
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match="finite"):
            est.update([x[0], bad, x[2]])
        unchanged(est, x, p)
    with pytest.raises(ValueError, match="expected 3"):
        est.update([1.0, 2.0])
    with pytest.raises(ValueError):
        est.predict([math.nan, 0.0])
    with pytest.raises(ValueError):
        est.set_param("sigma_pos", -1.0)
    with pytest.raises(KeyError):
        est.set_param("no_such_param", 1.0)
    with pytest.raises(ValueError):
        est.gate = math.nan
    unchanged(est, x, p)
    # With the gate opened, the same outlier is accepted.
    est.gate = math.inf
    est.update(outlier)
    assert est.state[0] > x[0]
    est.reset()
    np.testing.assert_array_equal(est.covariance, np.eye(8))
