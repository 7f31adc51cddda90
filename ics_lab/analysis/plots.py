"""PNG plots of a results table (matplotlib, no display needed): learning curves with bands
over runs, and performance against teaching effort."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from ics_lab.analysis.stats import bootstrap_interval
from ics_lab.analysis.summary import WINDOW, GroupBy, label, mean_interval, run_curves
from ics_lab.files import atomic_path


def plot_curves(table: pa.Table, metric: str, path: Path, title: str, *, ylabel: str | None = None,
                group_by: GroupBy = "robot", optimum: float | None = None, early: int | None = None,
                count: str = "exploit") -> None:
    """The metric's learning curves, a panel per setting (and, with ``early``, a panel of the
    first ``early`` problems beside each): mean over runs with a 95% Student-t band, and the
    ``optimum`` as a dashed line. ``count="every"`` counts every problem (see ``run_curves``)."""
    plt = _pyplot()
    found = run_curves(table, metric, group_by=group_by, count=count)
    problem = {"exploit": "exploit problem", "every": "problem (explore and exploit)",
               "steps": "learning step"}[count]
    settings = list(dict.fromkeys(s for s, _, _ in found))
    limits = [early, None] if early else [None]
    panels = [(setting, limit) for setting in settings for limit in limits]
    fig, axes = _panels(plt, len(panels), cols=max(len(limits), min(3, len(panels))))
    for ax, (setting, limit) in zip(axes, panels):
        for (s, group, teacher), lines in found.items():
            if s != setting:
                continue
            curves = lines["curves"]
            n = curves.shape[1] if limit is None else min(limit, curves.shape[1])
            x = np.arange(1, n + 1)
            bands = np.array([mean_interval(curves[:, i]) for i in range(n)])
            ax.plot(x, bands[:, 0], label=f"{label(teacher, group)} ({curves.shape[0]} runs)")
            ax.fill_between(x, bands[:, 1], bands[:, 2], alpha=0.25)
        if optimum is not None:
            ax.axhline(optimum, color="k", linestyle="--", linewidth=0.8, label=f"optimum {optimum}")
        ax.set_xlabel(problem)
        ax.set_ylabel(ylabel or metric)
        ax.grid(linestyle=":", linewidth=0.6)
        part = f"first {limit} problems" if limit else ("all problems" if early else "")
        ax.set_title(", ".join(t for t in (setting or ("" if early else "all runs"), part) if t), fontsize=9)
        ax.legend(fontsize=8)
    over = f"{WINDOW} exploit problems" if count == "steps" else f"{WINDOW} {problem}s"
    fig.suptitle(f"{title}: {ylabel or metric}\n(moving average over {over}; bands: 95% "
                 "t-interval over runs)", fontsize=10)
    _save(plt, fig, path)


def plot_effort(table: pa.Table, metric: str, milestones: list[int], path: Path, title: str,
                group_by: GroupBy = "robot", count: str = "exploit") -> None:
    """Per setting, a panel at the first and at the last milestone: the metric against taught steps."""
    plt = _pyplot()
    found = run_curves(table, metric, group_by=group_by, count=count)
    problem = {"exploit": "exploit problem", "every": "problem", "steps": "learning step"}[count]
    settings = list(dict.fromkeys(s for s, _, _ in found))
    ks = list(dict.fromkeys((min(milestones), max(milestones))))
    panels = [(setting, k) for setting in settings for k in ks]
    fig, axes = _panels(plt, len(panels), cols=len(ks))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    units = list(dict.fromkeys((g, t) for _, g, t in found))
    for ax, (setting, k) in zip(axes, panels):
        for (s, group, teacher), lines in found.items():
            if s != setting or k > lines["curves"].shape[1]:
                continue
            colour = colours[units.index((group, teacher)) % len(colours)]
            y = lines["curves"][:, k - 1]
            x = lines["taught_steps"][:, k - 1]
            ax.scatter(x, y, color=colour, alpha=0.5, s=18)
            mean, low, high = bootstrap_interval(y)
            ax.errorbar([x.mean()], [mean], yerr=[[mean - low], [high - mean]] if low == low else None,
                        color=colour, marker="D", capsize=4, label=label(teacher, group))
        ax.set_xlabel(f"taught steps used up to {problem} {k}")
        ax.set_ylabel(f"{metric} at {problem} {k}")
        ax.grid(linestyle=":", linewidth=0.6)
        ax.set_title(f"{setting + ', ' if setting else ''}k={k}", fontsize=9)
        ax.legend(fontsize=8)
    fig.suptitle(f"{title}: performance against teaching effort\n(one point per run; diamonds: the teacher's "
                 "mean with its 95% bootstrap interval)", fontsize=10)
    _save(plt, fig, path)


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _panels(plt: Any, n: int, cols: int = 3) -> tuple[Any, list]:
    cols = min(n, cols)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(max(7.0, 5.2 * cols), 0.6 + 4.0 * rows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    return fig, list(axes.ravel()[:n])


def _save(plt: Any, fig: Any, path: Path) -> None:
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
