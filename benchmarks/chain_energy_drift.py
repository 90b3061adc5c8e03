"""Energy drift of the chain integrators on the passive arm (docs/experiments.md E3, issue 34).

For the ``passive-arm`` problem (Pinocchio ABA, the E3 benchmarks' model) at N = 5, 10 and 20,
this script releases the straight chain at rest with the base joint at ``--angle`` rad and
integrates it with zero torque for ``--seconds`` s, sampled every 0.05 s, with

* semi-implicit Euler at 1 ms (the E3 configs' setting before issue 34),
* RK4 at the E3 configs' sub-step (:data:`E3_STEP`, chosen below the damping's stability bound),
* RK4 at the E3 evaluation configs' sub-step where it differs (``pfl_swingup_eval_n20.cfg``: 0.5 ms,
  below the stability bound of every ``passive-arm-family`` member),
* RK4 at the problem's default sub-step (10 ms or half the damping's stability bound, whichever is
  smaller: the sub-step the problem picks at the benchmarks' damping),

and writes ``benchmarks/results/energy/ENERGY_DRIFT.md`` (never edit it by hand)::

    python benchmarks/chain_energy_drift.py

Columns: *undamped drift* is ``max_t |E(t) - E(0)| / (E(0) - E_rest)`` with damping 0 (``E_rest``
hanging at rest: the energy the swing has above its lowest state); *damped loss* is
``(E(T) - E(0)) / (E(0) - E_rest)`` with the benchmarks' damping 0.005 N m s/rad, next to the
reference (RK4 at 0.125 ms) whose difference is the dissipation the integrator adds or cancels;
*cost* is the wall time of one simulated second of a single state (this machine, one core; a
ratio between rows of one run, not an absolute figure).

Explicit integrators are stable on the joint damping only below a step set by the fastest
damped mode, ``h < c / lambda_max(M(q)^-1 B)`` (``c`` = 2 for semi-implicit Euler, 2.785 for
RK4); the table gives ``lambda_max`` over 200 random configurations, which is why the RK4 step
shrinks with N.
"""

from __future__ import annotations

import argparse
import platform
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from ompl_taskspace.problems import make_problem

HERE = Path(__file__).resolve().parent

#: the E3 configs' RK4 sub-step per N [s] (benchmarks/pfl_swingup_n*.cfg)
E3_STEP = {2: 0.01, 5: 0.01, 10: 0.005, 20: 0.001}
#: the E3 evaluation configs' sub-step where it differs from E3_STEP [s] (benchmarks/pfl_swingup_eval_n*.cfg)
EVAL_STEP = {20: 0.0005}
OLD = ("semi_implicit_euler", 0.001)
REFERENCE = ("rk4", 0.000125)
BENCH_DAMPING = 0.005


def _dynamics(n: int, integrator: str, step: float | None, damping: float):
    """The passive arm's dynamics; ``step`` None: the problem's default sub-step."""
    values = {"n_links": n, "damping": damping, "effort_limit": 3.0, "integrator": integrator}
    if step is not None:
        values["integration_step"] = step
    return make_problem("passive-arm", values).dynamics


def energy_run(n: int, integrator: str, step: float, damping: float, angle: float, seconds: float):
    """(max relative error, final relative change, wall time per simulated second [s])."""
    return swing_drift(_dynamics(n, integrator, step, damping), n, seconds, angle)


def swing_drift(dyn, n: int, seconds: float = 5.0, angle: float = 1.0):
    """The energy error of a free swing: the straight ``n``-link chain released at rest, base at ``angle``.

    Errors are relative to ``E(0) - E_rest`` (``E_rest``: hanging at rest), sampled every 0.05 s over
    ``seconds`` [s]; returns (max relative error (inf once not finite), final relative change, wall
    time per simulated second [s]).
    """
    x0 = np.zeros(2 * n)
    x0[0] = angle
    e_rest = dyn.energy(np.zeros(2 * n))
    e0 = dyn.energy(x0)
    x = x0.copy()
    u = np.zeros(dyn.control_dim)
    worst = 0.0
    elapsed = 0.0
    for _ in range(round(seconds / 0.05)):
        t = time.perf_counter()
        x = dyn.propagate(x, u, 0.05)
        elapsed += time.perf_counter() - t
        rel = (dyn.energy(x) - e0) / (e0 - e_rest)
        worst = max(worst, abs(rel)) if np.isfinite(rel) else float("inf")
    final = (dyn.energy(x) - e0) / (e0 - e_rest)
    return worst, final, elapsed / seconds


def damping_rate(n: int, damping: float, samples: int = 200) -> float:
    """Largest real eigenvalue of ``M(q)^-1 B`` [1/s] over random configurations (and hanging)."""
    import pinocchio as pin

    dyn = _dynamics(n, "rk4", None, damping)
    robot = dyn.robot
    data = robot.new_data()
    rng = np.random.default_rng(34)
    worst = 0.0
    for k in range(samples):
        q = np.zeros(n) if k == 0 else rng.uniform(-np.pi, np.pi, n)
        M = np.array(pin.crba(robot.model, data, robot.q_from_x(q)))
        M = np.triu(M) + np.triu(M, 1).T
        worst = max(worst, float(np.linalg.eigvals(np.linalg.solve(M, np.diag(dyn.damping))).real.max()))
    return worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--angle", type=float, default=1.0, help="base joint angle of the release [rad]")
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated time [s]")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "energy")
    args = ap.parse_args()
    rows = []
    for n in (5, 10, 20):
        lam = damping_rate(n, BENCH_DAMPING)
        ref = energy_run(n, *REFERENCE, BENCH_DAMPING, args.angle, args.seconds)[1]
        default = _dynamics(n, "rk4", None, BENCH_DAMPING).integration_step
        settings = [("old E3", OLD), ("E3", ("rk4", E3_STEP[n]))]
        if n in EVAL_STEP:
            settings.append(("E3 evaluation", ("rk4", EVAL_STEP[n])))
        settings.append(("default", ("rk4", default)))
        for label, (integ, step) in settings:
            drift, _, _ = energy_run(n, integ, step, 0.0, args.angle, args.seconds)
            _, loss, cost = energy_run(n, integ, step, BENCH_DAMPING, args.angle, args.seconds)
            rows.append((n, label, integ, step, drift, loss, ref, cost, lam))
            print(f"N = {n} {label}: {integ} {step:g} s: drift {100 * drift:.3g} %, damped {100 * loss:+.3g} %")
    lines = [
        "# Energy drift of the chain integrators (passive arm)",
        "",
        "Generated by `"
        + shlex.join(["python", "benchmarks/chain_energy_drift.py", *sys.argv[1:]])
        + "` (never edit by hand). Release of the straight "
        f"chain at rest, base joint at {args.angle:g} rad, zero torque, {args.seconds:g} s, Pinocchio ABA, "
        f"total length 1 m, mass 1 kg. Damped: {BENCH_DAMPING} N m s/rad per joint (the E3 benchmarks'), "
        "reference RK4 at 0.125 ms. Target (issue 34): undamped drift of the E3 setting below 0.5 % at N = 20.",
        "",
        "| N | setting | integrator | sub-step [s] | undamped drift [%] | damped change [%] | "
        "reference damped change [%] | cost [s per simulated s] | lambda_max(M^-1 B) [1/s] | target |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n, label, integ, step, drift, loss, ref, cost, lam in rows:
        target = ""
        if n == 20 and label in ("E3", "E3 evaluation"):
            target = "met" if drift < 0.005 else "MISSED"
        lines.append(
            f"| {n} | {label} | {integ} | {step:g} | {100 * drift:.3g} | {100 * loss:+.3g} | {100 * ref:+.3g} | "
            f"{cost:.3g} | {lam:.3g} | {target} |"
        )
    lines += [
        "",
        "An infinite drift or a `nan` change is a diverged integration (the step is above the damping's "
        "stability bound `c / lambda_max`, c = 2 for semi-implicit Euler and 2.785 for RK4).",
        "",
        f"Machine: {platform.machine()}, Python {platform.python_version()}.",
        "",
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "ENERGY_DRIFT.md"
    path.write_text("\n".join(lines))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
