"""Runs, results tables, summaries and the command line."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from ics_lab.store.results import to_arrow
from ics_lab.runs.run import RunSpec, run
from ics_lab.analysis.summary import mean_interval, moving_average, summarize

from commands import command  # tests/commands.py

REQUIRED = ("run_id", "task", "teacher", "seed", "problem", "mode", "steps", "reward", "system_error",
            "macro_size", "micro_size", "teachings")


def test_run_writes_table_population_and_metadata(tmp_path):
    result = run(RunSpec("woods2", "oracle", seed=1, problems=30), tmp_path)
    table = pq.read_table(tmp_path / "results.parquet")
    assert set(REQUIRED) <= set(table.column_names)
    assert table.num_rows == 60  # one explore and one exploit row per problem
    assert table["mode"].to_pylist()[:2] == ["explore", "exploit"]
    assert max(table["micro_size"].to_pylist()) <= 800
    assert (tmp_path / "results.csv").read_text().splitlines()[0].startswith("run_id,task,teacher")
    meta = json.loads((tmp_path / "run.json").read_text())
    assert meta["spec"]["teacher"] == "oracle" and meta["xcs_config"]["N"] == 800
    assert (tmp_path / "population.npz").is_file()
    teachings = table["teachings"].to_pylist()
    assert teachings == sorted(teachings) and 0 < teachings[-1] <= 50
    assert result.xcs.pop.micro_size <= 800


def same_table(a: dict, b: dict) -> bool:
    """Column by column, NaN equal to NaN (a problem without any advocated action has no system error)."""
    if list(a) != list(b):
        return False
    for name in a:
        x, y = np.asarray(a[name]), np.asarray(b[name])
        if x.shape != y.shape:
            return False
        if x.dtype.kind == "f":
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif not (x == y).all():
            return False
    return True


@pytest.mark.parametrize("teacher", ["none", "oracle", "noisy:0.3"])
def test_same_seed_identical_results_table(teacher):
    a = run(RunSpec("woods2", teacher, seed=3, problems=40)).columns
    b = run(RunSpec("woods2", teacher, seed=3, problems=40)).columns
    assert same_table(a, b)
    c = run(RunSpec("woods2", teacher, seed=4, problems=40)).columns
    assert not same_table(a, c)


def test_moving_average_and_interval_by_hand():
    assert moving_average(np.array([1.0, 3.0, 5.0, 7.0]), window=2).tolist() == [1.0, 2.0, 4.0, 6.0]
    mean, lo, hi = mean_interval(np.array([1.0, 2.0, 3.0]))
    # mean 2, sd 1, t(0.975, 2) = 4.302653: half width 4.302653 / sqrt(3) = 2.484138
    assert mean == 2.0 and hi - mean == pytest.approx(2.484138, abs=1e-5) and mean - lo == pytest.approx(2.484138, abs=1e-5)


def test_summary_milestones():
    columns = {"run_id": [], "teacher": [], "mode": [], "problem": [], "steps": [], "system_error": []}
    for run_id, offset in (("a", 0.0), ("b", 2.0)):
        for k in range(1, 101):
            columns["run_id"].append(run_id)
            columns["teacher"].append("t")
            columns["mode"].append("exploit")
            columns["problem"].append(k)
            columns["steps"].append(float(k) + offset)
            columns["system_error"].append(0.5)
    rows = summarize(to_arrow(columns), milestones=(50, 100))
    steps = {r["problem"]: r for r in rows if r["metric"] == "steps"}
    # run a at k=50: mean(1..50) = 25.5; run b: 27.5; their mean 26.5. At k=100: mean(51..100)=75.5 -> 76.5
    assert steps[50]["mean"] == pytest.approx(26.5) and steps[100]["mean"] == pytest.approx(76.5)


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "ics_lab.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("args,needle", [
    (["run", "woodz", "--out", "OUT"], "unknown task 'woodz'"),
    (["run", "woods2", "--teacher", "orcale", "--out", "OUT"], "did you mean 'oracle'"),
    (["run", "woods2", "--teacher", "noisy:x", "--out", "OUT"], "not a valid float"),
    (["run", "woods2", "--xcs", "beta=7", "--out", "OUT"], "XCSConfig.beta=7"),
    (["run", "woods2", "--xcs", "Nn=7", "--out", "OUT"], "unknown XCS parameter 'Nn'"),
    (["run", "woods2", "--option", "maxsteps=3", "--out", "OUT"], "no option 'maxsteps'"),
    (["run", "woods2", "--option", "map=/no/such/map.txt", "--out", "OUT"], "cannot read the map"),
    (["run", "woods2", "--problems", "0", "--out", "OUT"], "--problems 0"),
    (["population", "NOFILE"], "no such file"),
    (["run", "woods2", "--teachings", "-2", "--out", "OUT"],
     "--teachings '-2' is invalid: teaching budget of each robot: a number of teachings >= 0, or -1"),
    (["run", "woods2", "--record", "--image-interval", "-3", "--out", "OUT"],
     "--image-interval: '-3' is invalid: give a number of steps, or 0 for no camera frames"),
    (["run", "woods2", "--image-interval", "5", "--out", "OUT"], "--image-interval 5 needs --record"),
])
def test_cli_bad_input_is_a_clear_error(tmp_path, args, needle):
    args = [str(tmp_path / "out") if a == "OUT" else str(tmp_path / "x.npz") if a == "NOFILE" else a for a in args]
    proc = command(*args)
    assert proc.returncode == 2
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "out" / "results.parquet").exists()


def test_cli_corrupt_population_file(tmp_path):
    bad = tmp_path / "population.npz"
    bad.write_bytes(b"not a zip file at all")
    proc = command("population", str(bad))
    assert proc.returncode == 2 and str(bad) in proc.stderr and "Traceback" not in proc.stderr


def test_cli_run_then_refuses_to_overwrite(tmp_path):
    out = tmp_path / "run"
    proc = command("run", "woods2", "--teacher", "oracle", "--problems", "20", "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "woods2-oracle-s0" in proc.stdout and "k=" in proc.stdout
    before = (out / "results.csv").read_bytes()
    again = command("run", "woods2", "--problems", "5", "--out", str(out), "--quiet")
    assert again.returncode == 2 and "--force" in again.stderr
    assert (out / "results.csv").read_bytes() == before
    shown = command("population", str(out / "population.npz"), "--limit", "3")
    assert shown.returncode == 0 and "macroclassifiers" in shown.stdout


def test_cli_help_on_every_command():
    for name in ([], ["run"], ["compare"], ["reproduce"], ["tasks"], ["teachers"], ["population"], ["evaluate"],
                 ["agree"], ["view"]):
        proc = command(*name, "--help")
        assert proc.returncode == 0 and "usage: ics-lab" in proc.stdout


def test_plugins_are_found_outside_the_repository(tmp_path):
    proc = cli("tasks", cwd=tmp_path)
    assert proc.returncode == 0 and "woods2" in proc.stdout
    proc = cli("teachers", cwd=tmp_path)
    assert "oracle" in proc.stdout and "noisy" in proc.stdout


def test_reproduce_writes_tables_and_plots(tmp_path):
    from ics_lab.cli.report import reproduce_text
    from ics_lab.sweeps.paper import reproduce

    text = reproduce_text(reproduce(tmp_path / "paper", seeds=2, problems=20, workers=1, quiet=True))
    assert "k=20" in text and "oracle" in text and "none" in text
    for name in ("results.parquet", "results.csv", "summary.csv", "steps.png", "system_error.png"):
        assert (tmp_path / "paper" / name).is_file(), name
    table = pq.read_table(tmp_path / "paper" / "results.parquet")
    assert sorted(set(table["run_id"].to_pylist())) == [
        "woods2-none-s0", "woods2-none-s1", "woods2-oracle-s0", "woods2-oracle-s1"]


def test_reproduce_checks_every_teacher_before_running(tmp_path):
    from ics_lab.errors import ConfigError
    from ics_lab.sweeps.paper import reproduce

    with pytest.raises(ConfigError, match="out of range"):
        reproduce(tmp_path / "paper", teachers=("none", "noisy:rate=2"), seeds=1, problems=5, workers=1)
    assert not (tmp_path / "paper").exists()


def test_population_keeps_its_covering(tmp_path):
    from ics_lab.errors import ConfigError
    from ics_lab.store.populations import load_population
    from ics_lab.xcs import XCS

    run(RunSpec("woods2", "oracle", seed=0, problems=5, covering="similar"), tmp_path)
    with pytest.raises(ConfigError, match="covering 'similar'"):
        XCS.load(tmp_path / "population.npz")
    assert load_population(tmp_path / "population.npz").coverer.name == "similar"


def test_unwritable_output_fails_before_the_run(tmp_path):
    from ics_lab.errors import ConfigError

    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ConfigError, match="not a folder"):
        run(RunSpec("woods2", problems=5), blocker)


def test_run_folder_commands_and_replacing_a_recorded_run(tmp_path):
    out = tmp_path / "r"
    assert command("run", "woods2", "--problems", "3", "--quiet", "--record", "--out", str(out)).returncode == 0
    shown = command("population", str(out), "--limit", "2")  # a run folder stands for its population.npz
    assert shown.returncode == 0 and "more (" in shown.stdout and "--all" in shown.stdout, shown.stderr
    replaced = command("run", "woods2", "--problems", "3", "--quiet", "--force", "--out", str(out))
    assert replaced.returncode == 0 and not (out / "run.rrd").exists()  # not the replaced run's recording
    listed = command("teachers")
    assert "wall_follower  sees" in listed.stdout and "(default None)" not in listed.stdout
    assert "XCS defaults (--xcs NAME=VALUE): " in command("tasks").stdout


def test_a_task_sets_the_teaching_a_bare_run_takes_and_a_given_option_wins(monkeypatch, capsys):
    """Task.teaching_defaults: the budget, the steps of a teaching and the covering of a run that
    names none (run.json writes the values taken); an option given wins; without them, the
    ICS components' own (50, 3, random)."""
    from ics_lab.plugins import load_task

    assert (RunSpec("woods2").teachings, RunSpec("woods2").steps_per_teaching, RunSpec("woods2").covering) == \
        (50, 3, "random")
    monkeypatch.setattr(load_task("woods2"), "teaching_defaults",
                        {"trigger": "any", "teachings": 7, "steps_per_teaching": 2, "covering": "similar"})
    spec = RunSpec("woods2")
    assert (spec.teachings, spec.steps_per_teaching, spec.covering) == (7, 2, "similar")
    assert spec.to_dict()["teachings"] == 7
    given = RunSpec("woods2", teachings=None, steps_per_teaching=5, covering="random")  # None: no limit
    assert (given.teachings, given.steps_per_teaching, given.covering) == (None, 5, "random")
    shown = " ".join(command("run", "--help").stdout.split())  # the help, without argparse's line breaks
    for flag, fallback in (("--teachings", "50"), ("--steps-per-teaching", "3"), ("--covering", "random")):
        assert f"(default: the task's, ics-lab tasks shows it; else {fallback})" in shown, flag
    assert "teaching defaults: --trigger any, --teachings 7, --steps-per-teaching 2, --covering similar" in \
        command("tasks").stdout
