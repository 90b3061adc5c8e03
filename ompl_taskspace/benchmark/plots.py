"""PNG plots of a benchmark (matplotlib, the optional extra ``bench``).

Per experiment: box plots of the time and of the tree size (graph states) of every planner,
and bars of the success rate (exact solutions, with Wilson's 95 % interval). For a sweep over a
numeric parameter: success rate (with the same intervals), median time and median tree size against the swept value, one line per planner (and per
value of any other swept parameter), on logarithmic axes (the swept value's axis is linear when
it has values <= 0). Times of unsolved runs are included (they used the time limit).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ompl_taskspace.benchmark.results import ExperimentResult


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _plain_ticks(axis: Any, values: Sequence[float] | None = None) -> None:
    """Tick labels as plain numbers (``20``, ``0.05``) instead of ``2 x 10^1`` on log axes."""
    from matplotlib.ticker import FuncFormatter, NullFormatter

    plain = FuncFormatter(lambda v, _pos: f"{v:g}")
    low, high = axis.get_view_interval()
    if values is not None:
        axis.set_ticks(sorted(set(values)))
        axis.set_minor_formatter(NullFormatter())
    elif low > 0 and high / low < 10:  # less than a decade: label the minor ticks too
        axis.set_minor_formatter(plain)
    else:
        axis.set_minor_formatter(NullFormatter())
    axis.set_major_formatter(plain)


def available() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _box(
    plt: Any, title: str, ylabel: str, labels: list[str], data: list[Sequence[float]], path: Path, log: bool
) -> Path:
    fig, ax = plt.subplots(figsize=(max(4.0, 1.2 * len(labels) + 2), 3.6))
    shown = [list(d) if len(d) else [float("nan")] for d in data]
    ax.boxplot(shown, showfliers=True)
    ax.set_xticks(range(1, len(labels) + 1), labels, rotation=20 if len(labels) > 4 else 0)
    if log and all(v > 0 for d in data for v in d) and any(len(d) for d in data):
        ax.set_yscale("log")
        _plain_ticks(ax.yaxis)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def experiment_plots(name: str, result: ExperimentResult, folder: Path, time_limit: float) -> list[Path]:
    """Time and tree-size box plots and success bars of one experiment."""
    plt = _pyplot()
    folder.mkdir(parents=True, exist_ok=True)
    e = result.experiment
    suffix = f"_{e.slug}" if e.slug else ""
    title = e.title(name)
    labels = list(result.stats)
    stats = list(result.stats.values())
    out = [
        _box(
            plt,
            f"{title}: time per run",
            "time [s]",
            labels,
            [s.times for s in stats],
            folder / f"time{suffix}.png",
            True,
        ),
        _box(
            plt,
            f"{title}: tree size",
            "graph states",
            labels,
            [s.nodes for s in stats],
            folder / f"nodes{suffix}.png",
            True,
        ),
    ]
    fig, ax = plt.subplots(figsize=(max(4.0, 1.2 * len(labels) + 2), 3.6))
    rates = [100.0 * s.success_rate for s in stats]
    # Wilson's 95 % interval of each rate as the error bar
    low = [r - 100.0 * s.success_interval[0] for r, s in zip(rates, stats, strict=True)]
    high = [100.0 * s.success_interval[1] - r for r, s in zip(rates, stats, strict=True)]
    bars = ax.bar(labels, rates, color="tab:green", yerr=[low, high], capsize=4, ecolor="0.3")
    for b, s in zip(bars, stats, strict=True):
        ax.text(b.get_x() + b.get_width() / 2, b.get_height() + 1, f"{s.solved}/{s.runs}", ha="center", fontsize=8)
    ax.set_ylim(0, 110)
    ax.set_ylabel(f"exact solutions within {time_limit:g} s [%]")
    ax.set_title(f"{title}: success rate (bars: Wilson 95 % interval)", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    path = folder / f"success{suffix}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    out.append(path)
    return out


def sweep_plots(name: str, results: Sequence[ExperimentResult], swept: Sequence[str], folder: Path) -> list[Path]:
    """Success, median time and median tree size against each numeric swept parameter."""
    plt = _pyplot()
    folder.mkdir(parents=True, exist_ok=True)
    out: list[Path] = []
    for param in swept:
        xs = [r.values.get(param) for r in results]
        if not all(isinstance(x, int | float) and not isinstance(x, bool) for x in xs):
            continue
        others = [p for p in swept if p != param]
        series: dict[str, list[tuple[float, ExperimentResult, str]]] = {}
        for r in results:
            rest = ", ".join(f"{p}={r.values[p]}" for p in others)
            for label in r.stats:
                key = f"{label} ({rest})" if rest else label
                series.setdefault(key, []).append((float(r.values[param]), r, label))
        logx = all(float(x) > 0 for x in xs)  # type: ignore[arg-type]
        for what, ylabel, fn, logy in (
            ("success", "exact solutions [%]", lambda s: 100.0 * s.success_rate, False),
            ("time", "median time [s]", lambda s: s.time_median, True),
            ("nodes", "median tree size [graph states]", lambda s: s.nodes_median, True),
        ):
            fig, ax = plt.subplots(figsize=(6.0, 4.0))
            ys_all = []
            for key, pts in series.items():
                pts.sort(key=lambda p: p[0])
                px = [p[0] for p in pts]
                py = [fn(r.stats[label]) for _, r, label in pts]
                py = [float("nan") if v is None else v for v in py]
                ys_all += [v for v in py if v == v]
                if what == "success":  # Wilson's 95 % interval of each rate
                    iv = [r.stats[label].success_interval for _, r, label in pts]
                    err = [[y - 100.0 * lo for y, (lo, _) in zip(py, iv, strict=True)]]
                    err.append([100.0 * hi - y for y, (_, hi) in zip(py, iv, strict=True)])
                    ax.errorbar(px, py, yerr=err, marker="o", capsize=3, label=key)
                else:
                    ax.plot(px, py, marker="o", label=key)
            if logx:
                ax.set_xscale("log")
                _plain_ticks(ax.xaxis, [float(x) for x in xs])  # type: ignore[arg-type]
            if logy and ys_all and all(v > 0 for v in ys_all):
                ax.set_yscale("log")
                _plain_ticks(ax.yaxis)
            if what == "success":
                ax.set_ylim(-5, 105)
            ax.set_xlabel(param)
            ax.set_ylabel(ylabel)
            ax.set_title(
                f"{name}: {ylabel} vs {param}" + (" (Wilson 95 % intervals)" if what == "success" else ""),
                fontsize=10,
            )
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=8)
            fig.tight_layout()
            path = folder / f"sweep_{what}_{param}.png"
            fig.savefig(path, dpi=110)
            plt.close(fig)
            out.append(path)
    return out
