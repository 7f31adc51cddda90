"""Learning curves and their summary over seeds: moving averages, means and 95% intervals.

A point of a curve at exploit problem k is the mean over the ``window`` exploit
problems ending at k (Wilson's convention: 50), so "steps at problem 50" is the
mean over exploit problems 1-50 of one run; seeds are then summarised by their
mean and a Student-t 95% interval.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from ics_lab.errors import ConfigError, FileFormatError

WINDOW = 50
MILESTONES = (50, 100, 200, 500, 1000, 5000)

GroupBy = str | tuple[str, ...]  # a results column, or several (see groups)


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
    from scipy import stats  # imported when an interval is asked for: it takes a second

    half = float(stats.t.ppf(0.5 + level / 2, samples.size - 1) * samples.std(ddof=1) / np.sqrt(samples.size))
    return mean, mean - half, mean + half


def groups(table: pa.Table, group_by: GroupBy = "robot") -> list[str]:
    """Per row, the group it is summarised in: "" in a table of one robot; else its robot,
    or its role or team where the task summarises by those (``Task.group_by``). A tuple of
    columns groups by those that vary in the table, joined: soccer's ("team", "role") gives
    "striker" when one side learns and "blue striker", "yellow striker" when both do."""
    columns = [c for c in ((group_by,) if isinstance(group_by, str) else group_by) if c in table.column_names]
    if not columns:
        columns = ["robot"] if "robot" in table.column_names else []
    varying = [values for values in (table[c].to_pylist() for c in columns) if len(set(values)) > 1]
    if not varying:
        return [""] * table.num_rows
    return [" ".join(str(v) for v in row) for row in zip(*varying)]


def label(teacher: str, group: str) -> str:
    """How a summary line is named: the teacher, and the group beside it in a table of several."""
    return f"{teacher} {group}" if group else teacher


COUNTS = ("exploit", "every", "steps")
# Milestones of the learning-steps counting (count="steps"), as far as the shortest run reaches.
STEP_MILESTONES = (500, 1000, 2000, 5000, 10000, 20000, 50000, 100000, 200000)


def step_milestones_for(steps: int) -> list[int]:
    """The standard learning-step milestones a line of ``steps`` learning steps reaches."""
    return [k for k in STEP_MILESTONES if k <= steps] or [steps]


def series(table: pa.Table, group_by: GroupBy = "robot", count: str = "exploit") -> dict[tuple, dict[tuple, tuple]]:
    """The exploit rows as learning series: {(setting, group, teacher): {(run_id, group):
    (problems, rows)}}, each series in problem order. The robots of one group in one run
    make one series (``rows`` then holds several rows per problem, pooled by ``pooled``).
    ``count="every"`` (the paper's counting) takes every problem, explore and exploit, in
    the order they ran: problem k of the pairs is then 2k-1 (explore) and 2k (exploit)."""
    if count not in ("exploit", "every"):
        raise ConfigError(f"count {count!r}: use 'exploit' (exploit problems only) or 'every' (every problem)")
    settings = table["setting"].to_pylist() if "setting" in table.column_names else [""] * table.num_rows
    teachers, run_ids, modes = (table[name].to_pylist() for name in ("teacher", "run_id", "mode"))
    problems = table["problem"].to_numpy()
    if count == "every":
        problems = 2 * problems - (np.array(modes) == "explore")
    out: dict[tuple, dict[tuple, list]] = {}
    for i, (setting, group, teacher, run_id, mode) in enumerate(zip(settings, groups(table, group_by), teachers,
                                                                   run_ids, modes)):
        if mode == "exploit" or count == "every":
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


# Metrics computed from a run's columns: the steps of the problems that ended at their goal
# (NaN for a problem cut at the step limit, which the moving average skips), so that stuck
# problems are counted apart from the others (their share is 1 - goal).
DERIVED_METRICS = ("steps_to_goal",)


def metric_values(table: pa.Table, metric: str) -> np.ndarray:
    """A metric per row of the table, as floats: a column, or one of DERIVED_METRICS."""
    if metric == "steps_to_goal":
        steps = table["steps"].to_numpy(zero_copy_only=False).astype(float)
        return np.where(table["goal"].to_numpy(zero_copy_only=False).astype(bool), steps, np.nan)
    return table[metric].to_numpy(zero_copy_only=False).astype(float)


def run_curves(table: pa.Table, metric: str, window: int = WINDOW, group_by: GroupBy = "robot",
               count: str = "exploit") -> dict[tuple[str, str, str], dict[str, np.ndarray]]:
    """Per (setting, group, teacher), runs x exploit problems arrays: ``curves`` (the
    metric's moving average over ``window``), ``teachings`` and ``taught_steps`` (used so
    far in the run by the group's robots; NaN in a table without them) and
    ``learning_steps`` (the steps of the explore problems so far, taught ones included: the
    learner's experience; NaN in a table without steps). The group is ""
    in a table of one robot, else the robot (or its role or team, as the task's
    ``group_by`` says): each robot of a run is a row, or the robots of one role in a run
    pooled into one.

    ``count="every"`` counts every problem, explore and exploit (the paper's counting; see
    ``series``) instead of the exploit problems alone. ``count="steps"`` counts the learning
    steps, the steps of the explore problems (taught steps included), where the learner
    spends its time learning: point k of a curve is the moving average at the last exploit
    problem run before the k-th learning step (NaN before the first), so that learners are
    compared at equal experience rather than at equal numbers of problems; a line then ends
    where its shortest run does.

    Every run of one line must have the same number of exploit problems: a point of a
    curve summarises all its runs, never the ones that happen to be long enough. Runs of
    different lengths are an error that names them.
    """
    if count not in COUNTS:
        raise ConfigError(f"count {count!r}: use 'exploit' (exploit problems only), 'every' (every problem) or "
                          "'steps' (learning steps)")
    values = metric_values(table, metric)
    nan = np.full(table.num_rows, np.nan)
    effort = {name: table[name].to_numpy(zero_copy_only=False).astype(float) if name in table.column_names else nan
              for name in ("teachings", "taught_steps")}
    effort["learning_steps"] = learning_steps(table) if "steps" in table.column_names else nan
    out = {}
    learning = table["steps"].to_numpy(zero_copy_only=False).astype(float) if count == "steps" else None
    for key, runs in series(table, group_by, "every" if count == "steps" else count).items():
        lengths = {run: len(np.unique(problems)) for run, (problems, _) in runs.items()}
        if len(set(lengths.values())) > 1:
            (short, n_short), (long, n_long) = min(lengths.items(), key=lambda i: i[1]), \
                max(lengths.items(), key=lambda i: i[1])
            setting, group, teacher = key
            raise FileFormatError(f"the runs of {label(teacher, group)}{' at ' + setting if setting else ''} differ in "
                                  f"length: {short[0]} has {n_short} exploit problems, {long[0]} {n_long}; a summary "
                                  "compares runs of one length: summarise them apart, or run them to one length")
        found = {name: np.array([pooled(column, problems, rows) for problems, rows in runs.values()])
                 for name, column in (("curves", values), *effort.items())}
        if count == "steps":
            explore_problems = np.unique(next(iter(runs.values()))[0]) % 2 == 1  # the same in every run
            steps = np.array([pooled(learning, problems, rows) for problems, rows in runs.values()])
            out[key] = _by_learning_steps(found, steps, explore_problems, window)
            continue
        found["curves"] = np.array([moving_average(line, window) for line in found["curves"]])
        out[key] = found
    return out


def learning_steps(table: pa.Table) -> np.ndarray:
    """Per row, the learning steps its robot has taken in its run up to its problem: the steps
    of the explore problems up to it (its own, if it is one; an exploit problem counts the
    explore problem before it)."""
    n = table.num_rows
    if n == 0:
        return np.zeros(0)
    steps = table["steps"].to_numpy(zero_copy_only=False).astype(float)
    explore = np.array(table["mode"].to_pylist()) == "explore"
    problems = table["problem"].to_numpy(zero_copy_only=False)
    robot = table["robot"].to_pylist() if "robot" in table.column_names else [""] * n
    _, unit = np.unique(np.array([f"{r}\0{b}" for r, b in zip(table["run_id"].to_pylist(), robot)]),
                        return_inverse=True)
    order = np.lexsort((~explore, problems, unit))  # each run and robot in the order its problems ran
    counted = np.where(explore, steps, 0.0)[order]
    total = np.cumsum(counted)
    starts = np.r_[0, np.flatnonzero(np.diff(unit[order])) + 1]  # the first row of each run and robot
    total -= np.repeat(total[starts] - counted[starts], np.diff(np.r_[starts, n]))
    out = np.empty(n)
    out[order] = total
    return out


def _by_learning_steps(found: dict[str, np.ndarray], steps: np.ndarray, explore: np.ndarray,
                       window: int) -> dict[str, np.ndarray]:
    """``found``'s runs x problems arrays (every problem, explore and exploit, in order) as runs x
    learning steps: at step k, the values of the last exploit problem run before the k-th
    learning step, the curve being the moving average over exploit problems. The arrays start
    where every run has run an exploit problem (NaN before: a point summarises all runs) and
    end at the shortest run's learning steps."""
    exploit = ~explore
    # the learning steps taken before each exploit problem: every explore step before it
    before = np.cumsum(np.where(explore, steps, 0.0), axis=1)[:, exploit]
    first, last = int(before[:, 0].max()), int(before[:, -1].min())
    k = np.arange(1, last + 1)
    curves = [moving_average(line[exploit], window) for line in found["curves"]]
    out: dict[str, list] = {name: [] for name in found}
    for run, ahead in enumerate(before):
        index = np.searchsorted(ahead, k, side="right") - 1  # the last exploit problem done by step k
        done = k >= first
        index = np.maximum(index, 0)
        for name, lines in (("curves", curves), *((n, found[n][:, exploit]) for n in found if n != "curves")):
            out[name].append(np.where(done, lines[run][index], np.nan))
    return {name: np.array(lines) for name, lines in out.items()}


def curves(table: pa.Table, metric: str, window: int = WINDOW, group_by: GroupBy = "robot") -> dict[str, np.ndarray]:
    """``run_curves``' curves by their summary line's name (the teacher, and the group
    beside it in a table of several robots), for a table of one setting."""
    return {label(teacher, group): found["curves"]
            for (_, group, teacher), found in run_curves(table, metric, window, group_by).items()}


def summarize(table: pa.Table, metrics: tuple[str, ...] | list[str] = ("steps", "system_error"),
              milestones: tuple[int, ...] | list[int] = MILESTONES, window: int = WINDOW, group_by: GroupBy = "robot",
              interval: str = "t", count: str = "exploit") -> list[dict]:
    """One row per (setting, group, teacher, metric, milestone k): the runs, their mean of the
    curve at k with a 95% interval over runs (``interval``: "t", Student-t; or "bootstrap",
    percentile bootstrap), and the teaching effort used up to k (means over runs). One run
    has no interval (NaN)."""
    if interval not in ("t", "bootstrap"):
        raise ConfigError(f"interval {interval!r}: use 't' or 'bootstrap'")
    from ics_lab.analysis.stats import bootstrap_interval

    rows = []
    for metric in metrics:
        for (setting, group, teacher), found in run_curves(table, metric, window, group_by, count).items():
            line = found["curves"]
            for k in milestones:
                if k > line.shape[1]:
                    continue
                samples = line[:, k - 1]
                mean, low, high = bootstrap_interval(samples) if interval == "bootstrap" else mean_interval(samples)
                if line.shape[0] < 2:
                    low = high = float("nan")
                rows.append({"setting": setting, "group": group, "teacher": teacher, "metric": metric, "problem": k,
                             "runs": line.shape[0], "mean": mean, "ci_low": low, "ci_high": high,
                             "teachings": float(found["teachings"][:, k - 1].mean()),
                             "taught_steps": float(found["taught_steps"][:, k - 1].mean()),
                             "learning_steps": float(found["learning_steps"][:, k - 1].mean())})
    return rows


def changes(table: pa.Table, metric: str, first: int, last: int, window: int = WINDOW, group_by: GroupBy = "robot",
            count: str = "exploit") -> list[dict]:
    """Per (setting, group, teacher): how the metric moved within each run from milestone
    ``first`` to milestone ``last`` (the curve at ``last`` minus the curve at ``first``, run by
    run), its mean over the runs with a 95% percentile-bootstrap interval, and the means at
    both milestones: whether what a learner had at ``first`` it kept at ``last``."""
    from ics_lab.analysis.stats import bootstrap_interval

    rows = []
    for (setting, group, teacher), found in run_curves(table, metric, window, group_by, count).items():
        line = found["curves"]
        if last > line.shape[1]:
            continue
        change = line[:, last - 1] - line[:, first - 1]
        mean, low, high = bootstrap_interval(change)
        rows.append({"setting": setting, "group": group, "teacher": teacher, "metric": metric, "runs": line.shape[0],
                     "first": first, "last": last, "at_first": float(line[:, first - 1].mean()),
                     "at_last": float(line[:, last - 1].mean()), "change": mean, "change_low": low,
                     "change_high": high})
    return rows


def final_means(table: pa.Table, metric: str = "steps", last: int = 1000,
                group_by: GroupBy = "robot") -> dict[str, np.ndarray]:
    """Per teacher (and group, as ``summarize`` groups), each run's mean of the metric over
    its last ``last`` exploit problems."""
    out = {}
    for teacher, curve in curves(table, metric, window=1, group_by=group_by).items():
        out[teacher] = curve[:, -min(last, curve.shape[1]):].mean(axis=1)
    return out


def final_figures(table: pa.Table, last: int = 1000, metric: str = "steps",
                  group_by: GroupBy = "robot") -> list[dict]:
    """Per teacher (and group): the mean, min and max over runs of each run's mean of the metric
    over its last ``last`` exploit problems (or all it has, ``problems``), and the runs."""
    length = {teacher: curve.shape[1] for teacher, curve in curves(table, metric, window=1, group_by=group_by).items()}
    return [{"teacher": teacher, "metric": metric, "problems": min(last, length[teacher]), "mean": float(means.mean()),
             "min": float(means.min()), "max": float(means.max()), "runs": len(means)}
            for teacher, means in final_means(table, metric=metric, last=last, group_by=group_by).items()]
