"""How long one bounding motion primitive takes to simulate, per terrain of the suite.

For each terrain (``flat``, ``steps``, ``gaps``, ``slope``, ``rough``) this script builds the
``bounding`` problem, draws ``--primitives`` primitives as the planner meets them (a random walk:
from the standing start, parameters uniform in the control box; each valid primitive's end state
is the next start with probability 0.8, else the walk restarts from the standing start; seeded by
``--seed``), and times ``BoundingDynamics.simulate`` on each of them, one at a time, after
``--warmup`` untimed primitives: the elapsed time (``time.perf_counter``) and the CPU time of the
thread (``time.thread_time``; on a shared machine the elapsed time also counts the time other
processes had the core, the CPU time does not); with ``--repeats k`` each primitive is simulated
``k`` times in a row and the fastest of the ``k`` is kept, elapsed and CPU (the primitive is
deterministic, so the ``k`` runs do the same work, and what the others on a shared machine add
is never negative). It reports per terrain: the primitives, their
outcomes, the total time, the integration steps per primitive (the simulator's own counter), and
the milliseconds per primitive, elapsed and CPU: median with its distribution-free 95 % interval
(order statistics of the binomial, :func:`median_interval`), and the mean; and a fixed reference
workload timed before and after each terrain (:func:`reference_ms`), the machine's speed at the
time. ``--baseline`` puts an earlier run's ``speed.json`` (of another version of the code) beside,
with the speed-up per terrain as measured, corrected by the two runs' reference workloads, and in
CPU time (when both runs have it), whether the outcomes are the same, and whether every primitive
ended the same, bit for bit (``results_sha256``: a hash of each timed primitive's status, end state
and duration; ``n/a`` beside a run made before it was recorded); ``--baseline`` given more than
once puts each beside, one section each. The code's commit is the one of the checkout the package
was imported from. The walk of the timed primitives is the same for every version
of the code (same seed, same control box), so runs of two versions time the same primitives as long
as the primitives' results are the same. Run both with the same ``PYTHONHASHSEED`` (the report
gives it): where the primitive code iterates a set of leg names, the order, and with it the bits
of the results, can follow Python's string hashes.

The primitive is the bounding problem's default, bounds that chain; ``--settle`` times the
hop-and-settle primitive (every bound ends at rest), the only one before issue 35: runs made
before it (``baseline_75eb8f8`` among the committed results) timed that one, so compare with them
with ``--settle``. The committed reports: ``SPEED.md`` (chaining) and ``settle/SPEED.md``, each
beside a baseline run in ``baseline_<commit>/`` and ``baseline_<commit>_settle/``; and
``control_every_dev/k<k>/`` (the development walk with the controller every ``k`` integration
steps, beside ``k1``); ``side_by_side_<commit>/`` and ``side_by_side_<commit>_settle/`` (``--against``
that commit).

Outcome statistics: ``speed.json`` keeps each timed primitive's status and duration and each valid
one's end velocities, and beside a baseline that has them too ``SPEED.md`` compares the two runs'
primitives statistically (:func:`outcome_test`, a chi-square test of the outcome counts;
:func:`distribution_test`, two-sample Kolmogorov-Smirnov tests of the durations and end
velocities; per terrain and pooled; scipy): for a change that keeps the behaviour but not its bits
(``--control-every``, the controller's rate), where the two runs' walks part after the first
primitive that ends otherwise and "same results" says no.

Side by side: ``--against REV`` (a git revision of this checkout, checked out in a temporary ``git
worktree`` for the run, or the folder of a checkout) starts a worker process running this script with
that version's package first on ``PYTHONPATH`` and has it time the same primitives (this run's walk) in turn with this run, each
primitive by both before the next, the order alternating, so that both versions see the same load
on a shared machine; ``SPEED.md`` then has both versions' CPU times per terrain, the CPU speed-up
(ratio of medians, and the median of the per-primitive ratios with its interval) and whether every
primitive ended the same in both, bit for bit. The worker inherits ``PYTHONHASHSEED``.

Seeds: the default ``--seed 1000`` is the evaluation walk; the primitives the simulation was
optimised on, and the control period chosen on, came from other seeds (the development walk,
``--seed 2000``).

Writes ``SPEED.md`` and ``speed.json`` to ``--out`` (default
``benchmarks/results/bounding_primitive_speed``); nothing in them is typed by hand.

    python benchmarks/bounding_primitive_speed.py                     # 300 primitives per terrain
    python benchmarks/bounding_primitive_speed.py --primitives 50 --terrains flat,rough --out /tmp/speed
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from ompl_taskspace.locomotion.bounding.terrain import TERRAINS
from ompl_taskspace.problems import make_problem

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "results" / "bounding_primitive_speed"


def median_interval(values: list[float], level: float = 0.95) -> tuple[float, float]:
    """Distribution-free interval of the median: order statistics ``(x_(j), x_(k))`` of the sample.

    ``j`` and ``k`` are the binomial ``Bin(n, 1/2)`` quantiles (normal approximation
    ``n/2 -+ z sqrt(n)/2``, rounded outward), so the interval covers the population median with
    probability about ``level`` for any continuous distribution.
    """
    xs = sorted(values)
    n = len(xs)
    if n == 0:
        return math.nan, math.nan
    z = {0.95: 1.959964}.get(level, 1.959964)
    half = z * math.sqrt(n) / 2.0
    j = max(int(math.floor(n / 2.0 - half)), 0)
    k = min(int(math.ceil(n / 2.0 + half)), n - 1)
    return xs[j], xs[k]


def walk(dynamics: Any, start: np.ndarray, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``count`` primitive ``(start state, parameters)`` pairs of the seeded random walk (module docstring)."""
    rng = np.random.default_rng(seed)
    x = start.copy()
    pairs: list[tuple[np.ndarray, np.ndarray]] = []
    while len(pairs) < count:
        u = rng.uniform(dynamics.control_low, dynamics.control_high)
        pairs.append((x.copy(), u))
        res = dynamics.simulate(x, u)
        x = res.x if (res.ok and rng.random() < 0.8) else start.copy()
    return pairs


def reference_ms(robot: Any, repeats: int = 2000) -> float:
    """Milliseconds of a fixed reference workload: ``repeats`` times a Pinocchio mass matrix, a
    12 x 12 ``np.linalg.solve`` and a few small numpy operations, the kind of work a primitive's
    step does. Timed beside each terrain, it tells how fast the (shared) machine was then: two runs'
    times per primitive divided by their reference times compare the code, not the machine's load."""
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    q = pin.neutral(model)
    a = np.eye(12) + 0.01
    b = np.ones((12, 2))
    t0 = time.perf_counter()
    for _ in range(repeats):
        m = pin.crba(model, data, q)
        x = np.linalg.solve(a, b)
        np.clip(x[:4, 0] + m[0, 0], -1.0, 1.0)
    return 1e3 * (time.perf_counter() - t0)


def time_terrain(
    terrain: str,
    primitives: int,
    seed: int,
    warmup: int,
    settle: bool = False,
    repeats: int = 1,
    control_every: int | None = None,
    against: Against | None = None,
) -> dict[str, Any]:
    """Time ``primitives`` primitives of the walk on ``terrain`` (module docstring; ``settle``: hop-and-settle;
    ``repeats``: the fastest of that many runs of each primitive; ``control_every``: the problem's
    ``control_every``, None for its default; ``against``: the same primitives timed by another version
    in turn, its record under ``"against"``)."""
    params = {"terrain": terrain, "settle": "true" if settle else "false"}
    if control_every is not None:
        params["control_every"] = str(control_every)
    problem = make_problem("bounding", params)
    dyn: Any = problem.dynamics  # BoundingDynamics
    pairs = walk(dyn, problem.start, primitives + warmup, seed)
    for x, u in pairs[:warmup]:
        dyn.simulate(x, u)
    sim = dyn.simulator
    steps0 = getattr(sim, "integration_steps", None)  # a counter older versions do not have
    ms: list[float] = []
    cpu_ms: list[float] = []
    outcomes: Counter[str] = Counter()
    digest = hashlib.sha256()  # every primitive's status, end state and duration, bit for bit
    statuses: list[str] = []
    durations: list[float] = []
    end_velocities: list[list[float]] = []  # (x', z', pitch') at the end of each valid primitive
    control0 = getattr(sim, "control_steps", None)  # a counter older versions do not have
    other: dict[str, Any] | None = None  # the side-by-side worker's times and results of the same primitives
    if against is not None:
        other = against.start(terrain, settle, control_every, warmup, pairs)
    ref = [reference_ms(problem.robot)]
    cpu0 = time.process_time()
    cpu_other = 0.0  # this process's CPU time while it waited for the worker (not this version's)
    for i, (x, u) in enumerate(pairs[warmup:], start=warmup):
        if against is not None and other is not None and i % 2 == 1:  # the order alternates, neither always first
            c0 = time.process_time()
            against.time(other, i, repeats)
            cpu_other += time.process_time() - c0
        elapsed, used, res = time_primitive(dyn, x, u, repeats)
        if against is not None and other is not None and i % 2 == 0:
            c0 = time.process_time()
            against.time(other, i, repeats)
            cpu_other += time.process_time() - c0
        ms.append(elapsed)
        cpu_ms.append(used)
        outcomes[res.status] += 1
        digest.update(result_bytes(res))
        statuses.append(res.status)
        durations.append(float(res.duration))
        if res.ok:
            end_velocities.append([float(c) for c in res.x[7:10]])
    cpu = time.process_time() - cpu0 - cpu_other
    ref.append(reference_ms(problem.robot))
    lo, hi = median_interval(ms)
    clo, chi = median_interval(cpu_ms)
    steps = None if steps0 is None else (sim.integration_steps - steps0) / max(len(ms) * repeats, 1)
    controls = None if control0 is None else (sim.control_steps - control0) / max(len(ms) * repeats, 1)
    return {
        "terrain": terrain,
        "primitives": len(ms),
        "outcomes": dict(sorted(outcomes.items(), key=lambda kv: -kv[1])),
        "results_sha256": digest.hexdigest(),
        "total_s": sum(ms) / 1e3,
        "cpu_s": cpu,
        "steps_per_primitive": steps,
        "control_steps_per_primitive": controls,
        "control_every": getattr(dyn.options, "control_every", 1),
        "ms_median": float(np.median(ms)),
        "ms_median_ci95": [lo, hi],
        "ms_mean": float(np.mean(ms)),
        "ms_p90": float(np.percentile(ms, 90)),
        "cpu_ms_median": float(np.median(cpu_ms)),
        "cpu_ms_median_ci95": [clo, chi],
        "cpu_ms_mean": float(np.mean(cpu_ms)),
        "reference_ms": float(np.mean(ref)),
        "ms": ms,
        "cpu_ms": cpu_ms,
        "statuses": statuses,
        "durations": durations,
        "end_velocities": end_velocities,
        **({} if against is None or other is None else {"against": against.summary(other)}),
    }


def time_primitive(dyn: Any, x: np.ndarray, u: np.ndarray, repeats: int) -> tuple[float, float, Any]:
    """Elapsed and CPU (thread) milliseconds of one primitive, the fastest of ``repeats`` runs, and its result."""
    clock, cpu_clock = time.perf_counter, time.thread_time
    elapsed, used = math.inf, math.inf
    for _ in range(repeats):
        c0 = cpu_clock()
        t0 = clock()
        res = dyn.simulate(x, u)
        t1 = clock()
        c1 = cpu_clock()
        elapsed, used = min(elapsed, t1 - t0), min(used, c1 - c0)
    return 1e3 * elapsed, 1e3 * used, res


def result_bytes(res: Any) -> bytes:
    """What ``results_sha256`` hashes of one primitive: its status, duration and end state, bit for bit."""
    return f"{res.status} {res.duration.hex()} ".encode() + np.asarray(res.x, dtype=float).tobytes()


# ------------------------------------------------------------------------------ side by side (--against)
def worker() -> None:
    """Time primitives for a parent run (``--against``): JSON jobs on stdin, one JSON line answered each.

    ``{"terrain", "settle", "control_every", "warmup", "pairs"}`` builds the terrain's problem with
    this process's package, simulates the ``warmup`` first pairs untimed and answers with the
    package's commit; ``{"i", "repeats"}`` times pair ``i`` (:func:`time_primitive`) and answers with
    its elapsed and CPU milliseconds and :func:`result_bytes` (hex).
    """
    dyn: Any = None
    pairs: list[tuple[np.ndarray, np.ndarray]] = []
    for line in sys.stdin:
        job = json.loads(line)
        if "terrain" in job:
            params = {"terrain": job["terrain"], "settle": "true" if job["settle"] else "false"}
            if job["control_every"] is not None:
                params["control_every"] = str(job["control_every"])
            dyn = make_problem("bounding", params).dynamics
            pairs = [(np.array(x, dtype=float), np.array(u, dtype=float)) for x, u in job["pairs"]]
            for x, u in pairs[: job["warmup"]]:
                dyn.simulate(x, u)
            out: dict[str, Any] = {"commit": machine()["commit"]}
        else:
            x, u = pairs[job["i"]]
            elapsed, used, res = time_primitive(dyn, x, u, int(job["repeats"]))
            out = {"ms": elapsed, "cpu_ms": used, "result": result_bytes(res).hex(), "status": res.status}
        sys.stdout.write(json.dumps(out) + "\n")
        sys.stdout.flush()
    os._exit(0)  # the parent closed the jobs: no interpreter teardown (the bindings' exit reports are noise)


class Against:
    """A worker process (:func:`worker`) running this script with the package of ``tree`` first on ``PYTHONPATH``:
    the same primitives timed by the two versions in turn, in one run (``--against``)."""

    def __init__(self, tree: Path, label: str) -> None:
        self.tree = tree
        self.label = label  # the --against argument (a revision or a folder), for the report
        env = dict(os.environ, PYTHONPATH=str(tree))
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--worker"],
            cwd=tree,
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )

    def _ask(self, job: dict[str, Any]) -> dict[str, Any]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(json.dumps(job) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the worker with the package of {self.tree} stopped (exit {self.proc.poll()})")
        return dict(json.loads(line))

    def start(
        self, terrain: str, settle: bool, control_every: int | None, warmup: int, pairs: list[tuple[Any, Any]]
    ) -> dict[str, Any]:
        """Hand the worker a terrain's primitives; the record its timings go into."""
        job = {"terrain": terrain, "settle": settle, "control_every": control_every, "warmup": warmup}
        job["pairs"] = [[x.tolist(), u.tolist()] for x, u in pairs]
        answer = self._ask(job)
        return {"commit": answer["commit"], "ms": [], "cpu_ms": [], "results": [], "statuses": []}

    def time(self, record: dict[str, Any], i: int, repeats: int) -> None:
        """The worker times pair ``i`` into ``record``."""
        answer = self._ask({"i": i, "repeats": repeats})
        record["ms"].append(answer["ms"])
        record["cpu_ms"].append(answer["cpu_ms"])
        record["results"].append(answer["result"])
        record["statuses"].append(answer["status"])

    def summary(self, record: dict[str, Any]) -> dict[str, Any]:
        """The worker's side of a terrain, as ``speed.json`` keeps it."""
        digest = hashlib.sha256()
        for hexed in record["results"]:
            digest.update(bytes.fromhex(hexed))
        clo, chi = median_interval(record["cpu_ms"])
        return {
            "against": self.label,
            "commit": record["commit"],
            "ms": record["ms"],
            "cpu_ms": record["cpu_ms"],
            "cpu_ms_median": float(np.median(record["cpu_ms"])),
            "cpu_ms_median_ci95": [clo, chi],
            "outcomes": dict(Counter(record["statuses"]).most_common()),
            "results_sha256": digest.hexdigest(),
        }

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait(timeout=60)


def _against_section(results: list[dict[str, Any]]) -> list[str]:
    """The lines of ``SPEED.md`` for a side-by-side run (``--against``): the same primitives, both versions."""
    rows = [r for r in results if "against" in r]
    if not rows:
        return []
    a0 = rows[0]["against"]
    lines = [
        "",
        f"## Side by side with `--against {a0['against']}` (the package at commit {a0['commit']})",
        "",
        "The same primitives timed by both versions in one run, in turn (the other version in a worker process, "
        "each primitive by both before the next, the order alternating), so that both see the same load. "
        "CPU ms per primitive: median [95 % interval] of each; the CPU speed-up, the ratio of the medians (the "
        "other version's over this one's) with the lowest and highest ratio the two intervals allow, and the "
        "median of the per-primitive ratios with its distribution-free 95 % interval. Same results: every "
        "primitive ended the same, bit for bit (status, end state, duration).",
        "",
        "| terrain | other CPU ms median [95 %] | this run CPU ms median [95 %] | CPU speed-up [interval] |"
        " per-primitive CPU ratio: median [95 %] | outcomes other | same results |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        a = r["against"]
        olo, ohi = a["cpu_ms_median_ci95"]
        lo, hi = r["cpu_ms_median_ci95"]
        ratios = [b / c for b, c in zip(a["cpu_ms"], r["cpu_ms"], strict=True) if c > 0]
        rlo, rhi = median_interval(ratios)
        outcomes = ", ".join(f"{k} {v}" for k, v in a["outcomes"].items())
        same = "yes" if a["results_sha256"] == r["results_sha256"] else "no"
        lines.append(
            f"| {r['terrain']} | {a['cpu_ms_median']:.2f} [{olo:.2f}, {ohi:.2f}] | {r['cpu_ms_median']:.2f} "
            f"[{lo:.2f}, {hi:.2f}] | {a['cpu_ms_median'] / r['cpu_ms_median']:.2f} [{olo / hi:.2f}, {ohi / lo:.2f}] | "
            f"{float(np.median(ratios)):.2f} [{rlo:.2f}, {rhi:.2f}] | {outcomes} | {same} |"
        )
    return lines


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    import pinocchio

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            names = [line.split(":", 1)[1].strip() for line in f if line.startswith("model name")]
        if names:
            cpu = names[0]
    except OSError:
        pass
    import ompl_taskspace

    # the commit of the package that was timed (the checkout it was imported from)
    root = Path(ompl_taskspace.__file__).resolve().parent.parent
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = bool(
            subprocess.run(
                ["git", "-C", str(root), "status", "--porcelain", "--", "ompl_taskspace/locomotion/bounding"],
                capture_output=True,
                text=True,
                check=True,
            ).stdout.strip()
        )
        commit += " (bounding package modified)" if dirty else ""
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pinocchio.__version__,
        "platform": platform.platform(),
        "commit": commit,
        "hash_seed": os.environ.get("PYTHONHASHSEED", "random"),
    }


def _cpu_median(r: dict[str, Any]) -> str:
    """``median [lo, hi]`` of a terrain's CPU ms per primitive (``n/a`` for runs that did not measure it)."""
    if "cpu_ms_median" not in r:
        return "n/a"
    lo, hi = r["cpu_ms_median_ci95"]
    return f"{r['cpu_ms_median']:.2f} [{lo:.2f}, {hi:.2f}]"


def _cpu_speedup(b: dict[str, Any], r: dict[str, Any]) -> str:
    """The baseline's and this run's CPU medians and their ratio with its interval (``n/a`` without both)."""
    if "cpu_ms_median" not in b or "cpu_ms_median" not in r:
        return "n/a | n/a"
    blo, bhi = b["cpu_ms_median_ci95"]
    lo, hi = r["cpu_ms_median_ci95"]
    ratio = b["cpu_ms_median"] / r["cpu_ms_median"]
    return f"{b['cpu_ms_median']:.2f} / {r['cpu_ms_median']:.2f} | {ratio:.2f} [{blo / hi:.2f}, {bhi / lo:.2f}]"


def write_report(
    out: Path,
    results: list[dict[str, Any]],
    meta: dict[str, Any],
    baseline: dict[str, Any] | list[tuple[str, dict[str, Any]]] | None = None,
) -> None:
    """``speed.json`` (with every primitive's time) and ``SPEED.md`` (beside each baseline run, if given:
    one run, or ``(path, run)`` pairs)."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "speed.json").write_text(json.dumps({"meta": meta, "terrains": results}, indent=1) + "\n")
    m = meta["machine"]
    lines = [
        "# Bounding primitive simulation speed",
        "",
        f"Generated by `{meta['command']}`.",
        "",
        f"Machine: {m['cpu']}, {m['cores']} cores (load average {m['load_average']} at the end, shared), "
        f"Python {m['python']}, numpy {m['numpy']}, Pinocchio {m['pinocchio']}; code at commit {m['commit']}; "
        f"PYTHONHASHSEED {m.get('hash_seed', 'not recorded')}.",
        "",
        f"Primitives: the seeded random walk of `bounding_primitive_speed.py` (seed {meta['seed']}, "
        f"{meta['warmup']} untimed warm-up primitives; "
        f"{'hop-and-settle' if meta.get('settle') else 'chaining'} bounds), each timed alone: elapsed "
        "(`time.perf_counter`) and CPU time of the thread (`time.thread_time`)"
        f"{'' if meta.get('repeats', 1) == 1 else ', the fastest of ' + str(meta['repeats']) + ' runs of each'}. "
        "Median with its distribution-free 95 % interval (order statistics).",
        "",
        "| terrain | primitives | total [s] (process CPU) | steps / primitive | control steps / primitive |"
        " ms / primitive: median [95 % interval] | mean | p90 |"
        " CPU ms / primitive: median [95 % interval] | reference workload [ms] | outcomes |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        lo, hi = r["ms_median_ci95"]
        outcomes = ", ".join(f"{k} {v}" for k, v in r["outcomes"].items())
        steps = "n/a" if r["steps_per_primitive"] is None else f"{r['steps_per_primitive']:.1f}"
        controls = r.get("control_steps_per_primitive")
        steps += " | n/a" if controls is None else f" | {controls:.1f} (every {r.get('control_every', 1)})"
        lines.append(
            f"| {r['terrain']} | {r['primitives']} | {r['total_s']:.2f} ({r['cpu_s']:.2f} CPU) | {steps} | "
            f"{r['ms_median']:.2f} [{lo:.2f}, {hi:.2f}] | {r['ms_mean']:.2f} | {r['ms_p90']:.2f} | "
            f"{_cpu_median(r)} | {r['reference_ms']:.1f} | {outcomes} |"
        )
    if isinstance(baseline, dict):
        baseline = [(str(meta.get("baseline", "")), baseline)]
    lines += _against_section(results)
    for path, run in baseline or []:
        lines += _baseline_section(results, path, run)
        lines += _outcome_section(results, path, run)
    lines.append("")
    (out / "SPEED.md").write_text("\n".join(lines))


def _baseline_section(results: list[dict[str, Any]], path: str, baseline: dict[str, Any]) -> list[str]:
    """The lines of ``SPEED.md`` that put the baseline run ``baseline`` (read from ``path``) beside this run."""
    lines: list[str] = []
    bm = baseline["meta"]["machine"]
    base = {r["terrain"]: r for r in baseline["terrains"]}
    lines += [
        "",
        f"## Beside the baseline run `{path}`",
        "",
        f"Baseline: `{baseline['meta']['command']}` with the package at commit {bm['commit']} "
        f"(load average {bm['load_average']} at its end); a separate run on the same machine, "
        "same seed and so the same primitives. The speed-up is the ratio of medians, the baseline's over "
        "this run's; its interval combines the two medians' 95 % intervals (the lowest and highest ratio "
        "they allow). The machine is shared: the load-corrected speed-up divides each median by the "
        "reference workload timed beside it (`reference_ms`), so a busier machine during one of the runs "
        "cancels out. The CPU speed-up is the ratio of the CPU-time medians (the time other processes "
        f"had the core not counted). PYTHONHASHSEED of the baseline: {bm.get('hash_seed', 'not recorded')}.",
        "",
        "| terrain | baseline ms median [95 %] | this run ms median [95 %] | speed-up [interval] |"
        " reference workload [ms] baseline / this run | load-corrected speed-up [interval] |"
        " baseline / this run CPU ms median | CPU speed-up [interval] | same outcomes | same results |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        b = base.get(r["terrain"])
        if b is None:
            continue
        blo, bhi = b["ms_median_ci95"]
        lo, hi = r["ms_median_ci95"]
        k = r["reference_ms"] / b["reference_ms"] if "reference_ms" in b else math.nan
        lines.append(
            f"| {r['terrain']} | {b['ms_median']:.2f} [{blo:.2f}, {bhi:.2f}] | {r['ms_median']:.2f} "
            f"[{lo:.2f}, {hi:.2f}] | {b['ms_median'] / r['ms_median']:.2f} [{blo / hi:.2f}, {bhi / lo:.2f}] | "
            f"{b.get('reference_ms', math.nan):.1f} / {r['reference_ms']:.1f} | "
            f"{k * b['ms_median'] / r['ms_median']:.2f} [{k * blo / hi:.2f}, {k * bhi / lo:.2f}] | "
            f"{_cpu_speedup(b, r)} | "
            f"{'yes' if b['outcomes'] == r['outcomes'] else 'no'} | {_same_results(b, r)} |"
        )
    return lines


#: outcomes rarer than this (both runs together) are pooled into one category for the chi-square test
RARE_OUTCOME = 5


def outcome_test(base: list[str], this: list[str]) -> tuple[float, int, float]:
    """Chi-square test of homogeneity of two runs' outcome counts: ``(statistic, dof, p)``.

    The 2 x K table of counts (one row per run, one column per outcome; outcomes seen fewer than
    ``RARE_OUTCOME`` times in the two runs together pooled into one column, so that no expected
    count is tiny) is tested with Pearson's statistic ``sum (O - E)^2 / E`` against chi-square with
    ``K - 1`` degrees of freedom (``scipy.stats.chi2_contingency``, no continuity correction). One
    outcome only: ``(0, 0, 1)``.
    """
    from scipy.stats import chi2_contingency

    cb, cr = Counter(base), Counter(this)
    total = cb + cr
    common = sorted(k for k, n in total.items() if n >= RARE_OUTCOME)
    rare = [k for k in total if k not in common]
    rows = [[c[k] for k in common] + ([sum(c[k] for k in rare)] if rare else []) for c in (cb, cr)]
    if len(rows[0]) < 2:
        return 0.0, 0, 1.0
    res = chi2_contingency(np.array(rows), correction=False)
    return float(res.statistic), int(res.dof), float(res.pvalue)


def distribution_test(base: list[float], this: list[float]) -> tuple[float, float, float]:
    """Two-sample Kolmogorov-Smirnov test of two samples: ``(median of base, median of this, p)``
    (``scipy.stats.ks_2samp``, exact or asymptotic as it chooses; NaN without both samples)."""
    from scipy.stats import ks_2samp

    if not base or not this:
        return math.nan, math.nan, math.nan
    return float(np.median(base)), float(np.median(this)), float(ks_2samp(base, this).pvalue)


def _outcome_section(results: list[dict[str, Any]], path: str, baseline: dict[str, Any]) -> list[str]:
    """The lines of ``SPEED.md`` that compare the primitives' outcomes with the baseline run's, statistically."""
    base = {r["terrain"]: r for r in baseline["terrains"]}
    pairs = [(r, base[r["terrain"]]) for r in results if r["terrain"] in base and "statuses" in base[r["terrain"]]]
    if not pairs:
        return []
    lines = [
        "",
        f"### Outcomes beside `{path}`",
        "",
        "Each run's own walk (the same seed; once a primitive ends otherwise, the walks part, so these are two "
        "samples of the walk's primitives, not the same primitives): the outcome counts (chi-square test of "
        f"homogeneity, outcomes seen fewer than {RARE_OUTCOME} times in both runs together pooled), and the "
        "valid primitives' durations and end velocities (body x', z' and pitch'), medians baseline / this run "
        "with the two-sample Kolmogorov-Smirnov p-value. Pooled: every terrain's primitives together. A p-value "
        "is the chance of so large a difference between two samples of one distribution: small ones (below "
        "0.05: 1 in 20 of the rows when nothing changed) say the statistics changed.",
        "",
        "| terrain | outcomes baseline | outcomes this run | chi-square (dof), p | duration [s] (valid), p |"
        " end x' [m/s], p | end z' [m/s], p | end pitch' [rad/s], p |",
        "|---|---|---|---|---|---|---|---|",
    ]
    pooled: dict[str, list[Any]] = {k: [] for k in ("bs", "rs", "bd", "rd", "bv", "rv")}
    for r, b in [*pairs, (None, None)]:
        if r is None:
            if len(pairs) < 2:
                break
            name = "pooled"
            bs, rs, bd, rd, bv, rv = (pooled[k] for k in ("bs", "rs", "bd", "rd", "bv", "rv"))
        else:
            assert b is not None
            name = r["terrain"]
            bs, rs = b["statuses"], r["statuses"]
            bd = [d for d, st in zip(b["durations"], bs, strict=True) if st == "ok"]
            rd = [d for d, st in zip(r["durations"], rs, strict=True) if st == "ok"]
            bv, rv = b["end_velocities"], r["end_velocities"]
            for key, val in zip(("bs", "rs", "bd", "rd", "bv", "rv"), (bs, rs, bd, rd, bv, rv), strict=True):
                pooled[key] += val
        stat, dof, p = outcome_test(bs, rs)
        cells = []
        for bx, rx in ((bd, rd), *(([w[i] for w in bv], [w[i] for w in rv]) for i in range(3))):
            mb, mr, pk = distribution_test(bx, rx)
            cells.append(f"{mb:.3f} / {mr:.3f}, {pk:.2f}")
        counts = [", ".join(f"{k} {v}" for k, v in Counter(x).most_common()) for x in (bs, rs)]
        lines.append(f"| {name} | {counts[0]} | {counts[1]} | {stat:.2f} ({dof}), {p:.2f} | {' | '.join(cells)} |")
    return lines


def _same_results(b: dict[str, Any], r: dict[str, Any]) -> str:
    """Whether two runs' primitives ended the same, bit for bit (status, end state, duration of each;
    ``n/a`` for a run that did not record them)."""
    if "results_sha256" not in b or "results_sha256" not in r:
        return "n/a"
    return "yes" if b["results_sha256"] == r["results_sha256"] else "no"


def git(*args: str) -> str:
    """``git -C <this checkout> args``' output."""
    return subprocess.run(["git", "-C", str(HERE.parent), *args], check=True, capture_output=True, text=True).stdout


def _checkout(against: str, tmp: Path) -> Path:
    """The folder of ``--against``: the checkout it names, or a temporary worktree at ``tmp`` of the revision."""
    if (Path(against) / "ompl_taskspace" / "__init__.py").is_file():
        return Path(against).resolve()
    git("worktree", "add", "--detach", str(tmp), against)
    return tmp


def _run_terrains(args: Any, terrains: list[str], against: Against | None, results: list[dict[str, Any]]) -> None:
    """Time every terrain of the run (printing each) into ``results``."""
    for terrain in terrains:
        r = time_terrain(
            terrain, args.primitives, args.seed, args.warmup, args.settle, args.repeats, args.control_every, against
        )
        results.append(r)
        _print_terrain(r)


def _print_terrain(r: dict[str, Any]) -> None:
    lo, hi = r["ms_median_ci95"]
    clo, chi = r["cpu_ms_median_ci95"]
    line = (
        f"{r['terrain']}: {r['primitives']} primitives, {r['ms_median']:.2f} ms median [{lo:.2f}, {hi:.2f}], "
        f"CPU {r['cpu_ms_median']:.2f} ms median [{clo:.2f}, {chi:.2f}]"
    )
    if "against" in r:
        a = r["against"]
        same = "same" if a["results_sha256"] == r["results_sha256"] else "other"
        line += f"; side by side {a['commit']}: CPU {a['cpu_ms_median']:.2f} ms median, {same} results"
    print(line)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--primitives", type=int, default=300, help="timed primitives per terrain")
    parser.add_argument("--warmup", type=int, default=10, help="untimed primitives first")
    parser.add_argument("--seed", type=int, default=1000, help="seed of the random walk")
    parser.add_argument("--terrains", default=",".join(TERRAINS), help="comma-separated terrains")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output directory")
    parser.add_argument(
        "--baseline", type=Path, action="append", help="speed.json of an earlier run to put beside (repeatable)"
    )
    parser.add_argument("--settle", action="store_true", help="the hop-and-settle primitive (default: chaining)")
    parser.add_argument("--repeats", type=int, default=1, help="runs of each primitive, the fastest kept")
    parser.add_argument(
        "--control-every",
        type=int,
        default=None,
        help="integration steps per control step of the primitives (default: the problem's default)",
    )
    parser.add_argument(
        "--against",
        default=None,
        help="another version, a git revision of this checkout or a checkout's folder: its package times the "
        "same primitives in turn, side by side",
    )
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker()
        return 0
    if args.against is not None and not (Path(args.against) / "ompl_taskspace" / "__init__.py").is_file():
        try:
            git("rev-parse", "--verify", "--quiet", f"{args.against}^{{commit}}")
        except (OSError, subprocess.CalledProcessError):
            print(
                f"error: --against {args.against}: neither a checkout of this project nor a git revision of it",
                file=sys.stderr,
            )
            return 2
    baselines: list[tuple[str, dict[str, Any]]] = []
    for path in args.baseline or []:
        try:
            run = json.loads(path.read_text())
            run["meta"]["machine"]["commit"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            print(f"error: --baseline {path}: not a speed.json of this script ({exc})", file=sys.stderr)
            return 2
        baselines.append((str(path), run))
    terrains = [t.strip() for t in args.terrains.split(",") if t.strip()]
    unknown = [t for t in terrains if t not in TERRAINS]
    if unknown or args.primitives < 1 or args.warmup < 0 or args.repeats < 1 or (args.control_every or 1) < 1:
        print(
            f"error: unknown terrain {unknown} (choices: {', '.join(TERRAINS)})"
            if unknown
            else "error: --primitives, --repeats and --control-every must be >= 1 and --warmup >= 0",
            file=sys.stderr,
        )
        return 2
    results: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="bounding_primitive_speed_") as tmp:
        against = (
            None if args.against is None else Against(_checkout(args.against, Path(tmp) / "against"), args.against)
        )
        try:
            _run_terrains(args, terrains, against, results)
        finally:
            if against is not None:
                against.close()
                if against.tree.parent == Path(tmp):  # a revision's temporary worktree
                    git("worktree", "remove", "--force", str(against.tree))
                    git("worktree", "prune")
    cmd = "python benchmarks/bounding_primitive_speed.py " + " ".join(argv if argv is not None else sys.argv[1:])
    meta = {
        "command": cmd.strip(),
        "seed": args.seed,
        "warmup": args.warmup,
        "settle": args.settle,
        "repeats": args.repeats,
        "machine": machine(),
    }
    if baselines:
        meta["baseline"] = [path for path, _ in baselines]
    if args.against is not None:
        meta["against"] = str(args.against)
    write_report(args.out, results, meta, baselines)
    print(f"wrote {args.out / 'SPEED.md'} and {args.out / 'speed.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
