"""Comparing teachers: a sweep's tidy table, its summary, pairwise tests and plots.

- ``results``: every run's rows (the run schema) plus ``setting`` (the grid point,
  "" without a grid) and the option columns (``teaching.budget``, ``xcs.N``, ...).
- ``summary``: per setting, teacher, metric and milestone k: the runs' mean of the
  metric over the 50 exploit problems up to k, with a 95% percentile-bootstrap
  interval, and the teaching effort the runs used up to k (teachings and taught steps, means)
  and the learning steps they had taken (explore steps, taught ones included: experience).
- ``tests``: per setting and milestone, every pair of teachers compared on the main
  metric by a two-sided Mann-Whitney U test, with the common-language effect size
  P(a > b), the rank-biserial correlation, and Holm-adjusted p-values; and the
  difference (a - b) and the ratio (a / b) of the two means, each with its 95%
  bootstrap interval (the ratio only for a metric that is never negative).
- ``curves.png`` (learning curves with 95% t-interval bands) and ``effort.png`` (the
  main metric against the teaching effort, one point per run).
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from pathlib import Path

from typing import TextIO

import pyarrow as pa

from ics_lab.errors import ConfigError, UnknownNameError, did_you_mean
from ics_lab.sweeps.grid import option_values
from ics_lab.analysis.plots import plot_curves, plot_effort
from ics_lab.store.results import read_table, to_arrow, write_table
from ics_lab.analysis.stats import ALPHA, difference_interval, holm, mann_whitney, ratio_interval
from ics_lab.analysis.summary import COUNTS, GroupBy, changes, milestones_for, run_curves, step_milestones_for, summarize
from ics_lab.sweeps.sweep import Sweep, SweepResult, execute_sweep
from ics_lab.plugins import load_task

# What --metric may name besides the task's summary metrics, and whether lower is better: goal,
# the share of problems that ended at their goal (not cut at the step limit), and steps_to_goal,
# the steps of those problems alone (summary.DERIVED_METRICS).
_EXTRA_METRICS = {"goal": False, "steps": True, "reward": False, "steps_to_goal": True}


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


def pairwise_tests(table: pa.Table, metric: str, milestones: list[int] | tuple[int, ...], lower_is_better: bool,
                   group_by: GroupBy = "robot", count: str = "exploit") -> list[dict]:
    """Every pair of teachers, per setting and group (robot or role) and milestone: a family of
    tests, Holm-adjusted, and the difference and the ratio of their means, each with its
    bootstrap interval (the ratio NaN where a value is negative, or b's is 0); robots are
    never tested against each other."""
    found = run_curves(table, metric, group_by=group_by, count=count)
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
                difference, low, high = difference_interval(ca[:, k - 1], cb[:, k - 1])
                ratio, ratio_low, ratio_high = ratio_interval(ca[:, k - 1], cb[:, k - 1])
                family.append({"setting": setting, "group": group, "metric": metric, "problem": k, "teacher_a": a,
                               "teacher_b": b, **test, "difference": difference, "diff_low": low, "diff_high": high,
                               "ratio": ratio, "ratio_low": ratio_low, "ratio_high": ratio_high})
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
                   "taught_steps", "learning_steps")
TEST_COLUMNS = ("setting", "group", "metric", "problem", "teacher_a", "teacher_b", "n_a", "n_b", "median_a", "median_b",
                "U", "p", "prob_a_greater", "rank_biserial", "p_holm", "better", "difference", "diff_low", "diff_high",
                "ratio", "ratio_low", "ratio_high")


def _rows_table(rows: list[dict], names: tuple[str, ...]) -> pa.Table:
    """The rows as a table with these columns (also when there is no row: one teacher, no pair)."""
    if not rows:
        types = {"setting": pa.string(), "group": pa.string(), "teacher": pa.string(), "metric": pa.string(),
                 "teacher_a": pa.string(),
                 "teacher_b": pa.string(), "better": pa.string(), "problem": pa.int64(), "runs": pa.int64(),
                 "n_a": pa.int64(), "n_b": pa.int64()}
        return to_arrow({name: pa.array([], types.get(name, pa.float64())) for name in names})
    return to_arrow({name: [r[name] for r in rows] for name in names})


@dataclass(frozen=True)
class Comparison:
    """What ``compare`` found: the summary and test rows (as summary.csv and tests.csv hold them),
    the metric tested and which way is better, how problems were counted, and the sweep's result
    (runs kept, computed, redone)."""

    summary: list[dict]
    tests: list[dict]
    metric: str
    lower_is_better: bool
    count: str
    sweep: SweepResult
    changes: list[dict] = dataclasses.field(default_factory=list)  # --change: the metric's move within runs


def _step_milestones(table: pa.Table, metric: str, milestones: list[int] | None, group_by: GroupBy) -> list[int]:
    """The learning-step milestones of ``--count steps``: those asked for, or the standard ones,
    as far as every line reaches (a line ends where its shortest run does); one asked for
    beyond that is an error (the runs are kept: the same command with other milestones only
    summarises them)."""
    reach = min(found["curves"].shape[1] for found in run_curves(table, metric, group_by=group_by,
                                                                  count="steps").values())
    if not milestones:
        return step_milestones_for(reach)
    bad = [k for k in milestones if k > reach]
    if bad:
        raise ConfigError(f"--milestones {bad[0]}: the shortest run took {reach} learning steps, so a milestone of "
                          f"--count steps is from 1 to {reach} (the runs are kept: run the same command with "
                          "smaller milestones, or more --problems)")
    return sorted(set(milestones))


def compare(sweep: Sweep, out: Path, *, milestones: list[int] | None = None, workers: int | None = None,
            backend: str = "local", address: str | None = None, force: bool = False, quiet: bool = False,
            stream: TextIO | None = None, metric: str | None = None, count: str = "exploit",
            change: tuple[int, int] | None = None) -> Comparison:
    """Run the sweep (resuming in ``out``), then write the table, summary, tests and plots; returns them
    (``ics_lab.cli.report.comparison_text`` makes the text ``ics-lab compare`` prints).
    The folder is held for this process all along (a second sweep on it is refused).

    ``metric`` is the one printed and tested (default: the task's main one; the summary holds
    every summary metric and it); ``count="every"`` counts every problem, explore and exploit
    (the paper's counting), in the summary, the tests and the milestones: milestone k is then
    the k-th problem, up to twice --problems; ``count="steps"`` counts learning steps (see
    ``run_curves``), milestones being known only once the runs are done. ``change=(K1, K2)``
    also finds, per teacher, how the metric moved within each run from K1 to K2 (``changes``)."""
    task_cls = load_task(sweep.base.task)
    if count not in COUNTS:
        raise ConfigError(f"--count {count!r}: use exploit (exploit problems only, the default), every (every "
                          "problem, explore and exploit: the paper's counting) or steps (learning steps)")
    if count == "steps":  # how far the runs reach is known once they have run
        bad = [k for k in milestones or [] if k < 1]
        if bad:
            raise ConfigError(f"--milestones {bad[0]}: a milestone is a number of learning steps >= 1")
    else:
        last = sweep.base.problems * (2 if count == "every" else 1)
        milestones = sorted(set(milestones or milestones_for(last)))
        bad = [k for k in milestones if not 1 <= k <= last]
        if bad:
            what = "an exploit problem" if count == "exploit" else "a problem (explore and exploit counted)"
            raise ConfigError(f"--milestones {bad[0]}: a milestone is {what} from 1 to {last}")
    if change is not None:
        if count == "steps":
            raise ConfigError("--change compares milestones of problems: use it with --count exploit or every")
        first_k, last_k = change
        top = sweep.base.problems * (2 if count == "every" else 1)
        if not 1 <= first_k < last_k <= top:
            raise ConfigError(f"--change {first_k},{last_k}: give two milestones K1 < K2, from 1 to {top}")
    out = Path(out)
    metrics = tuple(task_cls.summary_metrics)
    if metric is None:
        metric = metrics[0]
    elif metric not in metrics and metric not in _EXTRA_METRICS:
        raise UnknownNameError(f"--metric {metric!r}: {did_you_mean(metric, list(dict.fromkeys([*metrics, *_EXTRA_METRICS])))}")
    if metric not in metrics:
        metrics = (*metrics, metric)
    lower = metric in task_cls.lower_is_better or metric in _EXTRA_METRICS and _EXTRA_METRICS[metric]
    group_by = task_cls.group_by
    written: dict[str, list[dict]] = {}

    def write(result: SweepResult) -> None:  # while the sweep still holds the folder
        table = collect(out, sweep)
        ks = milestones
        if count == "steps":
            ks = _step_milestones(table, metric, milestones, group_by)
        written["summary"] = summarize(table, metrics, ks, group_by=group_by, interval="bootstrap", count=count)
        written["tests"] = pairwise_tests(table, metric, ks, lower, group_by, count)
        written["changes"] = changes(table, metric, *change, group_by=group_by, count=count) if change else []
        write_table(_rows_table(written["summary"], SUMMARY_COLUMNS), out / "summary")
        write_table(_rows_table(written["tests"], TEST_COLUMNS), out / "tests")
        plot_curves(table, metric, out / "curves.png", sweep.base.task, group_by=group_by, count=count)
        plot_effort(table, metric, ks, out / "effort.png", sweep.base.task, group_by, count)
        write_table(table, out / "results")  # last: the complete table of a complete sweep

    result = execute_sweep(sweep, out, workers=workers, backend=backend, address=address, force=force,
                           quiet=quiet, stream=stream, then=write)
    return Comparison(written["summary"], written["tests"], metric, lower, count, result, written["changes"])
