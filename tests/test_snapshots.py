"""Population snapshots (``RunSpec.snapshots``, ``--snapshots K``): saved every K problems into
the run folder's snapshots/K/, carried by a sweep, judged by ``ics-lab snapshots``; and the
agreement of populations on the states they meet themselves (``agree --states learned``)."""

from __future__ import annotations

import numpy as np
import pytest

from commands import command
from greedy import teacher_walk
from ics_lab.errors import ConfigError, IcsLabError
from ics_lab.populations.evaluate import compare_populations, evaluate, evaluate_snapshots, states_met
from ics_lab.runs.run import RunSpec, run
from ics_lab.store.populations import load_population

SHORT = {"episode_steps": 20}
SPEC = RunSpec("wall_follow", "wall_follower", seed=4, problems=5, teachings=4, task_options=SHORT, snapshots=2)


def _table(xcs) -> dict:
    return {name: np.asarray(column).tolist() for name, column in xcs.population.columns().items()}


def test_a_run_saves_its_populations_every_k_problems(tmp_path):
    out = tmp_path / "run"
    result = run(SPEC, out)
    found = sorted(p.relative_to(out).as_posix() for p in (out / "snapshots").rglob("*"))
    assert found == ["snapshots/2", "snapshots/2/population.npz", "snapshots/4", "snapshots/4/population.npz"]
    # the snapshot after problem 4 is the population a run of 4 problems ends with, rule for rule
    four = run(RunSpec(**{**SPEC.__dict__, "problems": 4, "snapshots": 0}), tmp_path / "four")
    assert _table(load_population(out / "snapshots" / "4")) == _table(four.learners[0])
    assert _table(load_population(out)) == _table(result.learners[0])  # and the run goes on to problem 5
    assert result.columns == run(SPEC, tmp_path / "again").columns  # snapshots change no number
    assert "snapshots" not in RunSpec("wall_follow").to_dict() and SPEC.to_dict()["snapshots"] == 2


def test_snapshot_folders_sort_in_problem_order(tmp_path):
    spec = RunSpec("wall_follow", seed=1, problems=12, task_options={"episode_steps": 5}, snapshots=5)
    run(spec, tmp_path)
    assert sorted(p.name for p in (tmp_path / "snapshots").iterdir()) == ["05", "10"]


def test_snapshots_need_a_folder_and_a_count(tmp_path):
    with pytest.raises(ConfigError, match="--snapshots needs --out"):
        run(SPEC)
    with pytest.raises(ConfigError, match="--snapshots -1 is invalid"):
        run(RunSpec(**{**SPEC.__dict__, "snapshots": -1}), tmp_path / "bad")
    bad = command("run", "wall_follow", "--problems", "2", "--snapshots", "x", "--out", str(tmp_path / "x"))
    assert bad.returncode == 2 and "--snapshots" in bad.stderr and "Traceback" not in bad.stderr
    out = tmp_path / "said"
    said = command("run", "wall_follow", "--problems", "5", "--snapshots", "2", "--option", "episode_steps=5",
                   "--out", str(out), "--quiet")
    assert said.returncode == 0 and said.stdout.splitlines()[-1].endswith(
        f"run.json, snapshots/ (2: ics-lab snapshots wall_follow {out})"), said.stdout


def test_a_replaced_or_failed_run_leaves_no_snapshot_of_its_own(tmp_path):
    out = tmp_path / "run"
    run(SPEC, out)
    (out / "snapshots" / "notes.txt").write_text("mine")  # a file of the user's stays
    run(RunSpec(**{**SPEC.__dict__, "snapshots": 0}), out, overwrite=True)
    assert sorted(p.name for p in (out / "snapshots").iterdir()) == ["notes.txt"]

    def stop(problem: int) -> None:
        if problem == 3:
            raise KeyboardInterrupt

    other = tmp_path / "stopped"
    with pytest.raises(KeyboardInterrupt):
        run(SPEC, other, progress=stop)
    assert not (other / "snapshots").exists()  # the snapshot of problem 2 went with the run


@pytest.mark.slow  # a sweep on spawned workers, twice
def test_a_sweep_stores_the_snapshots_and_redoes_a_run_that_lost_its_last(tmp_path):
    args = ["compare", "wall_follow", "--teachers", "none", "--seeds", "2", "--problems", "4", "--snapshots", "2",
            "--option", "episode_steps=15", "--out", str(tmp_path), "--quiet"]
    assert command(*args).returncode == 0
    runs = sorted((tmp_path / "runs").iterdir())
    assert [sorted(p.name for p in (r / "snapshots").iterdir()) for r in runs] == [["2", "4"], ["2", "4"]]
    (runs[0] / "snapshots" / "4" / "population.npz").unlink()
    again = command(*args[:-1])
    assert again.returncode == 0 and "1 already finished" in again.stderr, again.stderr
    assert (runs[0] / "snapshots" / "4" / "population.npz").is_file()


def test_the_snapshots_command_prints_what_evaluate_gives(tmp_path):
    runs = [tmp_path / "a", tmp_path / "b"]
    for seed, out in enumerate(runs):
        run(RunSpec(**{**SPEC.__dict__, "seed": seed}), out)
    found = evaluate_snapshots("wall_follow", [str(r) for r in runs], {}, episodes=2, seed=7)
    spec = RunSpec("wall_follow", task_options=SHORT)  # the runs' own options
    for curve, out in zip(found.curves, runs):
        assert curve.problems == (2, 4)
        for k, figures in zip(curve.problems, curve.figures):
            assert figures == evaluate(spec, str(out / "snapshots" / str(k)), episodes=2, seed=7)["robot0"]
    assert found.reference == "wall_follower"
    assert found.reference_figures == evaluate(spec, "wall_follower", episodes=2, seed=7)["robot0"]
    printed = command("snapshots", "wall_follow", *map(str, runs), "--episodes", "2", "--seed", "7", "--from", "3")
    assert printed.returncode == 0, printed.stderr
    lines = printed.stdout.splitlines()
    reference = found.reference_figures["progress"]
    assert lines[0].startswith("progress of greedy episodes") and f"wall_follower: {reference:.3f}" in lines[0]
    a, b = ([f["progress"] for f in c.figures] for c in found.curves)
    assert lines[2].split() == ["4", f"{a[1]:.3f}", f"{b[1]:.3f}", f"{(a[1] + b[1]) / 2:.3f}"]
    every = command("snapshots", "wall_follow", *map(str, runs), "--episodes", "2", "--seed", "7").stdout.splitlines()
    assert every[2].split() == ["2", f"{a[0]:.3f}", f"{b[0]:.3f}", f"{(a[0] + b[0]) / 2:.3f}"]
    low = min((0, 1), key=lambda k: b[k])
    assert next(line for line in every if line.startswith("b ")).split()[3:] == [
        f"{(b[0] + b[1]) / 2 / reference:.3f}", f"{b[low] / reference:.3f}", f"(k={2 * low + 2})"]
    share = next(line for line in lines if line.startswith("a "))
    assert share.split() == ["a", f"{a[1] / reference:.3f}", "(k=4)", f"{a[1] / reference:.3f}",
                             f"{a[1] / reference:.3f}", "(k=4)"]  # --from 3: the snapshot of problem 4 alone
    # judged in another room, and errors that say what to do
    lshape = evaluate_snapshots("wall_follow", [str(runs[0])], {"arena": "lshape"}, episodes=1, seed=7)
    assert lshape.task_options == {**SHORT, "arena": "lshape"}
    assert lshape.curves[0].figures[0] == evaluate(RunSpec("wall_follow", task_options=lshape.task_options),
                                                   str(runs[0] / "snapshots" / "2"), episodes=1, seed=7)["robot0"]
    other = tmp_path / "other"
    run(RunSpec(**{**SPEC.__dict__, "task_options": {"episode_steps": 10}}), other)
    with pytest.raises(ConfigError, match="other task options"):
        evaluate_snapshots("wall_follow", [str(runs[0]), str(other)], {})
    plain = tmp_path / "plain"
    run(RunSpec("wall_follow", problems=1, task_options=SHORT), plain)
    refused = command("snapshots", "wall_follow", str(plain))
    assert refused.returncode == 2 and "no population snapshots" in refused.stderr and "--snapshots K" in \
        refused.stderr
    with pytest.raises(IcsLabError, match="woods2"):
        evaluate_snapshots("woods2", [str(runs[0])], {})
    for args, needle in ((["--metric", "speed"], "--metric 'speed': task 'wall_follow' measures steps, in_band"),
                         (["--from", "9"], "no snapshot from problem 9 on; the last is of problem 4")):
        bad = command("snapshots", "wall_follow", str(runs[0]), "--episodes", "1", *args)
        assert bad.returncode == 2 and needle in bad.stderr and "Traceback" not in bad.stderr, bad.stderr
    missing = command("snapshots", "wall_follow", str(tmp_path / "nowhere"))
    assert missing.returncode == 2 and "nowhere: no such folder" in missing.stderr


def test_states_met_are_the_policys_own_and_agree_compares_on_them(tmp_path):
    spec = RunSpec("wall_follow", task_options=SHORT)
    states = states_met(spec, "wall_follower", episodes=2, seed=5)
    replayed = teacher_walk(SHORT, 2, 5)  # the teacher drives both episodes (tests/greedy.py)
    assert [s.tolist() for s in states] == replayed
    for seed, out in enumerate((tmp_path / "a", tmp_path / "b")):
        run(RunSpec(**{**SPEC.__dict__, "seed": seed, "snapshots": 0}), out)
    paths = [str(tmp_path / "a"), str(tmp_path / "b")]
    n, matrix = compare_populations(spec, paths, episodes=2, states="learned")
    assert n == 2 * 2 * 20  # each population's own 2 episodes of 20 steps, pooled
    printed = command("agree", "wall_follow", *paths, "--episodes", "2", "--states", "learned",
                      "--option", "episode_steps=20")
    assert printed.returncode == 0, printed.stderr
    assert printed.stdout.splitlines()[0] == \
        f"agreement of greedy actions on {n} sensor states met in the populations' own greedy episodes"
    assert printed.stdout.splitlines()[2].split()[-1] == f"{matrix[0, 1]:.2f}"


def test_a_snapshot_folder_speaks_for_its_run_and_compacts_on_its_own_states(tmp_path):
    """A snapshot folder has no run.json: the run's says what task and names its population
    has, so the rule commands read it as they read the run; compaction may judge the rules on
    the states the full population meets itself (--states learned)."""
    out = tmp_path / "run"
    run(SPEC, out)
    shown = command("rules", "show", str(out / "snapshots" / "4"), "--limit", "3")
    assert shown.returncode == 0 and "of task wall_follow" in shown.stdout, shown.stderr
    compacted = command("rules", "compact", str(out / "snapshots" / "4"), "--method", "cra", "--states", "learned",
                        "--episodes", "2", "--evaluation-episodes", "1", "--limit", "0")
    assert compacted.returncode == 0, compacted.stderr
    head = compacted.stdout.splitlines()[0]
    own = states_met(RunSpec("wall_follow", task_options=SHORT), str(out / "snapshots" / "4"), episodes=2, seed=12345)
    assert head.startswith(f"agreement: share of {len(own)} sensor states met in 2 greedy episodes of the full "
                           f"population ({len({s.tobytes() for s in own})} distinct)"), head
