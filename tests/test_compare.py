"""Comparing teachers: sweeps (parallel, resumable, any backend), their statistics and their errors."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from ics_lab.errors import ConfigError, IcsLabError, UnknownNameError
from ics_lab.cli.report import compare_text
from ics_lab.sweeps.compare import compare
from ics_lab.runs.run import RunSpec
from ics_lab.analysis.stats import bootstrap_interval, holm, mann_whitney
from ics_lab.sweeps.grid import parse_grid
from ics_lab.sweeps.sweep import Sweep

from commands import command  # tests/commands.py

ROOT = Path(__file__).resolve().parents[1]
SMALL = Sweep(RunSpec("woods2", problems=30), ("none", "oracle"), 2)


def _cli(*args, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ics_lab.cli", *args], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, **kwargs)


def _same_table(a_path: Path, b_path: Path) -> bool:
    """Equal schemas and values, NaN equal to NaN (pyarrow's equals says NaN != NaN)."""
    a, b = pq.read_table(a_path), pq.read_table(b_path)
    if a.schema != b.schema or a.num_rows != b.num_rows:
        return False
    for name in a.column_names:
        x, y = a[name].to_numpy(zero_copy_only=False), b[name].to_numpy(zero_copy_only=False)
        if x.dtype.kind == "f":
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif x.tolist() != y.tolist():
            return False
    return True


def _snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    return {str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


# -- statistics against hand-computed cases ------------------------------------------


def test_mann_whitney_by_hand():
    separated = mann_whitney([1, 2, 3], [4, 5, 6])
    assert separated["U"] == 0 and separated["prob_a_greater"] == 0 and separated["rank_biserial"] == -1
    assert separated["p"] == pytest.approx(2 / 20)  # exact: 2 of the C(6,3) = 20 orderings are as extreme
    interleaved = mann_whitney([1, 3, 5], [2, 4, 6])
    # pairs with a > b: (3,2), (5,2), (5,4) -> U = 3; P(U <= 3) = (1+1+2+3)/20 under H0, two-sided 0.7
    assert interleaved["U"] == 3 and interleaved["prob_a_greater"] == pytest.approx(1 / 3)
    assert interleaved["rank_biserial"] == pytest.approx(-1 / 3) and interleaved["p"] == pytest.approx(0.7)
    assert interleaved["median_a"] == 3 and interleaved["median_b"] == 4
    same = mann_whitney([2, 2], [2, 2, 2])
    assert same["p"] == 1.0 and same["prob_a_greater"] == 0.5 and same["U"] == 3
    assert np.isnan(mann_whitney([], [1.0])["p"])


def test_holm_by_hand():
    # sorted: 0.01 * 3 = 0.03, 0.03 * 2 = 0.06, 0.04 * 1 = 0.04 -> kept monotone: 0.06
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])  # capped at 1
    adjusted = holm([0.02, float("nan")])
    assert adjusted[0] == pytest.approx(0.02) and np.isnan(adjusted[1])


def test_bootstrap_interval_by_hand():
    # Resampled means of [0, 10] are 0, 5 or 10 with probabilities 1/4, 1/2, 1/4: the 95% interval is [0, 10].
    assert bootstrap_interval([0.0, 10.0]) == pytest.approx((5.0, 0.0, 10.0))
    assert bootstrap_interval([3.0, 3.0, 3.0]) == (3.0, 3.0, 3.0)
    mean, low, high = bootstrap_interval([4.0])
    assert mean == 4.0 and np.isnan(low) and np.isnan(high)  # one run: no interval
    x = np.random.default_rng(1).normal(10, 2, 40)
    mean, low, high = bootstrap_interval(x)
    assert low < mean < high and high - low == pytest.approx(2 * 1.96 * 2 / np.sqrt(40), rel=0.3)
    assert bootstrap_interval(x) == (mean, low, high)  # deterministic


def _hand_table():
    """Teachers a and b, 5 runs each, 60 exploit problems: steps 1.0x for a and 2.0x for b
    (x: the run), ``x`` = the problem number, and b taught once per problem."""
    import pyarrow as pa

    rows = {name: [] for name in ("setting", "teacher", "run_id", "mode", "problem", "steps", "x", "teachings",
                                  "taught_steps")}
    for teacher, level in (("a", 1.0), ("b", 2.0)):
        for run in range(5):
            for problem in range(1, 61):
                for mode in ("explore", "exploit"):
                    values = ("", teacher, f"{teacher}{run}", mode, problem, level + run / 100, float(problem),
                              problem if teacher == "b" else 0, 3 * problem if teacher == "b" else 0)
                    for name, value in zip(rows, values):
                        rows[name].append(value)
    return pa.table(rows)


def test_summary_and_tests_of_a_hand_made_table():
    from ics_lab.cli.report import comparison_text as format_comparison
    from ics_lab.sweeps.compare import pairwise_tests
    from ics_lab.analysis.summary import summarize

    def bootstrap_summary(table, metrics, milestones):
        return summarize(table, metrics, milestones, interval="bootstrap")

    table = _hand_table()
    summary = {(r["teacher"], r["metric"], r["problem"]): r for r in bootstrap_summary(table, ("steps", "x"), (10, 60))}
    assert summary[("a", "x", 10)]["mean"] == pytest.approx(5.5)  # problems 1..10
    assert summary[("a", "x", 60)]["mean"] == pytest.approx(35.5)  # the window: problems 11..60
    assert summary[("a", "steps", 60)]["mean"] == pytest.approx(1.02) and summary[("a", "steps", 60)]["runs"] == 5
    assert summary[("b", "steps", 10)]["teachings"] == 10 and summary[("b", "steps", 60)]["taught_steps"] == 180
    assert summary[("a", "steps", 10)]["teachings"] == 0
    lower = pairwise_tests(table, "steps", (60,), lower_is_better=True)
    assert len(lower) == 1 and lower[0]["prob_a_greater"] == 0 and lower[0]["better"] == "a"
    assert lower[0]["p"] == pytest.approx(2 / 252) and lower[0]["p_holm"] == pytest.approx(2 / 252)
    assert pairwise_tests(table, "steps", (60,), lower_is_better=False)[0]["better"] == "b"
    text = format_comparison(bootstrap_summary(table, ("steps",), (10, 60)), lower, "steps", True)
    assert "a is better than b at k=60" in text and "lower is better" in text
    row = summary[("a", "steps", 60)]
    assert 1.0 < row["ci_low"] < 1.02 < row["ci_high"] < 1.04  # inside the range of 1.00..1.04
    assert f"{row['mean']:.3f} [{row['ci_low']:.3f}, {row['ci_high']:.3f}]" in text


def test_difference_interval_by_hand():
    from ics_lab.analysis.stats import difference_interval

    a, b = [1.00, 1.01, 1.02, 1.03, 1.04], [2.00, 2.01, 2.02, 2.03, 2.04]
    difference, low, high = difference_interval(a, b)
    assert difference == pytest.approx(-1.0)
    assert -1.04 <= low < difference < high <= -0.96  # a resampled mean stays within its sample's range
    assert difference_interval(a, b) == (difference, low, high)  # deterministic
    assert difference_interval([3.0, 3.0], [1.0, 1.0]) == (2.0, 2.0, 2.0)  # nothing varies
    nan = difference_interval([1.0], [2.0, 3.0])
    assert nan[0] == -1.5 and np.isnan(nan[1]) and np.isnan(nan[2])  # one run: no interval
    x = np.random.default_rng(2).normal(0, 1, 60)
    _, low, high = difference_interval(x[:30], x[30:])
    assert low < 0 < high  # two samples of one distribution


def test_the_tests_carry_the_difference_of_the_means_and_the_text_prints_it():
    from ics_lab.cli.report import comparison_text as format_comparison
    from ics_lab.sweeps.compare import pairwise_tests
    from ics_lab.analysis.summary import summarize

    table = _hand_table()
    (row,) = pairwise_tests(table, "steps", (60,), lower_is_better=True)
    assert row["difference"] == pytest.approx(-1.0) and row["diff_low"] < -1.0 < row["diff_high"]
    text = format_comparison(summarize(table, ("steps",), (60,), interval="bootstrap"), [row], "steps", True)
    assert "difference of the means, a - b" in text
    assert f"{row['difference']:+.3f} [{row['diff_low']:+.3f}, {row['diff_high']:+.3f}]" in text


def test_every_problem_counts_explore_and_exploit_in_the_order_they_ran():
    from ics_lab.analysis.summary import run_curves, summarize

    table = _hand_table()  # x = the problem number in both the explore and the exploit row
    exploit = run_curves(table, "x")[("", "", "a")]["curves"]
    every = run_curves(table, "x", count="every")[("", "", "a")]["curves"]
    assert exploit.shape == (5, 60) and every.shape == (5, 120)
    assert every[0, 1] == 1.0 and every[0, 9] == 3.0  # problems 1-10 of both modes: x = 1,1,2,2,..,5,5
    assert exploit[0, 9] == 5.5
    rows = summarize(table, ("x",), (100,), count="every")
    assert rows[0]["mean"] == pytest.approx(np.mean(np.repeat(np.arange(1, 61), 2)[50:100]))
    with pytest.raises(ConfigError, match="count 'all'"):
        run_curves(table, "x", count="all")


def _learning_steps_table():
    """Teachers a and b, 2 runs each, 20 problem pairs: a's explore problems take 2 steps (run 1:
    3), b's 6; exploit problem j takes j steps for a and 10 * j for b; a is taught in its
    explore problems (one teaching of one step each)."""
    import pyarrow as pa

    rows = {name: [] for name in ("setting", "teacher", "run_id", "mode", "problem", "steps", "teachings",
                                  "taught_steps")}
    for teacher, explore, scale in (("a", 2, 1), ("b", 6, 10)):
        for run in range(2):
            for problem in range(1, 21):
                taught = problem if teacher == "a" else 0
                for mode, steps in (("explore", explore + (run if teacher == "a" else 0)), ("exploit", scale * problem)):
                    for name, value in zip(rows, ("", teacher, f"{teacher}{run}", mode, problem, steps, taught,
                                                  taught)):
                        rows[name].append(value)
    return pa.table(rows)


def test_learning_steps_compare_learners_at_equal_experience():
    from ics_lab.cli.report import comparison_text as format_comparison
    from ics_lab.sweeps.compare import pairwise_tests
    from ics_lab.analysis.summary import moving_average, run_curves, summarize

    table = _learning_steps_table()
    found = run_curves(table, "steps", count="steps", window=5)
    a, b = found[("", "", "a")]["curves"], found[("", "", "b")]["curves"]
    # a's runs take 40 and 60 learning steps, b's 120: each line ends at its shortest run
    assert a.shape == (2, 40) and b.shape == (2, 120)
    # exploit problem j of a's run 0 is run once 2j learning steps are taken (run 1: 3j); a point
    # is there once every run has run its first exploit problem (step 3)
    assert np.isnan(a[:, :2]).all() and not np.isnan(a[:, 2:]).any()
    ma = moving_average(np.arange(1, 21, dtype=float), 5)
    assert a[0, 2] == ma[0] and a[0, 9] == ma[4] and a[0, 10] == ma[4] and a[0, 39] == ma[19]
    assert a[1, 8] == ma[2] and a[1, 39] == ma[12]  # 3 steps an explore problem: 13 done by step 39
    assert b[0, 59] == 10 * ma[9]
    # the teaching effort at step k is that of the last exploit problem run by then
    assert found[("", "", "a")]["teachings"][0, 9] == 5 and found[("", "", "a")]["taught_steps"][1, 8] == 3
    # the learning steps so far: 2 (run 1: 3) a problem pair, an explore row counting its own
    from ics_lab.analysis.summary import learning_steps

    per_row = learning_steps(table)
    assert per_row[:4].tolist() == [2.0, 2.0, 4.0, 4.0] and per_row[40:42].tolist() == [3.0, 3.0]
    exploit = run_curves(table, "steps")[("", "", "a")]["learning_steps"]
    assert exploit[:, 9].tolist() == [20.0, 30.0] and found[("", "", "b")]["learning_steps"][0, 59] == 60.0
    rows = summarize(table, ("steps",), (10, 40), count="steps", window=5)
    assert [r["learning_steps"] for r in rows if r["teacher"] == "a"] == [(10 + 9) / 2, (40 + 39) / 2]
    assert [r["mean"] for r in rows if r["teacher"] == "a"] == pytest.approx([(ma[4] + ma[2]) / 2,
                                                                               (ma[19] + ma[12]) / 2])
    tests = pairwise_tests(table, "steps", (10, 40), lower_is_better=True, count="steps")
    text = format_comparison(summarize(table, ("steps",), (10, 40), count="steps", interval="bootstrap"), tests,
                             "steps", True, count="steps")
    assert "the last 50 exploit problems run before learning step k" in text and "k=40" in text


def test_compare_counts_learning_steps_and_refuses_a_milestone_no_run_reaches(small_sweep):
    from ics_lab.store.results import read_table
    from ics_lab.analysis.summary import run_curves

    out, _ = small_sweep
    text = compare_text(compare(SMALL, out, workers=1, quiet=True, count="steps"))  # the runs are kept: no run again
    assert "0 computed now" in text and "learning step k" in text
    reach = min(f["curves"].shape[1] for f in run_curves(read_table(out / "results.parquet"), "steps",
                                                         count="steps").values())
    assert f"k={max([k for k in (500, 1000, 2000, 5000) if k <= reach] or [reach])}" in text
    with pytest.raises(ConfigError, match=f"--milestones {reach + 1}: the shortest run took {reach} learning steps"):
        compare(SMALL, out, workers=1, quiet=True, count="steps", milestones=[reach, reach + 1])
    kept = compare_text(compare(SMALL, out, workers=1, quiet=True, change=(10, 30)))
    assert "steps within each run, k=30 minus k=10 (lower is better" in kept
    compare(SMALL, out, workers=1, quiet=True)  # the tables as the other tests read them


def test_stuck_problems_are_counted_apart_by_steps_to_goal():
    import pyarrow as pa

    from ics_lab.analysis.summary import metric_values

    table = pa.table({"steps": [3, 50, 2, 50], "goal": [True, False, True, False]})
    values = metric_values(table, "steps_to_goal")
    assert values[[0, 2]].tolist() == [3.0, 2.0] and np.isnan(values[[1, 3]]).all()
    assert metric_values(table, "goal").tolist() == [1.0, 0.0, 1.0, 0.0]


def test_changes_within_runs_of_a_hand_made_table():
    # x is the problem number: within every run it moves from 5.5 (problems 1..10) to 35.5
    # (problems 11..60), +30 exactly; steps of run r of teacher b stay at 2 + r / 100: no change.
    from ics_lab.analysis.summary import changes
    from ics_lab.cli.report import changes_text

    rows = {(r["teacher"], r["metric"]): r for m in ("x", "steps") for r in changes(_hand_table(), m, 10, 60)}
    x = rows[("a", "x")]
    assert (x["at_first"], x["at_last"], x["runs"]) == (pytest.approx(5.5), pytest.approx(35.5), 5)
    assert x["change"] == x["change_low"] == x["change_high"] == pytest.approx(30.0)
    steps = rows[("b", "steps")]
    assert steps["change"] == pytest.approx(0.0) and steps["at_first"] == pytest.approx(2.02)
    text = changes_text([rows[("a", "x")], rows[("b", "x")]])
    assert text.startswith("x within each run, k=60 minus k=10 (higher is better")
    assert text.splitlines()[2].split() == ["a", "5", "5.500", "35.500", "+30.000", "[+30.000,", "+30.000]"]
    assert "lower is better" in changes_text([steps], lower_is_better=True)
    assert changes_text([]) == "" and changes(_hand_table(), "x", 10, 61) == []  # no run reaches k=61


def test_compare_prints_another_metric_and_the_papers_counting(small_sweep):
    out, _ = small_sweep
    goal = compare_text(compare(SMALL, out, workers=1, quiet=True, metric="goal"))  # the runs are kept: no run again
    assert goal.startswith("goal (higher is better") and "0 computed now" in goal
    every = compare_text(compare(SMALL, out, workers=1, quiet=True, count="every", milestones=[60]))
    assert "the mean over problems, explore and exploit," in every and "k=60" in every
    compare(SMALL, out, workers=1, quiet=True)  # the tables as the other tests read them


# -- sweeps ------------------------------------------------------------------------------


def test_grid_and_jobs():
    grid = parse_grid("woods2", ["xcs.N=400,800", "teaching.budget=10,-1"])
    assert grid == {"xcs.N": [400, 800], "teaching.budget": [10, None]}
    sweep = Sweep(RunSpec("woods2", problems=5), ("none", "noisy:0.2"), 2, grid=grid, record="first")
    jobs = sweep.jobs()
    assert len(jobs) == 2 * 2 * 2 * 2 and len({j.name for j in jobs}) == len(jobs)
    first = jobs[0]
    assert first.spec.xcs == {"N": 400} and first.spec.teachings == 10 and first.setting == "xcs.N=400 teaching.budget=10"
    assert [j.record for j in jobs[:4]] == [True, False, True, False]  # seed 0 of every teacher and setting
    assert len({j.spec.run_id for j in jobs}) == len(jobs)
    assert "noisy_0.2-xcs.N=800,teaching.budget=None-s1" in {j.name for j in jobs}


@pytest.mark.parametrize("pairs, needle", [
    (["xcs.N"], "is not NAME=V1,V2"),
    (["xcs.Q=1,2"], "unknown XCS parameter 'Q'"),
    (["task.arena=square"], "has no option 'arena'"),
    (["teaching.budget=ten"], "teaching.budget 'ten' is invalid"),
    (["budget=1,2"], "unknown option 'budget'"),
    (["xcs.N=400,400"], "repeats a value"),
    (["xcs.N="], "has no values"),
])
def test_grid_errors(pairs, needle):
    with pytest.raises(IcsLabError, match=needle):
        parse_grid("woods2", pairs)


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "one-worker"
    text = compare_text(compare(SMALL, out, workers=1, quiet=True))
    return out, text


def test_compare_writes_tables_and_plots(small_sweep):
    out, text = small_sweep
    for name in ("results.parquet", "results.csv", "summary.parquet", "summary.csv", "tests.parquet", "tests.csv",
                 "curves.png", "effort.png", "sweep.json"):
        assert (out / name).is_file(), name
    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 4 * 30 * 2 and set(table["teacher"].to_pylist()) == {"none", "oracle"}
    for column in ("run_id", "seed", "problem", "mode", "steps", "teachings", "taught_steps", "setting",
                   "teaching.budget", "teaching.steps", "teaching.trigger", "covering"):
        assert column in table.column_names, column
    summary = pq.read_table(out / "summary.parquet").to_pylist()
    oracle = [r for r in summary if r["teacher"] == "oracle" and r["metric"] == "steps"][0]
    assert oracle["runs"] == 2 and oracle["problem"] == 30 and oracle["teachings"] == 30  # every pair taught
    assert oracle["ci_low"] <= oracle["mean"] <= oracle["ci_high"]
    tests = pq.read_table(out / "tests.parquet").to_pylist()
    assert [(t["teacher_a"], t["teacher_b"]) for t in tests] == [("none", "oracle")]
    assert "Mann-Whitney U tests" in text and "none vs oracle" in text and "k=30" in text
    assert (out / "curves.png").read_bytes()[:4] == b"\x89PNG"


def test_same_results_with_one_or_two_workers(small_sweep, tmp_path):
    out, _ = small_sweep
    compare(SMALL, tmp_path / "two", workers=2, quiet=True)
    assert _same_table(tmp_path / "two" / "results.parquet", out / "results.parquet")
    assert (tmp_path / "two" / "summary.csv").read_text() == (out / "summary.csv").read_text()


@pytest.mark.slow  # a local Ray cluster starts
def test_same_results_with_the_ray_backend(small_sweep, tmp_path):
    import ray

    out, _ = small_sweep
    try:
        compare(SMALL, tmp_path / "ray", workers=2, backend="ray", quiet=True)
    finally:
        ray.shutdown()
    assert _same_table(tmp_path / "ray" / "results.parquet", out / "results.parquet")
    runs = sorted(p.name for p in (tmp_path / "ray" / "runs").iterdir())
    assert runs == sorted(p.name for p in (out / "runs").iterdir())
    assert (tmp_path / "ray" / "runs" / runs[0] / "population.npz").read_bytes() == \
        (out / "runs" / runs[0] / "population.npz").read_bytes()


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _running(pid: int) -> bool:
    """The process exists and has not ended (a zombie has: only its parent's wait is missing)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _kill_session(leader: int) -> None:
    """Every process of the session ``leader`` started (Ray's daemons keep the session of the
    ``ray start`` that launched them): ``ray stop`` would end every Ray on the machine, a
    parallel test's too."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == leader:  # the session id, after state, ppid and pgrp
                pids.append(int(entry.name))
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_running(pid) for pid in pids):
        time.sleep(0.1)


@pytest.mark.slow  # a Ray cluster of two nodes starts
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="finds the cluster's processes in /proc")
def test_a_sweep_on_a_ray_cluster_of_two_nodes(small_sweep, tmp_path):
    """`ray start --head` and `ray start --address` on this machine, each node with one CPU: the
    sweep at --ray-address gives the local backend's table, and every run.json names its node."""
    import tempfile

    ray = str(Path(sys.executable).with_name("ray"))
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="ray")  # short: Ray's socket paths must fit in 107 bytes
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "PYTHONPATH": str(ROOT)}
    head = [ray, "start", "--head", f"--port={port}", "--num-cpus=1", "--include-dashboard=false", f"--temp-dir={temp}"]
    second = [ray, "start", f"--address=127.0.0.1:{port}", "--num-cpus=1"]
    # both nodes in one new session, whose id is the shell's pid: their daemons keep it
    starter = subprocess.Popen(["sh", "-c", f"{shlex.join(head)} && {shlex.join(second)}"], env=env,
                               start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out = tmp_path / "cluster"
    try:
        log, _ = starter.communicate(timeout=180)
        assert starter.returncode == 0, log
        done = _cli("compare", "woods2", "--teachers", "none,oracle", "--seeds", "2", "--problems", "30",
                    "--backend", "ray", "--ray-address", f"127.0.0.1:{port}", "--out", str(out), "--quiet",
                    timeout=300)
        assert done.returncode == 0, done.stdout + done.stderr
    finally:
        _kill_session(starter.pid)
        shutil.rmtree(temp, ignore_errors=True)
    local, _ = small_sweep
    assert _same_table(out / "results.parquet", local / "results.parquet")
    nodes = {json.loads((run / "run.json").read_text())["computed_on"]["ray_node"] for run in (out / "runs").iterdir()}
    assert len(nodes) == 2  # two runs at once on two one-CPU nodes: each node ran some


@pytest.mark.slow  # three sweeps of six runs, one killed
def test_resume_after_sigkill_keeps_finished_runs_and_gives_the_same_table(tmp_path):
    args = ["compare", "woods2", "--teachers", "none,oracle", "--seeds", "3", "--problems", "300", "--workers", "1"]
    proc = subprocess.Popen([sys.executable, "-m", "ics_lab.cli", *args, "--out", str(tmp_path / "killed")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    runs = tmp_path / "killed" / "runs"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(runs.glob("*/run.json"))) < 2:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the process and any worker, at once
    proc.wait()
    finished = {p.parent.name: p.stat().st_mtime_ns for p in runs.glob("*/run.json")}
    assert 2 <= len(finished) < 6, "the kill should land mid-sweep"
    assert not (tmp_path / "killed" / "results.parquet").exists()
    resumed = command(*args, "--out", str(tmp_path / "killed"))
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(finished)} already finished" in resumed.stderr
    assert {p.parent.name: p.stat().st_mtime_ns for p in runs.glob("*/run.json") if p.parent.name in finished} \
        == finished  # kept, not redone
    whole = command(*args[:-1], "2", "--out", str(tmp_path / "whole"))  # uninterrupted, and on 2 workers
    assert whole.returncode == 0, whole.stderr
    assert _same_table(tmp_path / "killed" / "results.parquet", tmp_path / "whole" / "results.parquet")
    assert not list((tmp_path / "killed").rglob("*.tmp")), "no half-written file is left"
    assert not (tmp_path / "killed" / ".scratch").exists()


def _interruptible() -> None:
    """In the child before it runs: Ctrl-C's default action, which a shell's background job
    (or anything else that ignores SIGINT) would otherwise hand down as ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow  # a sweep on spawned workers, interrupted
def test_ctrl_c_stops_the_workers_and_keeps_the_finished_runs(tmp_path):
    args = ["compare", "woods2", "--teachers", "none,oracle", "--seeds", "4", "--problems", "300", "--workers", "2",
            "--out", str(tmp_path)]
    proc = subprocess.Popen([sys.executable, "-m", "ics_lab.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=_interruptible,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.time() + 120
    while time.time() < deadline and not list((tmp_path / "runs").glob("*/run.json")):
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal sends: to the process and its workers
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "the finished runs are kept" in stderr and "Traceback" not in stderr
    assert list((tmp_path / "runs").glob("*/run.json")) and not (tmp_path / "results.parquet").exists()


def _workers_of(pid: int) -> list[int]:
    """The pool's worker processes of ``pid`` (spawned children, not its resource tracker)."""
    workers = []
    for child in Path(f"/proc/{pid}/task/{pid}/children").read_text().split():
        try:
            if b"spawn_main" in Path(f"/proc/{child}/cmdline").read_bytes():
                workers.append(int(child))
        except OSError:  # it ended meanwhile
            pass
    return workers


@pytest.mark.slow  # a sweep on spawned workers, one killed, run again
def test_a_dead_worker_fails_its_runs_not_the_sweep(tmp_path):
    args = ["compare", "woods2", "--teachers", "none,oracle", "--seeds", "3", "--problems", "300", "--workers", "2",
            "--out", str(tmp_path)]
    proc = subprocess.Popen([sys.executable, "-m", "ics_lab.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.time() + 120
    while time.time() < deadline and not list((tmp_path / "runs").glob("*/run.json")):
        time.sleep(0.02)
    workers = _workers_of(proc.pid)
    assert workers, "the sweep should be running on worker processes"
    os.kill(workers[0], signal.SIGKILL)  # as the out-of-memory killer would
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 2 and "runs failed" in stderr and "worker process died" in stderr, stderr
    assert "Traceback" not in stderr
    kept = len(list((tmp_path / "runs").glob("*/run.json")))
    # one run died with its worker; a fresh worker computed every other run
    assert kept == 5 and len(list((tmp_path / "runs").glob("*/error.txt"))) == 1
    assert "SIGKILL" in next((tmp_path / "runs").glob("*/error.txt")).read_text()
    again = command(*args)
    assert again.returncode == 0 and f"{kept} already finished" in again.stderr, again.stderr


@pytest.mark.slow  # a sweep on spawned workers, killed
def test_workers_of_a_killed_sweep_end_quietly(tmp_path):
    """SIGTERM (a kill, not Ctrl-C) ends the sweep at once; each worker finishes its run, finds
    no one to hand it to, and ends without a traceback; the stderr pipe closes when the last
    worker has gone."""
    args = ["compare", "woods2", "--teachers", "none,oracle", "--seeds", "4", "--problems", "300", "--workers", "2",
            "--out", str(tmp_path)]
    proc = subprocess.Popen([sys.executable, "-m", "ics_lab.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.time() + 120
    while time.time() < deadline and not list((tmp_path / "runs").glob("*/run.json")):
        time.sleep(0.02)
    workers = _workers_of(proc.pid)
    assert workers, "the sweep should be running on worker processes"
    proc.terminate()
    _, stderr = proc.communicate(timeout=120)  # returns once every worker has closed the pipe
    assert proc.returncode == -signal.SIGTERM
    assert "Traceback" not in stderr and "BrokenPipeError" not in stderr, stderr
    assert not any(Path(f"/proc/{w}").exists() and b"spawn_main" in Path(f"/proc/{w}/cmdline").read_bytes()
                   for w in workers)


def test_a_failed_run_is_reported_and_redone(tmp_path, monkeypatch):
    import ics_lab.sweeps.backends as backends

    real = backends.run

    def flaky(spec, out, **kwargs):
        if spec.teacher == "oracle" and spec.seed == 1:
            raise RuntimeError("disk trouble")
        return real(spec, out, **kwargs)

    monkeypatch.setattr(backends, "run", flaky)
    with pytest.raises(IcsLabError, match=r"1 of 4 runs failed \(the first: oracle-s1: RuntimeError: disk trouble\)"):
        compare(SMALL, tmp_path, workers=1, quiet=True)
    assert "disk trouble" in (tmp_path / "runs" / "oracle-s1" / "error.txt").read_text()
    assert len(list(tmp_path.glob("runs/*/run.json"))) == 3 and not (tmp_path / "results.parquet").exists()
    monkeypatch.setattr(backends, "run", real)
    text = compare_text(compare(SMALL, tmp_path, workers=1, quiet=True))
    assert "3 kept from before, 1 computed now" in text and not (tmp_path / "runs" / "oracle-s1" / "error.txt").exists()


def test_progress_line_names_done_running_left(tmp_path):
    import io

    stream = io.StringIO()
    compare(SMALL, tmp_path, workers=1, stream=stream)
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("4 runs (2 teachers x 1 setting x 2 seeds x 30 problems), 0 already finished")
    assert "runs: 1/4 done, 0 running, 3 left" in lines[1] and "to go" in lines[1]
    assert lines[-1].startswith("runs: 4/4 done, 0 running, 0 left")


# -- bad input: a clear error, and nothing already there is touched ----------------------


@pytest.mark.parametrize("args, needle", [
    (["--teachers", "none,orakle"], "unknown teacher 'orakle'"),
    (["--teachers", "none,noisy:abc"], "noisy:abc"),
    (["--teachers", "noisy:0.2:x=1:base=oracle"], "noisy has no parameter 'x'; it takes rate, base, seed"),
    (["--teachers", "noisy:0.2:base=none:x=1"], "none has no parameter 'x'; it takes none"),  # base= takes the rest
    (["--teachers", ","], "--teachers is empty"),
    (["--teachers", "none,oracle,none"], "--teachers names none more than once"),
    (["--teachers", "none", "--seeds", "0"], "--seeds '0' is invalid"),
    (["--teachers", "none", "--grid", "xcs.N=x"], "--grid xcs.N=x: "),
    (["--teachers", "none", "--grid", "teaching.trigger=sometimes"], "--grid teaching.trigger 'sometimes'"),
    (["--teachers", "none", "--milestones", "0"], "--milestones 0"),
    (["--teachers", "none", "--milestones", "a"], "--milestones 'a'"),
    (["--teachers", "none", "--workers", "0"], "--workers 0"),
    (["--teachers", "none", "--ray-address", "auto"], "--ray-address needs --backend ray"),
    (["--teachers", "none", "--record", "--image-interval", "x"], "--image-interval: 'x' is invalid"),
    (["--teachers", "none", "--image-interval", "5"], "--image-interval 5 needs --record"),
    (["--teachers", "none", "--metric", "stepz"], "--metric 'stepz'"),
    (["--teachers", "none", "--count", "every", "--milestones", "11"], "--milestones 11: a milestone is a problem"),
    (["--teachers", "none", "--count", "all"], "--count: invalid choice"),
    (["--teachers", "none", "--count", "steps", "--milestones", "-5"], "--milestones -5: a milestone is a number"),
    (["--teachers", "none", "--change", "5"], "--change '5': give two milestones"),
    (["--teachers", "none", "--change", "4,2"], "--change 4,2: give two milestones K1 < K2, from 1 to 5"),
    (["--teachers", "none", "--change", "1,2", "--count", "steps"], "--change compares milestones of problems"),
])
def test_cli_bad_input(tmp_path, args, needle):
    proc = command("compare", "woods2", "--problems", "5", *args, "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and needle in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()  # refused before anything was written


def test_another_sweeps_folder_is_refused_untouched(small_sweep):
    out, _ = small_sweep
    before = _snapshot(out)
    proc = command("compare", "woods2", "--teachers", "none,noisy:0.2", "--seeds", "2", "--problems", "30",
                "--out", str(out))
    assert proc.returncode == 2 and "holds another sweep's results (teachers is" in proc.stderr
    assert _snapshot(out) == before


def test_a_runs_folder_is_refused_untouched(tmp_path):
    run = command("run", "woods2", "--problems", "3", "--quiet", "--out", str(tmp_path / "r"))
    assert run.returncode == 0, run.stderr
    before = _snapshot(tmp_path / "r")
    proc = command("compare", "woods2", "--teachers", "none", "--problems", "3", "--out", str(tmp_path / "r"))
    assert proc.returncode == 2 and "already holds results that are not this sweep's" in proc.stderr
    assert _snapshot(tmp_path / "r") == before


def test_ray_backend_missing_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    with pytest.raises(IcsLabError, match=r"--backend ray needs Ray: pip install 'ics-lab\[ray\]'"):
        compare(Sweep(RunSpec("woods2", problems=2), ("none",), 1), tmp_path, backend="ray", quiet=True)


def test_sweep_json_describes_the_sweep(small_sweep):
    out, _ = small_sweep
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["teachers"] == ["none", "oracle"] and meta["seeds"] == 2 and meta["base"]["problems"] == 30
    with pytest.raises(ConfigError, match="record"):
        Sweep(RunSpec("woods2"), ("none",), 1, record="some")
    with pytest.raises(UnknownNameError, match="backend"):
        compare(SMALL, out, backend="slurm", quiet=True)


@pytest.mark.slow  # three sweeps, compared run by run
def test_held_out_seeds_are_a_range(tmp_path, capsys):
    """--seeds A..B runs seeds A to B (seeds held out from choosing a setting); a run of a seed
    is the same run in any sweep; N alone keeps meaning 0..N-1, and sweep.json as before."""
    from ics_lab.cli import main

    spec = RunSpec("woods2", problems=3)
    late = Sweep(spec, ("none",), 2, first_seed=3)
    assert [job.name for job in late.jobs()] == ["none-s3", "none-s4"]
    assert [job.spec.seed for job in late.jobs()] == [3, 4]
    assert late.identity()["first_seed"] == 3 and "first_seed" not in Sweep(spec, ("none",), 2).identity()
    assert Sweep(spec, ("none",), 2, record="first", first_seed=3).jobs()[0].record
    with pytest.raises(ConfigError, match="first seed"):
        Sweep(spec, ("none",), 2, first_seed=-1)
    assert main(["compare", "woods2", "--teachers", "none", "--seeds", "3..4", "--problems", "3", "--quiet",
                 "--out", str(tmp_path / "late")]) == 0
    assert main(["compare", "woods2", "--teachers", "none", "--seeds", "5", "--problems", "3", "--quiet",
                 "--out", str(tmp_path / "all")]) == 0
    late_rows = pq.read_table(tmp_path / "late" / "results.parquet").to_pylist()
    all_rows = pq.read_table(tmp_path / "all" / "results.parquet").to_pylist()
    def rows(table: list[dict]) -> list[str]:  # as text, so that a NaN system error equals itself
        return [json.dumps({k: v for k, v in r.items() if k != "run_id"}, sort_keys=True) for r in table]

    assert rows(late_rows) == rows([r for r in all_rows if r["seed"] in (3, 4)])
    capsys.readouterr()
    for bad in ("4..3", "2..x", "0", "x"):
        assert main(["compare", "woods2", "--teachers", "none", "--seeds", bad, "--out", str(tmp_path / "bad")]) == 2
        assert f"--seeds {bad!r} is invalid" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def test_ratio_interval_by_hand():
    from ics_lab.analysis.stats import ratio_interval

    a, b = [1.00, 1.01, 1.02, 1.03, 1.04], [2.00, 2.01, 2.02, 2.03, 2.04]
    ratio, low, high = ratio_interval(a, b)
    assert ratio == pytest.approx(1.02 / 2.02)
    assert 1.00 / 2.04 <= low < ratio < high <= 1.04 / 2.00  # resampled means stay within their samples' ranges
    assert ratio_interval(a, b) == (ratio, low, high)  # deterministic
    assert ratio_interval([3.0, 3.0], [1.5, 1.5]) == (2.0, 2.0, 2.0)  # nothing varies
    one = ratio_interval([1.0], [2.0, 4.0])
    assert one[0] == pytest.approx(1 / 3) and np.isnan(one[1]) and np.isnan(one[2])  # one run: no interval
    for a_bad, b_bad in (([-1.0, 2.0], [1.0, 2.0]), ([1.0, 2.0], [0.0, 2.0])):  # not a share of a positive mean
        assert all(np.isnan(ratio_interval(a_bad, b_bad)))
    x = np.random.default_rng(2).uniform(1, 3, 60)
    _, low, high = ratio_interval(x[:30], x[30:])
    assert low < 1 < high  # two samples of one distribution


def test_the_tests_carry_the_ratio_of_the_means_and_the_text_prints_it_where_it_means_something():
    from ics_lab.cli.report import comparison_text as format_comparison
    from ics_lab.sweeps.compare import pairwise_tests
    from ics_lab.analysis.summary import summarize

    table = _hand_table()
    (row,) = pairwise_tests(table, "steps", (60,), lower_is_better=True)
    assert row["ratio_low"] < row["ratio"] < row["ratio_high"]
    text = format_comparison(summarize(table, ("steps",), (60,), interval="bootstrap"), [row], "steps", True)
    assert "ratio of the means, a / b" in text
    assert f"{row['ratio']:.3f} [{row['ratio_low']:.3f}, {row['ratio_high']:.3f}]" in text
    negative = {**row, "ratio": float("nan"), "ratio_low": float("nan"), "ratio_high": float("nan")}
    text = format_comparison(summarize(table, ("steps",), (60,), interval="bootstrap"), [negative], "steps", True)
    assert "ratio of the means" not in text and "difference of the means" in text
