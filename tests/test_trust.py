"""Results you can trust: folders the workbench recognises before it deletes, one process per
folder, runs that say what computed them, durable writes, and summaries that never cut runs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow as pa
import pytest

from ics_lab.errors import ConfigError, FileFormatError
from ics_lab.cli.report import compare_text
from ics_lab.sweeps.compare import compare
from ics_lab.runs.run import RunSpec, computed_with, run
from ics_lab.sweeps.sweep import Sweep
from ics_lab.files import LOCK_NAME, FolderLock, atomic_path, write_text_atomic

from commands import command  # tests/commands.py

ROOT = Path(__file__).resolve().parents[1]
TINY = Sweep(RunSpec("woods2", problems=5), ("none", "oracle"), 1)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ics_lab.cli", *args], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# -- deleting only what the workbench wrote ----------------------------------------------


def _foreign_project(root: Path) -> dict[str, bytes]:
    """A folder ics-lab did not write, with files of the names it uses."""
    (root / "runs" / "experiment-1").mkdir(parents=True)
    (root / "runs" / "experiment-1" / "notes.txt").write_text("a week of work")
    (root / "runs" / "experiment-1" / "results.csv").write_text("a,b\n1,2\n")
    (root / "results.csv").write_text("x\n1\n")
    (root / "README").write_text("my project")
    return _snapshot(root)


@pytest.mark.parametrize("args", [
    ["compare", "woods2", "--teachers", "none", "--seeds", "1", "--problems", "2", "--force", "--workers", "1"],
    ["reproduce", "--teachers", "none", "--seeds", "1", "--problems", "2", "--force", "--workers", "1"],
    ["run", "woods2", "--problems", "2", "--force"],
])
def test_force_on_a_foreign_folder_deletes_nothing(tmp_path, args):
    before = _foreign_project(tmp_path)
    proc = command(*args, "--out", str(tmp_path))
    assert proc.returncode == 2, proc.stderr
    assert "is not recognised as a" in proc.stderr and "nothing there was touched" in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert _snapshot(tmp_path) == before


def test_force_on_its_own_sweep_folder_keeps_what_others_put_there(tmp_path):
    compare(TINY, tmp_path, workers=1, quiet=True)
    (tmp_path / "my-notes.md").write_text("keep me")
    (tmp_path / "runs" / "none-s0" / "plot-by-hand.png").write_bytes(b"\x89PNG")
    other = Sweep(RunSpec("woods2", problems=4), ("none",), 1)
    compare(other, tmp_path, workers=1, quiet=True, force=True)
    assert (tmp_path / "my-notes.md").read_text() == "keep me"
    assert (tmp_path / "runs" / "none-s0" / "plot-by-hand.png").read_bytes() == b"\x89PNG"
    assert not (tmp_path / "runs" / "oracle-s0").exists(), "the old sweep's run folder went"
    assert json.loads((tmp_path / "sweep.json").read_text())["base"]["problems"] == 4


def test_run_force_replaces_its_own_run_only(tmp_path):
    run(RunSpec("woods2", problems=2), tmp_path)
    (tmp_path / "mine.txt").write_text("keep")
    run(RunSpec("woods2", seed=1, problems=2), tmp_path, overwrite=True)
    assert json.loads((tmp_path / "run.json").read_text())["spec"]["seed"] == 1
    assert (tmp_path / "mine.txt").read_text() == "keep"


# -- one process per folder --------------------------------------------------------------


@pytest.mark.slow  # a sweep in another process
def test_a_second_sweep_on_a_busy_folder_is_refused_naming_the_holder(tmp_path):
    # the first sweep is long enough (minutes) not to end before the others start; it is killed after
    args = ["compare", "woods2", "--teachers", "none", "--seeds", "2", "--problems", "100000", "--workers", "1",
            "--out", str(tmp_path)]
    first = subprocess.Popen([sys.executable, "-m", "ics_lab.cli", *args], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        deadline = time.time() + 60
        while time.time() < deadline and not (tmp_path / "sweep.json").exists():
            time.sleep(0.02)
        assert (tmp_path / "sweep.json").exists()
        second = command(*args)
        assert second.returncode == 2 and f"in use by process {first.pid}" in second.stderr, second.stderr
        assert "compare woods2" in second.stderr and "Traceback" not in second.stderr
        single = command("run", "woods2", "--problems", "2", "--out", str(tmp_path), "--force")
        assert single.returncode == 2 and f"in use by process {first.pid}" in single.stderr
        assert first.poll() is None, "the first sweep goes on"
    finally:
        first.kill()
        first.wait(timeout=60)
    again = command(*args[:-4], "--problems", "3", "--workers", "1", "--out", str(tmp_path), "--force")
    assert again.returncode == 0, again.stderr  # the killed sweep's lock went with it
    assert len(list(tmp_path.glob("runs/*/run.json"))) == 2 and not (tmp_path / LOCK_NAME).exists()


def test_a_lock_left_by_a_killed_process_does_not_block(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from ics_lab.files import FolderLock; "
                               f"FolderLock({str(tmp_path)!r}).acquire(); print('held', flush=True); time.sleep(60)"],
                              stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(ConfigError, match=f"in use by process {holder.pid}"):
        FolderLock(tmp_path).acquire()
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    assert (tmp_path / LOCK_NAME).exists(), "the killed process left its lock file"
    with FolderLock(tmp_path):  # but no lock: the kernel dropped it with the process
        assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    assert not (tmp_path / LOCK_NAME).exists()


def test_the_lock_is_reentrant_within_a_process(tmp_path):
    with FolderLock(tmp_path):
        with FolderLock(tmp_path):
            pass
        assert (tmp_path / LOCK_NAME).exists(), "the inner release leaves the outer's lock"
    assert not (tmp_path / LOCK_NAME).exists()


# -- runs carry what computed them -------------------------------------------------------


def test_run_json_records_the_code_and_libraries(tmp_path):
    run(RunSpec("woods2", problems=2), tmp_path)
    held = json.loads((tmp_path / "run.json").read_text())["computed_with"]
    here = computed_with()
    assert held == here and len(held["code"]) == 16 and held["mujoco"] and held["numpy"]


def test_the_fingerprint_changes_with_the_code(tmp_path, monkeypatch):
    from ics_lab import provenance

    before = provenance.package_fingerprint()
    plugin = tmp_path / "plugin.py"
    plugin.write_text("x = 1\n")
    with_plugin = provenance.code_fingerprint(type("T", (), {"__module__": "plugin"}))  # no source: ignored
    assert with_plugin == before
    import importlib.util

    spec = importlib.util.spec_from_file_location("plugin_for_fingerprint", plugin)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    first = provenance.code_fingerprint(module)
    plugin.write_text("x = 2\n")
    assert provenance.code_fingerprint(module) != first != before


def test_no_run_imports_the_modules_the_fingerprint_leaves_out(tmp_path):
    """The READERS (command line, summaries, statistics, plots) are left out of the code
    fingerprint because a run never uses them: a sweep's runs of every task, one of them
    recycling rules, run in a fresh process without importing any of them."""
    from ics_lab import provenance
    from ics_lab.provenance import READERS

    script = f"""
import sys
from pathlib import Path
from ics_lab.runs.run import RunSpec, run
from ics_lab.sweeps.sweep import Sweep, execute_sweep
out = Path({str(tmp_path)!r})
execute_sweep(Sweep(RunSpec("woods2", problems=3), ("none", "oracle"), 1), out / "sweep", workers=1, quiet=True)
run(RunSpec("woods2", teacher="oracle", problems=3), out / "first")
run(RunSpec("woods2", problems=3, init_rules=str(out / "first")))
run(RunSpec("wall_follow", teacher="wall_follower", problems=1, task_options={{"episode_steps": 20}}))
run(RunSpec("soccer", teacher="striker", problems=1, task_options={{"episode_steps": 20}}))
print(" ".join(sorted(name for name in sys.modules if name.startswith("ics_lab"))))
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl"}, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    loaded = set(done.stdout.split())
    assert "ics_lab.runs.run" in loaded and "ics_lab.tasks.soccer" in loaded  # it did run them
    readers = {name.removesuffix(".py").removesuffix("/__init__").replace("/", ".") for name in READERS}
    assert not readers & loaded, f"a run imports {sorted(readers & loaded)}: take it out of READERS"
    # the fingerprint reads every other source file of the package, and no reader
    names = set(provenance._fingerprinted_files().values())
    assert {"ics_lab/xcs/xcs.py", "ics_lab/runs/run.py", "ics_lab.tasks/woods2.py"} <= names
    assert not names & set(READERS) and set(READERS) <= set(provenance._package_files().values())


def test_a_resumed_sweep_recomputes_the_runs_of_other_code_and_says_so(tmp_path, capsys):
    import io

    compare(TINY, tmp_path, workers=1, quiet=True)
    meta_path = tmp_path / "runs" / "oracle-s0" / "run.json"
    meta = json.loads(meta_path.read_text())
    meta["computed_with"]["code"] = "0123456789abcdef"  # as a run of an edited learner would read
    meta_path.write_text(json.dumps(meta))
    kept = (tmp_path / "runs" / "none-s0" / "run.json").stat().st_mtime_ns
    stream = io.StringIO()
    text = compare_text(compare(TINY, tmp_path, workers=1, stream=stream))
    log = stream.getvalue()
    assert "1 finished run computed by other code (code fingerprint 0123456789abcdef there" in log
    assert log.splitlines()[1].endswith("numbers: oracle-s0") and "1 computed now" in text
    assert "computed again: other code" in text
    assert json.loads(meta_path.read_text())["computed_with"] == computed_with()
    assert (tmp_path / "runs" / "none-s0" / "run.json").stat().st_mtime_ns == kept


def test_a_run_of_an_older_ics_lab_without_provenance_is_recomputed(tmp_path):
    import io

    compare(TINY, tmp_path, workers=1, quiet=True)
    meta_path = tmp_path / "runs" / "none-s0" / "run.json"
    meta = json.loads(meta_path.read_text())
    del meta["computed_with"]
    meta_path.write_text(json.dumps(meta))
    stream = io.StringIO()
    compare(TINY, tmp_path, workers=1, stream=stream)
    assert "it records no provenance (an older ics-lab)" in stream.getvalue()


# -- writes ------------------------------------------------------------------------------


def test_durable_writes_sync_the_file_and_then_its_folder(tmp_path, monkeypatch):
    synced: list[str] = []
    real = os.fsync

    def fsync(fd: int) -> None:
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    write_text_atomic(tmp_path / "run.json", "{}", durable=True)
    assert len(synced) == 2 and synced[0].startswith(str(tmp_path / ".run.json.")) and synced[1] == str(tmp_path)
    synced.clear()
    run(RunSpec("woods2", problems=2), tmp_path / "run")
    names = [Path(s).name for s in synced]
    assert any(n.startswith(".results.parquet.") for n in names) and any(n.startswith(".run.json.") for n in names)
    assert "population.npz" in names, "the population is on disk before run.json marks the run finished"
    run_json = max(i for i, n in enumerate(names) if n.startswith(".run.json."))
    assert names.index("population.npz") < run_json
    assert names[run_json - 1] == "run", "and so are the folder's entries (its name), just before run.json"
    assert names[run_json + 1] == "run", "and run.json's own rename after it"


def test_atomic_files_get_the_umask_without_the_umask_being_changed(tmp_path):
    script = ("import os; os.umask(0o027); calls = []\n"
              "real = os.umask\n"
              "os.umask = lambda *a: calls.append(a) or real(*a)\n"
              "from ics_lab.files import write_text_atomic\n"
              f"write_text_atomic({str(tmp_path / 'f.txt')!r}, 'x')\n"
              "print(oct(os.stat(" + repr(str(tmp_path / "f.txt")) + ").st_mode & 0o777), calls)")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.stdout.split() == ["0o640", "[]"], proc.stderr


def test_an_interrupted_atomic_write_leaves_the_old_file(tmp_path):
    target = tmp_path / "table.csv"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(target, durable=True) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed mid-write")
    assert target.read_text() == "old" and list(tmp_path.iterdir()) == [target]


# -- summaries never cut runs ------------------------------------------------------------


def test_runs_of_different_lengths_are_an_error_not_cut(tmp_path):
    from ics_lab.analysis.summary import summarize

    rows = {"run_id": [], "teacher": [], "mode": [], "problem": [], "steps": []}
    for run_id, problems in (("long", 60), ("short", 40)):
        for k in range(1, problems + 1):
            for name, value in zip(rows, (run_id, "t", "exploit", k, float(k))):
                rows[name].append(value)
    with pytest.raises(FileFormatError, match="short has 40 exploit problems, long 60"):
        summarize(pa.table(rows), metrics=("steps",), milestones=(10,))


# -- listeners ---------------------------------------------------------------------------


def test_a_local_ray_is_started_without_its_dashboard(monkeypatch):
    ray = pytest.importorskip("ray")
    from ics_lab.sweeps import backends

    seen = {}

    def init(**kwargs):
        seen.update(kwargs)
        raise RuntimeError("stop here")

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", init)
    with pytest.raises(Exception, match="stop here"):
        list(backends.on_ray([], 1, None, lambda job: None))
    assert seen["include_dashboard"] is False


def test_a_run_computed_by_other_code_during_the_sweep_fails_instead_of_joining_the_table(tmp_path, monkeypatch):
    """A worker or Ray node with another ics-lab, or code edited mid-sweep: its run.json says
    so, and the sweep refuses the run rather than mix it into this sweep's table."""
    import ics_lab.sweeps.sweep as sweep_module
    from ics_lab.errors import IcsLabError

    real = sweep_module.computed_with
    monkeypatch.setattr(sweep_module, "computed_with", lambda spec=None: {**real(spec), "code": "f" * 16})
    with pytest.raises(IcsLabError, match="2 of 2 runs failed"):
        compare(TINY, tmp_path, workers=1, quiet=True)
    error = (tmp_path / "runs" / "none-s0" / "error.txt").read_text()
    assert "computed by other code than this sweep's (code fingerprint" in error
    assert not list(tmp_path.glob("runs/*/run.json")) and not (tmp_path / "results.parquet").exists()


def test_a_changed_input_file_makes_its_runs_another_code(tmp_path):
    import io

    woods = tmp_path / "woods.txt"
    woods.write_bytes((ROOT / "tasks" / "woods2.txt").read_bytes())
    sweep = Sweep(RunSpec("woods2", problems=3, task_options={"map": str(woods)}), ("none",), 1)
    compare(sweep, tmp_path / "out", workers=1, quiet=True)
    held = json.loads((tmp_path / "out" / "runs" / "none-s0" / "run.json").read_text())["computed_with"]
    assert set(held["inputs"]) == {"map"}
    woods.write_text(woods.read_text().replace("F", "G", 1))  # still a map: another one
    stream = io.StringIO()
    compare(sweep, tmp_path / "out", workers=1, stream=stream)
    assert "(the file of task option map was " + held["inputs"]["map"] in stream.getvalue()


def test_a_damaged_table_of_a_kept_run_is_computed_again(tmp_path):
    import io

    compare(TINY, tmp_path, workers=1, quiet=True)
    (tmp_path / "runs" / "none-s0" / "results.parquet").write_bytes(b"not parquet")
    stream = io.StringIO()
    text = compare_text(compare(TINY, tmp_path, workers=1, stream=stream))
    assert "1 already finished; 1 to run" in stream.getvalue() and "1 kept from before, 1 computed now" in text


def test_results_of_a_sweep_being_redone_are_not_left_as_if_complete(tmp_path, monkeypatch):
    """The comparison's table is of the runs as they were: once runs are to be computed again it
    goes, and comes back only with the complete sweep (a failed resume leaves none)."""
    import ics_lab.sweeps.backends as backends
    from ics_lab.errors import IcsLabError

    compare(TINY, tmp_path, workers=1, quiet=True)
    (tmp_path / "runs" / "oracle-s0" / "run.json").unlink()
    monkeypatch.setattr(backends, "run", lambda *a, **k: (_ for _ in ()).throw(RuntimeError("disk trouble")))
    with pytest.raises(IcsLabError, match="1 of 2 runs failed"):
        compare(TINY, tmp_path, workers=1, quiet=True)
    assert not [name for name in ("results.parquet", "summary.csv", "tests.csv", "curves.png") if (tmp_path / name).exists()]


@pytest.mark.slow  # a local Ray cluster starts
def test_a_local_ray_says_where_its_services_listen(tmp_path):
    ray = pytest.importorskip("ray")
    import io

    stream = io.StringIO()
    try:
        compare(TINY, tmp_path, workers=1, backend="ray", stream=stream)
    finally:
        ray.shutdown()
    address = ray.util.get_node_ip_address()
    assert f"a local Ray started for this sweep (no dashboard); its services listen on {address}" in stream.getvalue()
