"""Comparing teachers: a sweep's tidy table, its summary, pairwise tests and plots.

- ``results``: every run's rows (the run schema) plus ``setting`` (the grid point,
  "" without a grid) and the option columns (``teaching.budget``, ``xcs.N``, ...).
- ``summary``: per setting, teacher, metric and milestone k: the runs' mean of the
  metric over the 50 exploit problems up to k, with a 95% percentile-bootstrap
  interval, and the teaching effort the runs used up to k (teachings and taught steps, means).
- ``tests``: per setting and milestone, every pair of teachers compared on the main
  metric by a two-sided Mann-Whitney U test, with the common-language effect size
  P(a > b), the rank-biserial correlation, and Holm-adjusted p-values.
- ``curves.png`` (learning curves with 95% t-interval bands) and ``effort.png`` (the
  main metric against the teaching effort, one point per run).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pyarrow as pa

from ics_lab.errors import ConfigError
from ics_lab.experiments.results import read_table, to_arrow, write_table
from ics_lab.experiments.stats import bootstrap_interval, holm, mann_whitney
from ics_lab.experiments.summary import WINDOW, label, mean_interval, milestones_for, moving_average, pooled, series
from ics_lab.experiments.sweep import Sweep, SweepResult, execute_sweep, option_values
from ics_lab.files import atomic_path
from ics_lab.plugins import load_task

ALPHA = 0.05


def collect(out: Path, sweep: Sweep) -> pa.Table:
    """Every run's rows, in the sweep's order, with the setting and option columns."""
    grid_names = list(sweep.grid)
    tables = []
    for job in sweep.jobs():
        table = read_table(Path(out) / "runs" / job.name / "results.parquet")
        n = table.num_rows
        table = table.append_column("setting", pa.array([job.setting] * n, pa.string()))
        for name, value in option_values(job.spec, grid_names).items():
            table = table.append_column(name, pa.array([value] * n))
        tables.append(table)
    table = pa.concat_tables(tables, promote_options="default")
    return table.replace_schema_metadata(to_arrow({"x": [0]}).schema.metadata)


def run_curves(table: pa.Table, metric: str, window: int = WINDOW, group_by: str = "robot") -> dict[tuple, dict]:
    """Per (setting, group, teacher), runs x exploit problems arrays: ``curves`` (the
    metric's moving average), ``teachings`` and ``taught_steps`` (used so far in the run,
    by the group's robots). The group is "" in a table of one robot, else the robot (or
    its role or team, as the task's ``group_by`` says): each robot of a run is a row, or
    the robots of one role in a run pooled into one."""
    values = table[metric].to_numpy(zero_copy_only=False).astype(float)
    teachings = table["teachings"].to_numpy().astype(float)
    taught = table["taught_steps"].to_numpy().astype(float)
    out = {}
    for key, runs in series(table, group_by).items():
        found = {name: [pooled(column, problems, rows) for problems, rows in runs.values()]
                 for name, column in (("curves", values), ("teachings", teachings), ("taught_steps", taught))}
        length = min(len(line) for line in found["curves"])
        out[key] = {"curves": np.array([moving_average(line, window)[:length] for line in found["curves"]]),
                    "teachings": np.array([line[:length] for line in found["teachings"]]),
                    "taught_steps": np.array([line[:length] for line in found["taught_steps"]])}
    return out


def summarize_sweep(table: pa.Table, metrics, milestones, group_by: str = "robot") -> list[dict]:
    rows = []
    for metric in metrics:
        for (setting, group, teacher), found in run_curves(table, metric, group_by=group_by).items():
            curves = found["curves"]
            for k in milestones:
                if k > curves.shape[1]:
                    continue
                mean, low, high = bootstrap_interval(curves[:, k - 1])
                rows.append({"setting": setting, "group": group, "teacher": teacher, "metric": metric, "problem": k,
                             "runs": curves.shape[0], "mean": mean, "ci_low": low, "ci_high": high,
                             # the effort spent up to problem k, mean over runs
                             "teachings": float(found["teachings"][:, k - 1].mean()),
                             "taught_steps": float(found["taught_steps"][:, k - 1].mean())})
    return rows


def pairwise_tests(table: pa.Table, metric: str, milestones, lower_is_better: bool, group_by: str = "robot"
                   ) -> list[dict]:
    """Every pair of teachers, per setting and group (robot or role) and milestone: a family of
    tests, Holm-adjusted; robots are never tested against each other."""
    found = run_curves(table, metric, group_by=group_by)
    rows = []
    for setting, group in dict.fromkeys((s, g) for s, g, _ in found):
        teachers = [t for s, g, t in found if (s, g) == (setting, group)]
        for k in milestones:
            family = []
            for a, b in itertools.combinations(teachers, 2):
                ca, cb = found[(setting, group, a)]["curves"], found[(setting, group, b)]["curves"]
                if k > min(ca.shape[1], cb.shape[1]):
                    continue
                test = mann_whitney(ca[:, k - 1], cb[:, k - 1])
                family.append({"setting": setting, "group": group, "metric": metric, "problem": k, "teacher_a": a,
                               "teacher_b": b, **test})
            for row, adjusted in zip(family, holm([r["p"] for r in family])):
                row["p_holm"] = float(adjusted)
                better = ""
                if adjusted < ALPHA and row["prob_a_greater"] != 0.5:  # the direction the test measured
                    a_better = (row["prob_a_greater"] < 0.5) == lower_is_better
                    better = row["teacher_a"] if a_better else row["teacher_b"]
                row["better"] = better
            rows += family
    return rows


SUMMARY_COLUMNS = ("setting", "group", "teacher", "metric", "problem", "runs", "mean", "ci_low", "ci_high", "teachings",
                   "taught_steps")
TEST_COLUMNS = ("setting", "group", "metric", "problem", "teacher_a", "teacher_b", "n_a", "n_b", "median_a", "median_b",
                "U", "p", "prob_a_greater", "rank_biserial", "p_holm", "better")


def _rows_table(rows: list[dict], names: tuple[str, ...]) -> pa.Table:
    """The rows as a table with these columns (also when there is no row: one teacher, no pair)."""
    if not rows:
        types = {"setting": pa.string(), "group": pa.string(), "teacher": pa.string(), "metric": pa.string(), "teacher_a": pa.string(),
                 "teacher_b": pa.string(), "better": pa.string(), "problem": pa.int64(), "runs": pa.int64(),
                 "n_a": pa.int64(), "n_b": pa.int64()}
        return to_arrow({name: pa.array([], types.get(name, pa.float64())) for name in names})
    return to_arrow({name: [r[name] for r in rows] for name in names})


def plot_sweep_curves(table: pa.Table, metric: str, path: Path, title: str, group_by: str = "robot") -> None:
    plt = _pyplot()
    found = run_curves(table, metric, group_by=group_by)
    settings = list(dict.fromkeys(s for s, _, _ in found))
    fig, axes = _panels(plt, len(settings))
    for ax, setting in zip(axes, settings):
        for (s, group, teacher), lines in found.items():
            if s != setting:
                continue
            curves = lines["curves"]
            x = np.arange(1, curves.shape[1] + 1)
            bands = np.array([mean_interval(curves[:, i]) for i in range(curves.shape[1])])
            ax.plot(x, bands[:, 0], label=f"{label(teacher, group)} ({curves.shape[0]} runs)")
            ax.fill_between(x, bands[:, 1], bands[:, 2], alpha=0.25)
        ax.set_xlabel("exploit problem")
        ax.set_ylabel(metric)
        ax.grid(linestyle=":", linewidth=0.6)
        ax.set_title(setting or "all runs", fontsize=9)
        ax.legend(fontsize=8)
    fig.suptitle(f"{title}: {metric}\n(moving average over {WINDOW} exploit problems; bands: 95% t-interval "
                 "over runs)", fontsize=10)
    _save(plt, fig, path)


def plot_effort(table: pa.Table, metric: str, milestones, path: Path, title: str, group_by: str = "robot") -> None:
    """Per setting, a panel at the first and at the last milestone: the metric against taught steps."""
    plt = _pyplot()
    found = run_curves(table, metric, group_by=group_by)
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
        ax.set_xlabel(f"taught steps used up to problem {k}")
        ax.set_ylabel(f"{metric} at exploit problem {k}")
        ax.grid(linestyle=":", linewidth=0.6)
        ax.set_title(f"{setting + ', ' if setting else ''}k={k}", fontsize=9)
        ax.legend(fontsize=8)
    fig.suptitle(f"{title}: performance against teaching effort\n(one point per run; diamonds: the teacher's "
                 "mean with its 95% bootstrap interval)", fontsize=10)
    _save(plt, fig, path)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _panels(plt, n: int, cols: int = 3):
    cols = min(n, cols)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(max(7.0, 5.2 * cols), 0.6 + 4.0 * rows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    return fig, list(axes.ravel()[:n])


def _save(plt, fig, path: Path) -> None:
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def format_comparison(summary: list[dict], tests: list[dict], metric: str, lower_is_better: bool) -> str:
    lines = []
    rows = [r for r in summary if r["metric"] == metric]
    milestones = sorted({r["problem"] for r in rows})
    goal = "lower is better" if lower_is_better else "higher is better"
    for setting in dict.fromkeys(r["setting"] for r in rows):
        lines.append(f"{setting or 'all runs'}: {metric} ({goal}; at k: the mean over exploit problems "
                     f"k-{WINDOW - 1}..k, 1..k for k < {WINDOW}; 95% bootstrap interval over runs; teaching "
                     f"effort: the mean used up to k={max(milestones)})")
        width = max([22] + [len(label(r["teacher"], r["group"])) + 2 for r in rows])
        lines.append(f"  {'teacher':<{width}}{'runs':>5}" + "".join(f"{'k=' + str(k):>24}" for k in milestones)
                     + f"{'teachings':>11}{'taught steps':>14}")
        for group, teacher in dict.fromkeys((r["group"], r["teacher"]) for r in rows if r["setting"] == setting):
            cells = {r["problem"]: r for r in rows
                     if (r["setting"], r["group"], r["teacher"]) == (setting, group, teacher)}
            last = cells[max(cells)]
            text = "".join(f"{_cell(cells.get(k)):>24}" for k in milestones)
            lines.append(f"  {label(teacher, group):<{width}}{last['runs']:>5}{text}{last['teachings']:>11.1f}"
                         f"{last['taught_steps']:>14.1f}")
        pairs = [t for t in tests if t["setting"] == setting]
        if pairs:
            several = any(t["group"] for t in pairs)
            lines.append("  Mann-Whitney U tests (two-sided; p Holm-adjusted over the pairs"
                         f"{' of one robot' if several else ''}; A = P(a > b); * p < {ALPHA}):")

            def name(t: dict) -> str:
                return f"{t['group'] + ': ' if t['group'] else ''}{t['teacher_a']} vs {t['teacher_b']}"

            names = list(dict.fromkeys(name(t) for t in pairs))
            width = max(24, max(len(n) for n in names) + 2)
            lines.append(f"  {'':<{width}}" + "".join(f"{'k=' + str(k):>20}" for k in milestones))
            for pair in names:
                cells = {t["problem"]: t for t in pairs if name(t) == pair}
                text = "".join(f"{_test_cell(cells.get(k)):>20}" for k in milestones)
                lines.append(f"  {pair:<{width}}{text}")
            verdicts = {}
            for t in pairs:
                if t["better"]:
                    other = t["teacher_b"] if t["better"] == t["teacher_a"] else t["teacher_a"]
                    verdicts.setdefault((t["group"], t["better"], other), []).append(str(t["problem"]))
            for (group, better, other), ks in verdicts.items():
                lines.append(f"  {group + ': ' if group else ''}{better} is better than {other} at k={', '.join(ks)}")
            if not verdicts:
                lines.append("  no significant difference between teachers")
        lines.append("")
    return "\n".join(lines)


def _test_cell(row) -> str:
    if row is None or row["p_holm"] != row["p_holm"]:
        return ""
    return f"p={row['p_holm']:.2g}{'*' if row['p_holm'] < ALPHA else ' '} A={row['prob_a_greater']:.2f}"


def _cell(row) -> str:
    if row is None:
        return ""
    if row["ci_low"] != row["ci_low"]:  # one run: no interval
        return f"{row['mean']:.3f}"
    return f"{row['mean']:.3f} [{row['ci_low']:.3f}, {row['ci_high']:.3f}]"


def compare(sweep: Sweep, out: Path, *, milestones=None, workers=None, backend: str = "local",
            address: str | None = None, force: bool = False, quiet: bool = False, stream=None) -> str:
    """Run the sweep (resuming in ``out``), then write the table, summary, tests and plots; returns the text."""
    task_cls = load_task(sweep.base.task)
    milestones = sorted(set(milestones or milestones_for(sweep.base.problems)))
    bad = [k for k in milestones if not 1 <= k <= sweep.base.problems]
    if bad:
        raise ConfigError(f"--milestones {bad[0]}: a milestone is an exploit problem from 1 to --problems "
                          f"({sweep.base.problems})")
    result: SweepResult = execute_sweep(sweep, out, workers=workers, backend=backend, address=address,
                                        force=force, quiet=quiet, stream=stream)
    out = Path(out)
    table = collect(out, sweep)
    metric = task_cls.summary_metrics[0]
    lower = metric in task_cls.lower_is_better
    group_by = task_cls.group_by
    summary = summarize_sweep(table, task_cls.summary_metrics, milestones, group_by)
    tests = pairwise_tests(table, metric, milestones, lower, group_by)
    write_table(_rows_table(summary, SUMMARY_COLUMNS), out / "summary")
    write_table(_rows_table(tests, TEST_COLUMNS), out / "tests")
    plot_sweep_curves(table, metric, out / "curves.png", sweep.base.task, group_by)
    plot_effort(table, metric, milestones, out / "effort.png", sweep.base.task, group_by)
    write_table(table, out / "results")  # last: the complete table of a complete sweep
    text = format_comparison(summary, tests, metric, lower)
    return text + (f"{len(result.jobs)} runs ({result.kept} kept from before, {result.computed} computed now in "
                   f"{result.seconds:.1f} s)\n")
