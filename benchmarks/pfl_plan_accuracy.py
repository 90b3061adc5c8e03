"""How accurate the E3 integration is along the plans it makes (issue 34: an energy-correct integrator).

``chain_energy_drift.py`` measures the integrators on free swings of the straight chain released at rest
(``--angle``): released near the upright a swing-up goes to, the free chain whips its light tip links, and the E3
settings keep its energy far worse than at 1 rad (``results/energy_3rad/ENERGY_DRIFT.md`` beside
``results/energy/ENERGY_DRIFT.md``; docs/experiments.md, E3, "Integration"). A plan does not visit such states: TSRRT+PFL bounds the held
joints' rates (``max_state_rate``) and the problem bounds every rate. This script asks the question on the plans
themselves. It plans TSRRT+PFL on DEVELOPMENT members of ``passive-arm-family`` with the settings of an E3
evaluation config (its problem keys and TSRRT+PFL parameters; a call budget, not a clock), takes the solution path
(exact or, unsolved, the approximate one) and propagates every segment again from the plan's own state at its
start, with the same control and duration, on the same robot integrated by RK4 at a sub-step ``--refine`` times
shorter (the reference). Per run it reports the largest difference at a segment's end between the plan and the
reference: in the joint angles [rad], in the rates [rad/s], and in the mechanical energy relative to the swing-up's
energy ``E(upright) - E(hanging)``.

    python benchmarks/pfl_plan_accuracy.py --out benchmarks/results/pfl_plan_accuracy
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from ompl_taskspace.benchmark.spec import read_benchmark
from ompl_taskspace.plan import load_problem
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.setup import make_setup
from ompl_taskspace.trajectory import Trajectory

HERE = Path(__file__).resolve().parent
#: (config, development members, call budget): the E3 evaluation configs' settings, members the defaults were
#: chosen on (the family's development members, 0-39)
CASES = (
    ("pfl_swingup_eval_n5.cfg", (0, 1, 2), 20000),
    ("pfl_swingup_eval_n10.cfg", (0, 1, 2), 20000),
    ("pfl_swingup_eval_n20.cfg", (0, 1), 30000),
)


def _settings(cfg: Path) -> tuple[dict[str, str], dict[str, str]]:
    """The config's problem keys (its first experiment's, member left out) and TSRRT+PFL's parameters."""
    spec = read_benchmark(cfg)
    problem = {k: str(v) for k, v in dict(spec.experiments[0].overrides).items() if k != "member"}
    params = next(dict(p.params) for p in spec.planners if p.kind == "tsrrt_pfl")
    return problem, {k: str(v) for k, v in params.items()}


def _solve(setup, planner, calls: int) -> None:
    count = [0]

    def stop() -> bool:
        count[0] += 1
        return count[0] > calls

    setup.clear()
    setup.setPlanner(planner)
    planner.setProblemDefinition(setup.getProblemDefinition())
    planner.setup()
    planner.solve(stop)


def measure(cfg: Path, member: int, calls: int, seed: int, refine: int) -> dict[str, float | int | str]:
    problem_keys, params = _settings(cfg)
    keys = {**problem_keys, "member": str(member)}
    problem = load_problem("passive-arm-family", keys)
    step = float(problem.params["integration_step"])
    reference = load_problem("passive-arm-family", {**keys, "integration_step": str(step / refine)}).dynamics
    setup = make_setup(problem)
    planner = make_planner("tsrrt_pfl", setup, {**params, "seed": str(seed)})
    t0 = time.process_time()
    _solve(setup, planner, calls)
    cpu = time.process_time() - t0
    n = problem.robot.n_dofs
    upright = np.zeros(2 * n)
    upright[0] = np.pi
    scale = reference.energy(upright) - reference.energy(np.zeros(2 * n))
    out: dict[str, float | int | str] = {"member": member, "exact": "yes" if setup.haveExactSolutionPath() else "no"}
    if not setup.haveSolutionPath():
        return {**out, "segments": 0, "cpu": cpu}
    traj = Trajectory.from_path(setup.getSolutionPath(), setup)
    dq = dv = de = total = 0.0
    for k in range(len(traj.durations)):
        x, y = traj.states[k], traj.states[k + 1]
        ref = reference.propagate(x, traj.controls[k], float(traj.durations[k]))
        d = ref - y
        d[:n] = np.remainder(d[:n] + np.pi, 2 * np.pi) - np.pi
        dq = max(dq, float(np.max(np.abs(d[:n]))))
        dv = max(dv, float(np.max(np.abs(d[n:]))))
        e = abs(reference.energy(ref) - reference.energy(y)) / scale
        de, total = max(de, e), total + e
    top_rate = float(np.max(np.abs(traj.states[:, n:])))
    return {
        **out,
        "segments": len(traj.durations),
        "motion [s]": float(np.sum(traj.durations)),
        "largest rate [rad/s]": top_rate,
        "angle error [rad]": dq,
        "rate error [rad/s]": dv,
        "energy error": de,
        "summed energy error": total,
        "cpu": cpu,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--refine", type=int, default=20, help="the reference's sub-step is the setting's / this")
    ap.add_argument("--seed", type=int, default=5, help="TSRRT+PFL's seed (a development seed)")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "pfl_plan_accuracy")
    args = ap.parse_args(argv)
    command = shlex.join(["python", "benchmarks/pfl_plan_accuracy.py", *(argv if argv is not None else sys.argv[1:])])
    rows = []
    for name, members, calls in CASES:
        problem_keys, _ = _settings(HERE / name)
        for member in members:
            r = measure(HERE / name, member, calls, args.seed, args.refine)
            print(name, r, flush=True)
            rows.append((name, problem_keys, calls, r))
    lines = [
        "# E3: the integration's accuracy along TSRRT+PFL's plans",
        "",
        "Generated by `" + command + "` (never edit by hand; see the script's docstring).",
        "",
        f"TSRRT+PFL with each E3 evaluation config's settings on development members of passive-arm-family, seed "
        f"{args.seed}, a call budget per run; every segment of the plan propagated again from the plan's state at its "
        f"start on a reference, RK4 at 1/{args.refine} of the setting's sub-step. Errors are the largest over the "
        "segments' ends; the energy error is relative to the swing-up's energy E(upright) - E(hanging), and its sum over the "
        "segments bounds what the integration can have added or taken along the whole plan.",
        "",
        "| config | integration | member | calls | exact | segments | motion [s] | largest rate [rad/s] | angle error [rad] "
        "| rate error [rad/s] | energy error | summed energy error | CPU [s] |",
        "|---|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, keys, calls, r in rows:
        integration = f"{keys.get('integrator', '?')} at {keys.get('integration_step', '?')} s"
        if not r["segments"]:
            lines.append(
                f"| {name} | {integration} | {r['member']} | {calls} | {r['exact']} | 0 | | | | | | {r['cpu']:.1f} |"
            )
            continue
        lines.append(
            f"| {name} | {integration} | {r['member']} | {calls} | {r['exact']} | {r['segments']} | {r['motion [s]']:.2f} "
            f"| {r['largest rate [rad/s]']:.1f} | {r['angle error [rad]']:.2e} | {r['rate error [rad/s]']:.2e} "
            f"| {100 * float(r['energy error']):.3g} % | {100 * float(r['summed energy error']):.3g} % | {r['cpu']:.1f} |"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "PLAN_ACCURACY.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out / 'PLAN_ACCURACY.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
