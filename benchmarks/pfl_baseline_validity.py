"""E3's fair baselines: the velocity bound at which a random control keeps a node valid for a step.

OMPL's ``control::RRT`` and ``KPIECE1`` extend a node by a control drawn uniformly from the
torque box, held for a random number of propagation steps, and keep the motion only up to its
last valid state (``propagateWhileValid``): a control that leaves the state's bounds within its
first step adds nothing. At the passive arm's 12 rad/s bound almost every such control does: the
light tip links, damped at a time constant well under a millisecond, take up relative rates of
order ``tau / b`` (hundreds of rad/s) within one step. This script measures, on DEVELOPMENT
members of ``passive-arm-family`` (the E3 settings of each N: damping 0.005, the configs'
propagation and integration steps), the joint rates one shortest control reaches from the start,
and chooses each N's velocity bound as the smallest multiple of 10 rad/s (at least 12) at or above
the 90th percentile of those rates over the members: with it at least 9 in 10 random controls
keep a node valid for a step. The same bound is then every planner's (the problem is the same for
all). Spong's acrobot at the E3 acrobot settings is measured at its own bounds beside.

    python benchmarks/pfl_baseline_validity.py        # writes results/pfl_baseline_validity/BASELINE_VALIDITY.md
"""

from __future__ import annotations

import argparse
import math
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup, numpy_validity

HERE = Path(__file__).resolve().parent
#: N -> (propagation step, integration sub-step) [s], as the E3 configs
SETTINGS = {2: (0.01, 0.01), 5: (0.01, 0.01), 10: (0.005, 0.005), 20: (0.002, 0.001)}
#: N -> the family's torque_scale in the E3 evaluation configs (1 where unset; none since the family draws
#: the 2-link arms' torque around the uniform arm's, 2.45 x, issue 34)
TORQUE_SCALE: dict[int, float] = {}
DAMPING = 0.005
MEMBERS = (0, 1, 2)
CONTROLS = 1000
QUANTILE = 90.0
SEED = 3403


def _problem(n: int, member: int, velocity_limit: float):
    step, sub = SETTINGS[n]
    return make_problem(
        "passive-arm-family",
        {
            "member": member,
            "n_links": n,
            "torque_scale": TORQUE_SCALE.get(n, 1.0),
            "damping": DAMPING,
            "propagation_step": step,
            "integration_step": sub,
            "velocity_limit": velocity_limit,
            "task_space": "com_hip",
        },
    )


def _rates(problem, rng: np.random.Generator) -> np.ndarray:
    """The largest joint rate [rad/s] after one shortest control from the start, per random control."""
    dyn = problem.dynamics
    n = problem.robot.n_dofs
    U = rng.uniform(dyn.control_low, dyn.control_high, (CONTROLS, dyn.control_dim))
    out = np.empty(CONTROLS)
    for i, u in enumerate(U):
        x = problem.start
        peak = 0.0
        for _ in range(problem.min_control_steps):
            x = dyn.propagate(x, u, problem.propagation_step)
            peak = max(peak, float(np.abs(x[n:]).max()) if np.isfinite(x).all() else math.inf)
        out[i] = peak
    return out


def _valid_share(problem, rng: np.random.Generator) -> float:
    """Share of random controls whose state after one shortest control passes the problem's own validity check."""
    setup = make_setup(problem)
    valid = numpy_validity(setup)
    dyn = problem.dynamics
    U = rng.uniform(dyn.control_low, dyn.control_high, (CONTROLS, dyn.control_dim))
    ok = 0
    for u in U:
        x = problem.start
        good = True
        for _ in range(problem.min_control_steps):
            x = dyn.propagate(x, u, problem.propagation_step)
            good = good and bool(valid(x))
        ok += good
    return ok / CONTROLS


def choose(n: int) -> tuple[float, list[str]]:
    """N's velocity bound [rad/s] and the table rows of its members."""
    rows, pooled = [], []
    for k in MEMBERS:
        rates = _rates(_problem(n, k, 12.0), np.random.default_rng((SEED, n, k)))
        pooled.append(rates)
        p10, p50, p90 = np.percentile(rates, [10, 50, 90])
        rows.append((k, p10, p50, p90, float(np.mean(rates <= 12.0))))
    bound = max(12.0, 10.0 * math.ceil(np.percentile(np.concatenate(pooled), QUANTILE) / 10.0))
    lines = []
    for k, p10, p50, p90, at12 in rows:
        share = _valid_share(_problem(n, k, bound), np.random.default_rng((SEED + 1, n, k)))
        lines.append(
            f"| {n} | {k} | {p10:.0f} | {p50:.0f} | {p90:.0f} | {100 * at12:.1f} % | {bound:g} | {100 * share:.1f} % |"
        )
    return bound, lines


def acrobot_row() -> str:
    problem = make_problem(
        "acrobot",
        {
            "torque_limit": 10,
            "goal_radius": 0.3,
            "goal_weights": "1 1 0.2 0.2",
            "task_space": "com_hip",
            "integrator": "rk4",
            "integration_step": 0.005,
            "propagation_step": 0.01,
        },
    )
    share = _valid_share(problem, np.random.default_rng((SEED, 0)))
    return (
        f"Spong's acrobot at 10 N m (`pfl_swingup_acrobot.cfg`'s settings, its own bounds): {100 * share:.1f} % valid."
    )


def _torque_text() -> str:
    """How the torque bounds of the measured members were set, for the report."""
    return f"torque_scale {TORQUE_SCALE} where not 1" if TORQUE_SCALE else "the torque bounds as the family draws them"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE / "results" / "pfl_baseline_validity")
    args = parser.parse_args()
    lines = [
        "# E3 fair baselines: velocity bounds at which random controls keep a node valid",
        "",
        f"Generated by `python benchmarks/pfl_baseline_validity.py` on {datetime.now(UTC):%Y-%m-%d} (never edit by hand).",
        "",
        f"DEVELOPMENT members {', '.join(map(str, MEMBERS))} of `passive-arm-family`, damping {DAMPING:g} N m s/rad "
        f"({_torque_text()}, as the evaluation configs), "
        f"{CONTROLS} controls per member drawn uniformly from the torque box and held for the shortest "
        "control duration (one propagation step) from the start, hanging at rest. Rates are the largest "
        "joint rate reached [rad/s]; *valid at 12* is the share within the passive arm's old 12 rad/s bound; "
        f"the chosen bound is the smallest multiple of 10 rad/s at or above the {QUANTILE:g}th percentile "
        "of the pooled rates (at least 12); *valid at the bound* is the share passing the problem's own "
        "validity check with it (fresh controls).",
        "",
        "| N | member | rate p10 | rate p50 | rate p90 | valid at 12 | chosen bound [rad/s] | valid at the bound |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for n in SETTINGS:
        _, rows = choose(n)
        lines += rows
    lines += ["", acrobot_row(), ""]
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "BASELINE_VALIDITY.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    from ompl_taskspace.core.exit_noise import silence_exit_noise

    silence_exit_noise()  # nanobind's leak report at exit is noise
    raise SystemExit(main())
