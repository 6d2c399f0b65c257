"""Python and the Rust CLI on the same inputs agree to the last printed digit: the numbers
the CLI prints as JSON (shortest round-trip form) parse to exactly the doubles Python
returns."""

import json
import subprocess

import tsov
from conftest import DEFAULT_SPEC, FIXTURES, PAPER_SPEC

STATE = [0.3, -0.2, 0.5, 0.02, 0.0, 0.01]
TARGET = [4.0, -4.0]


def cli(tsov_bin, *args):
    out = subprocess.run([str(tsov_bin), *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def cli_solve(tsov_bin, config, solver):
    return cli(
        tsov_bin,
        "solve",
        "--state", ",".join(map(repr, STATE)),
        "--target", ",".join(map(repr, TARGET)),
        "--config", config,
        "--solver", solver,
        "--json",
    )


def test_reference_solve_agrees_with_the_cli(tsov_bin):
    for config, spec in [("default", DEFAULT_SPEC), ("paper", PAPER_SPEC)]:
        want = cli_solve(tsov_bin, config, "reference")
        got = tsov.solve(spec, STATE, target=TARGET)
        assert got["mode"] == want["mode"]
        assert got["status"] == want["status"]
        assert got["iterations"] == want["iterations"]
        assert got["controls"].tolist() == want["controls"], config
        assert got["cost"] == want["cost"]
        assert got["cost_parts"] == want["cost_parts"]
        assert got["trajectory"].tolist() == want["trajectory"]
        assert got["outputs"].tolist() == want["outputs"]


def test_generated_first_step_agrees_with_the_cli(tsov_bin):
    # The CLI's generated solve of the default configuration: its settings (tolerances at
    # 1e-6), the supervisor's mode at the state, the cold start. A fresh controller's first
    # step does the same.
    want = cli_solve(tsov_bin, "default", "generated")
    c = tsov.Controller("robotic_fish_default", settings={"tol_step": 1e-6, "tol_stat": 1e-6})
    c.set_target(*TARGET)
    u, info = c.step(STATE)
    assert info["mode"] == want["mode"]
    assert info["status"] == want["status"]
    assert info["iterations"] == want["iterations"]
    assert info["cost"] == want["cost"]
    assert c.controls().reshape(-1).tolist() == want["controls"]
    assert u.tolist() == want["controls"][:2]
    assert c.predicted_states().tolist() == want["trajectory"]




def test_simulate_agrees_with_the_cli(tsov_bin):
    # `tsov sim --spec` and tsov.simulate run the same closed loop (reference controller,
    # the spec's ODE as the plant): the same final state and costs, digit for digit.
    spec = FIXTURES / "unicycle.nmpc"
    want = cli(tsov_bin, "sim", "--spec", str(spec), "--target", "1,0.5", "--duration", "6", "--json")
    got = tsov.simulate(spec, target=[1.0, 0.5], duration=6.0)
    assert len(got["u"]) == want["steps"]
    assert dict(zip(got["state_names"], got["x"][-1].tolist())) == want["final_state"]
    assert got["cost"][-1] == want["last_ocp_cost"]
    assert got["mode"][-1] == want["final_mode"]
    assert sum(s == "solved" for s in got["status"]) == want["converged_steps"]
