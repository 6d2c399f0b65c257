"""The default fish controller flies the paper's 8 targets from rest at the origin, on the
model's own dynamics (RK4, 100 steps per second), and the flights are plotted with
matplotlib: the paths, the distance to the target and both inputs over time.

    python examples/closed_loop.py [out.png]

Needs the tsov package (`maturin develop` or the wheel) and matplotlib.
"""

import math
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tsov  # noqa: E402

TARGETS = [(4, 0), (4, -4), (0, -4), (-4, -4), (-4, 0), (-4, 4), (0, 4), (4, 4)]
STEPS = 100  # control periods of 1 s
PLANT_STEPS = 100  # RK4 steps per control period


def fly(target):
    """One flight: states (STEPS + 1, 6), inputs (STEPS, 2), solver statuses."""
    c = tsov.Controller("robotic_fish_default", settings={"tol_step": 1e-6, "tol_stat": 1e-6})
    c.set_target(*target)
    h = c.dt / PLANT_STEPS
    x = np.zeros(c.nx)
    xs, us, statuses = [x], [], []
    for _ in range(STEPS):
        u, info = c.step(x)
        for _ in range(PLANT_STEPS):
            k1 = c.dynamics(x, u)
            k2 = c.dynamics(x + 0.5 * h * k1, u)
            k3 = c.dynamics(x + 0.5 * h * k2, u)
            k4 = c.dynamics(x + h * k3, u)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        xs.append(x)
        us.append(u)
        statuses.append(info["status"])
    return np.array(xs), np.array(us), statuses


def main(out):
    fig, (ax_xy, ax_r, ax_u) = plt.subplots(1, 3, figsize=(15, 4.8))
    t = np.arange(STEPS + 1)
    for target in TARGETS:
        xs, us, statuses = fly(target)
        r = np.hypot(xs[:, 0] - target[0], xs[:, 1] - target[1])
        solved = sum(s == "solved" for s in statuses)
        line = ax_xy.plot(xs[:, 0], xs[:, 1], label=f"{target}: {r[-1] * 1000:.1f} mm")[0]
        ax_xy.plot(*target, "x", color=line.get_color())
        ax_r.semilogy(t, np.maximum(r, 1e-6), color=line.get_color())
        ax_u.plot(t[:-1], us[:, 0], color=line.get_color(), lw=1)
        ax_u.plot(t[:-1], us[:, 1], color=line.get_color(), lw=1, ls="--")
        print(f"target {target}: final distance {r[-1]:.4f} m, {solved}/{STEPS} steps solved")
    ax_xy.set(title="paths from the origin", xlabel="X (m)", ylabel="Y (m)", aspect="equal")
    ax_xy.legend(fontsize=7, title="final distance")
    ax_r.set(title="distance to the target", xlabel="t (s)", ylabel="r (m)")
    ax_u.set(title="inputs: u1 (solid), u2 (dashed)", xlabel="t (s)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "closed_loop.png")
