"""How a held torque changes the swing-up controller at the upright (docs/experiments.md E3, issue 6).

TS-RRT+PFL recomputes the PFL torques once per propagation step and holds them over the step.
This script linearises, about the upright at rest, the swing-up controller of
:func:`~ompl_taskspace.planners.ts_rrt_pfl.make_swingup_controller` (shape task holding every
actuated joint but the hip straight, COM-angle task through the hip, here with
``theta_com'' = 0`` commanded) in two ways, and writes the comparison into
``benchmarks/results/pfl_sampled_loop/SAMPLED_LOOP.md`` (never edit it by hand)::

    python benchmarks/pfl_sampled_loop.py

* *continuous*: ``x' = (q', q''(x))`` with ``q''`` the accelerations PFL realises (central
  differences); its fastest growth rate is ``max Re(lambda)``;
* *sampled*: one propagation step ``x+ = propagate(x, u(x), dt)`` through the problem's own
  dynamics (Pinocchio ABA, its integrator and sub-steps) with the torques ``u(x)`` held; its
  fastest growth rate is ``max Re(log z) / dt`` over the eigenvalues ``z``.

Where the two differ the hold, not the controller, sets the behaviour near the goal: the search
can pass through the upright but the chain's shape does not settle there. *Sampled, lead* is the
same step with the torques of the state predicted half a step ahead
(:func:`~ompl_taskspace.controllers.pfl_steering.predict_state`), the controller of
``tsrrt_pfl``'s goal approach (``approach_distance``). For the fastest sampled
mode the table also gives where it lives: the joint with the largest rate in its eigenvector and
the share of its joint-rate norm (squared) in the joints between the base and the hip.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import fields
from pathlib import Path

import numpy as np

from ompl_taskspace.benchmark.spec import read_benchmark
from ompl_taskspace.controllers.pfl_steering import predict_state
from ompl_taskspace.core.dynamics import wrap_angles
from ompl_taskspace.core.exit_noise import silence_exit_noise
from ompl_taskspace.planner_registry import planner_spec
from ompl_taskspace.planners.ts_rrt_pfl import SwingUpOptions, make_swingup_controller
from ompl_taskspace.problems import make_problem

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "pfl_sampled_loop" / "SAMPLED_LOOP.md"
CONFIGS = ("pfl_swingup_n5.cfg", "pfl_swingup_n10.cfg", "pfl_swingup_n20.cfg")
STEPS = (0.01, 0.005, 0.002, 0.001)


def growth_rates(config: Path, propagation_step: float | None) -> dict[str, float]:
    """Fastest continuous and sampled growth rates [1/s] of the config's swing-up controller at the upright."""
    spec = read_benchmark(config)
    overrides = dict(spec.experiments[0].overrides)
    if propagation_step is not None:
        overrides["propagation_step"] = str(propagation_step)
    problem = make_problem(spec.problem, overrides)
    entry = next(p for p in spec.planners if p.kind == "tsrrt_pfl")
    names = {f.name for f in fields(SwingUpOptions)}
    values = {k: v for k, v in planner_spec("tsrrt_pfl").parse(dict(entry.params)).items() if k in names}
    robot, dyn = problem.robot, problem.dynamics
    _, pfl = make_swingup_controller(
        robot, problem.task_space, SwingUpOptions(**values), control_low=dyn.control_low, control_high=dyn.control_high
    )
    n = robot.n_dofs
    x_eq = np.asarray(problem.goal.center, dtype=float)
    acc: list[np.ndarray | None] = [None] * len(pfl.tasks)
    acc[-1] = np.zeros(1)
    dt = problem.propagation_step

    def difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return wrap_angles(a - b, dyn.angle_mask)

    def flow(x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[n:], pfl.compute(x, acc).qdd])

    def step(x: np.ndarray) -> np.ndarray:
        return dyn.propagate(x, pfl.compute(x, acc).u, dt)

    def step_lead(x: np.ndarray) -> np.ndarray:
        ahead = predict_state(x, pfl.compute(x, acc).qdd, 0.5 * dt)
        return dyn.propagate(x, pfl.compute(ahead, acc).u, dt)

    dim = 2 * n
    A = np.empty((dim, dim))
    J = np.empty((dim, dim))
    J_lead = np.empty((dim, dim))
    eps = 1e-7
    for j in range(dim):
        e = np.zeros(dim)
        e[j] = eps
        A[:, j] = (flow(x_eq + e) - flow(x_eq - e)) / (2 * eps)
        J[:, j] = difference(step(x_eq + e), step(x_eq - e)) / (2 * eps)
        J_lead[:, j] = difference(step_lead(x_eq + e), step_lead(x_eq - e)) / (2 * eps)
    continuous = float(np.max(np.linalg.eigvals(A).real))
    lead = float(np.max(np.log(np.linalg.eigvals(J_lead).astype(complex)).real) / dt)
    z, modes = np.linalg.eig(J)
    rates = np.log(z.astype(complex)).real / dt
    fastest = int(np.argmax(rates))
    joint_rates = np.abs(modes[n:, fastest]) ** 2
    held = {int(k) for k in pfl.tasks[0].space.indices}
    hip = next(int(k) for k in np.flatnonzero(robot.actuated) if int(k) not in held)
    return {
        "n_links": n,
        "dt": dt,
        "continuous": continuous,
        "sampled": float(rates[fastest]),
        "lead": lead,
        "hip": hip,
        "peak_joint": int(np.argmax(joint_rates)),
        "below_hip": float(np.sum(joint_rates[:hip]) / np.sum(joint_rates)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(OUT), help="markdown file to write")
    args = parser.parse_args(argv)
    silence_exit_noise()
    rows = []
    for name in CONFIGS:
        config = HERE / name
        own = growth_rates(config, None)
        others = [(name, False, growth_rates(config, dt)) for dt in STEPS if not math.isclose(dt, own["dt"])]
        rows.extend(sorted([(name, True, own), *others], key=lambda row: -row[2]["dt"]))
    lines = [
        "# TS-RRT+PFL swing-up: the held torque at the upright",
        "",
        "Generated by `python benchmarks/pfl_sampled_loop.py`. Do not edit: rerun it.",
        "",
        "The swing-up controller of each E3 config (shape held, COM angle through the hip, "
        "`theta_com'' = 0`) linearised about the upright at rest. *Continuous*: the fastest growth rate "
        "`max Re(lambda)` of `x' = (q', q''(x))` with the accelerations PFL realises. *Sampled*: "
        "`max Re(log z) / dt` of one propagation step through the problem's dynamics with PFL's torques "
        "held over it. A sampled rate well above the continuous one is the hold's doing. *Sampled, lead*: the "
        "same step with the torques of the state predicted half a step ahead (the goal approach's controller, "
        "`approach_distance`). The last three "
        "columns locate the fastest sampled mode: the hip (the free joint; joint 0 is the passive base), the "
        "joint with the largest rate in the mode, and the share of the mode's squared joint rates in joints "
        "0 to hip - 1.",
        "",
        "| config | links | propagation step [ms] | the config's step | continuous [1/s] | sampled [1/s] "
        "| sampled, lead [1/s] | hip joint | mode's fastest joint | mode below the hip |",
        "|---|---:|---:|:---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, own_step, r in rows:
        lines.append(
            f"| `{name}` | {r['n_links']} | {r['dt'] * 1e3:g} | {'yes' if own_step else ''} | "
            f"{r['continuous']:.3g} | {r['sampled']:.3g} | {r['lead']:.3g} | {r['hip']} | {r['peak_joint']} | "
            f"{r['below_hip']:.0%} |"
        )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
