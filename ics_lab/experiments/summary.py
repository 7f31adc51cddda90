"""Learning curves and their summary over seeds: moving averages, means and 95% intervals.

A point of a curve at exploit problem k is the mean over the ``window`` exploit
problems ending at k (Wilson's convention: 50), so "steps at problem 50" is the
mean over exploit problems 1-50 of one run; seeds are then summarised by their
mean and a Student-t 95% interval.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from scipy import stats

WINDOW = 50
MILESTONES = (50, 100, 200, 500, 1000, 5000)


def milestones_for(problems: int) -> list[int]:
    """The standard milestones a run of ``problems`` reaches, or its last problem if none."""
    return [k for k in MILESTONES if k <= problems] or [problems]


def moving_average(values: np.ndarray, window: int = WINDOW) -> np.ndarray:
    """Trailing mean; point k averages values[max(0, k-window+1) .. k]. NaNs are skipped."""
    values = np.asarray(values, dtype=float)
    valid = ~np.isnan(values)
    csum = np.concatenate([[0.0], np.cumsum(np.where(valid, values, 0.0))])
    ccount = np.concatenate([[0], np.cumsum(valid)])
    idx = np.arange(1, len(values) + 1)
    lo = np.maximum(idx - window, 0)
    count = ccount[idx] - ccount[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return (csum[idx] - csum[lo]) / count


def mean_interval(samples: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and the Student-t interval of the mean; one sample gives a zero-width interval."""
    samples = np.asarray(samples, dtype=float)
    samples = samples[~np.isnan(samples)]
    if samples.size == 0:
        return float("nan"), float("nan"), float("nan")
    mean = float(samples.mean())
    if samples.size == 1:
        return mean, mean, mean
    half = float(stats.t.ppf(0.5 + level / 2, samples.size - 1) * samples.std(ddof=1) / np.sqrt(samples.size))
    return mean, mean - half, mean + half


def groups(table: pa.Table, group_by: str = "robot") -> list[str]:
    """Per row, the group it is summarised in: "" in a table of one robot; else its robot,
    or its role or team where the task summarises by those (``Task.group_by``)."""
    column = group_by if group_by in table.column_names else "robot"
    if column not in table.column_names:
        return [""] * table.num_rows
    values = table[column].to_pylist()
    return [""] * len(values) if len(set(values)) < 2 else values


def label(teacher: str, group: str) -> str:
    """How a summary line is named: the teacher, and the group beside it in a table of several."""
    return f"{teacher} {group}" if group else teacher


def series(table: pa.Table, group_by: str = "robot") -> dict[tuple, dict[tuple, tuple]]:
    """The exploit rows as learning series: {(setting, group, teacher): {(run_id, group):
    (problems, rows)}}, each series in problem order. The robots of one group in one run
    make one series (``rows`` then holds several rows per problem, pooled by ``pooled``)."""
    settings = table["setting"].to_pylist() if "setting" in table.column_names else [""] * table.num_rows
    teachers, run_ids, modes = (table[name].to_pylist() for name in ("teacher", "run_id", "mode"))
    problems = table["problem"].to_numpy()
    out: dict[tuple, dict[tuple, list]] = {}
    for i, (setting, group, teacher, run_id, mode) in enumerate(zip(settings, groups(table, group_by), teachers,
                                                                   run_ids, modes)):
        if mode == "exploit":
            out.setdefault((setting, group, teacher), {}).setdefault((run_id, group), []).append(i)
    return {key: {run: _ordered(problems, np.array(rows)) for run, rows in runs.items()} for key, runs in out.items()}


def _ordered(problems: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    order = np.argsort(problems[rows], kind="stable")
    return problems[rows][order], rows[order]


def pooled(values: np.ndarray, problems: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """A series' values per problem: the mean over its rows of each problem (one row each,
    unless robots of one group are pooled)."""
    unique, inverse = np.unique(problems, return_inverse=True)
    if len(unique) == len(rows):
        return values[rows]
    return np.bincount(inverse, weights=values[rows]) / np.bincount(inverse)


def curves(table: pa.Table, metric: str, window: int = WINDOW, group_by: str = "robot") -> dict[str, np.ndarray]:
    """Per teacher (and robot, in a table of several), a (runs x exploit problems) array of
    the metric's moving average."""
    values = table[metric].to_numpy(zero_copy_only=False).astype(float)
    out: dict[str, np.ndarray] = {}
    for (_, group, teacher), runs in series(table, group_by).items():
        lines = [moving_average(pooled(values, problems, rows), window) for problems, rows in runs.values()]
        length = min(len(line) for line in lines)
        out[label(teacher, group)] = np.array([line[:length] for line in lines])
    return out


def summarize(table: pa.Table, metrics=("steps", "system_error"), milestones=MILESTONES,
              window: int = WINDOW, group_by: str = "robot") -> list[dict]:
    """One row per (teacher, metric, milestone): runs, mean, 95% interval (per robot, or
    per ``group_by`` group, in a table of several robots)."""
    rows = []
    for metric in metrics:
        for teacher, curve in curves(table, metric, window, group_by).items():
            for k in milestones:
                if k > curve.shape[1]:
                    continue
                mean, lo, hi = mean_interval(curve[:, k - 1])
                rows.append({"teacher": teacher, "metric": metric, "problem": k, "runs": curve.shape[0],
                             "mean": mean, "ci_low": lo, "ci_high": hi})
    return rows


def final_means(table: pa.Table, metric: str = "steps", last: int = 1000) -> dict[str, np.ndarray]:
    """Per teacher, each run's mean of the metric over its last ``last`` exploit problems."""
    out = {}
    for teacher, curve in curves(table, metric, window=1).items():
        out[teacher] = curve[:, -min(last, curve.shape[1]):].mean(axis=1)
    return out


def format_final(table: pa.Table, last: int = 1000, metric: str = "steps") -> str:
    lines = []
    length = {teacher: curve.shape[1] for teacher, curve in curves(table, metric, window=1).items()}
    width = max([16] + [len(teacher) + 2 for teacher in length])
    for teacher, means in final_means(table, metric=metric, last=last).items():
        n = min(last, length[teacher])
        lines.append(f"  {teacher:<{width}}{metric} over the last {n} exploit problems, per run: mean {means.mean():.3f}, "
                     f"min {means.min():.3f}, max {means.max():.3f} ({len(means)} runs)")
    return "\n".join(lines) + "\n"


def format_summary(rows: list[dict]) -> str:
    """The summary as an aligned text table: one line per teacher and metric, milestones across."""
    milestones = sorted({r["problem"] for r in rows})
    width = max([16] + [len(r["teacher"]) + 2 for r in rows])
    lines = []
    for metric in dict.fromkeys(r["metric"] for r in rows):
        fmt = "{:.4f}" if metric == "system_error" else "{:.2f}"
        head = (f"{metric} (at k: the mean over exploit problems k-{WINDOW - 1}..k, 1..k for k < {WINDOW}; "
                "95% Student-t interval over runs)")
        lines.append(head)
        lines.append(f"  {'teacher':<{width}}{'runs':>5}" + "".join(f"{'k=' + str(k):>26}" for k in milestones))
        for teacher in dict.fromkeys(r["teacher"] for r in rows if r["metric"] == metric):
            cells = {r["problem"]: r for r in rows if r["metric"] == metric and r["teacher"] == teacher}
            runs = next(iter(cells.values()))["runs"]
            text = ""
            for k in milestones:
                r = cells.get(k)
                if r is None:
                    cell = ""
                elif r["runs"] < 2:  # one run: no interval
                    cell = fmt.format(r["mean"])
                else:
                    cell = f"{fmt.format(r['mean'])} [{fmt.format(r['ci_low'])}, {fmt.format(r['ci_high'])}]"
                text += f"{cell:>26}"
            lines.append(f"  {teacher:<{width}}{runs:>5}{text}")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"
