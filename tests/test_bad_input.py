"""Bad input, reader by reader, through the command line: every file and option the
workbench reads meets a bad one with exit status 2 and one line, ``ics-lab: error: ...``,
that names what was wrong, without a traceback, and without touching files already written.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ics_lab import cli
from ics_lab.display import viewer
from ics_lab.errors import FileFormatError, UsageError
from ics_lab.ics.covering import SimilarityCovering
from ics_lab.xcs import XCS, Cover, RandomCovering, XCSConfig

ENV = {**os.environ, "RERUN_ANALYTICS": "0"}


def fails(capsys, argv: list[str], *names: str) -> str:
    """Run the command in-process; it must fail cleanly, naming every one of ``names``."""
    capsys.readouterr()
    status = cli.main(argv)
    out, err = capsys.readouterr()
    assert status == 2, (argv, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ics-lab: error: "), err
    assert "Traceback" not in err and "Traceback" not in out
    for name in names:
        assert name in lines[0], (name, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    """A short recorded Woods2 run: its run.rrd and population.npz are the good files."""
    out = tmp_path_factory.mktemp("recorded") / "run"
    assert cli.main(["run", "woods2", "--problems", "2", "--record", "--quiet", "--out", str(out)]) == 0
    return out


@pytest.fixture
def previous(tmp_path) -> Path:
    """An --out folder that holds earlier results, which a failed command must leave as they are."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.csv").write_text("earlier results\n")
    (out / "notes.txt").write_text("kept\n")
    return out


def untouched(folder: Path) -> None:
    assert sorted(p.name for p in folder.iterdir()) == ["notes.txt", "results.csv"]
    assert (folder / "results.csv").read_text() == "earlier results\n"
    assert (folder / "notes.txt").read_text() == "kept\n"


def run_woods2(out: Path, *args: str) -> list[str]:
    return ["run", "woods2", "--problems", "1", "--quiet", "--force", "--out", str(out), *args]


# -- Woods2 map files (--option map=FILE) ----------------------------------------------------

MAPS = {
    "random bytes": (bytes(np.random.default_rng(0).integers(0, 256, 300, dtype=np.uint8)), "not a text file"),
    "invalid UTF-8": (b"\xff\xfe...F\n", "not a text file (byte 0xff at offset 0 is not UTF-8)"),
    "NUL bytes": (b"...F\n\x00\x00\x00\x00\n", "not a text file (it holds a NUL byte"),
    "empty": (b"", "the map is empty"),
    "only blank lines": (b"\n  \n\n", "the map is empty"),
    "ragged": (b"...F\n..\n", "row 2 has 2 cells, row 1 has 4; rows must be equally long"),
    "unknown cell": (b"..F\n.X.\n", "row 2, column 2 has 'X'; a map uses only . O Q F G"),
    "no food": (b"....\n.OO.\n", "the map has no food; put at least one F or G in it"),
    "no blank": (b"OOF\nOQO\n", "the map has no blank cell to start from"),
    "a start without a way to food": (b"OOOOOO\nO.OO.F\nOOOOOO\n",
                                      "the blank cell at row 2, column 2 has no path to food"),
}


@pytest.mark.parametrize("case", list(MAPS))
def test_bad_map_file(capsys, tmp_path, previous, case):
    data, fix = MAPS[case]
    path = tmp_path / "map.txt"
    path.write_bytes(data)
    line = fails(capsys, run_woods2(previous, "--option", f"map={path}"), str(path), fix)
    assert line.startswith(f"ics-lab: error: {path}: ")
    untouched(previous)


def test_missing_map_file(capsys, tmp_path, previous):
    fails(capsys, run_woods2(previous, "--option", f"map={tmp_path / 'nope.txt'}"), str(tmp_path / "nope.txt"),
          "cannot read the map (No such file or directory); pass an existing file")
    fails(capsys, run_woods2(previous, "--option", f"map={tmp_path}"), str(tmp_path), "cannot read the map")
    untouched(previous)


def test_bad_map_in_a_comparison_writes_nothing(capsys, tmp_path):
    path = tmp_path / "map.txt"
    path.write_bytes(b"\x89PNG\r\n\x1a\n")
    out = tmp_path / "cmp"
    fails(capsys, ["compare", "woods2", "--teachers", "none", "--seeds", "1", "--problems", "1", "--out", str(out),
                   "--option", f"map={path}"], str(path), "not a text file")
    assert not out.exists()  # checked before the folder is made


# -- MJCF arena files (wall_follow --option arena=FILE.xml) -----------------------------------

@pytest.mark.parametrize("content,fix", [
    (None, "arena file not found; check the path"),
    (bytes(range(256)), "not a valid MJCF arena"),
    (b"<mujoco><worldbody></worldbody></mujoco>", "the arena has no geoms named wall* or pillar*"),
    (b"<mujoco><worldbody><geom name='wall0' type='box' size='1 .1 .1'/>", "not a valid MJCF arena"),
])
def test_bad_arena_file(capsys, tmp_path, previous, content, fix):
    path = tmp_path / "arena.xml"
    if content is not None:
        path.write_bytes(content)
    fails(capsys, ["run", "wall_follow", "--problems", "1", "--quiet", "--force", "--out", str(previous),
                   "--option", f"arena={path}", "--option", "episode_steps=5"], str(path), fix)
    untouched(previous)



def test_the_soccer_pitch_is_not_a_wall_following_arena(capsys, previous):
    fails(capsys, ["run", "wall_follow", "--problems", "1", "--quiet", "--force", "--out", str(previous),
                   "--option", "arena=pitch", "--option", "episode_steps=5"], "arena='pitch'",
          "is a soccer pitch (it has a ball and goals)")
    untouched(previous)

# -- population files (ics-lab population FILE) ----------------------------------------------

def _rewrite(good: Path, path: Path, **header) -> Path:
    arrays = dict(np.load(good))
    arrays["header"] = np.array(json.dumps({**json.loads(str(arrays["header"])), **header}))
    with open(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return path


def _damaged(good: Path, path: Path) -> Path:
    """The archive with its members' compressed bytes overwritten in the middle (the zip directory intact)."""
    data = bytearray(good.read_bytes())
    with zipfile.ZipFile(good) as z:
        info = max(z.infolist(), key=lambda i: i.compress_size)
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)
    for i in range(start + 8, start + info.compress_size - 8, 7):
        data[i] ^= 0x5A
    path.write_bytes(bytes(data))
    return path


def _text(good: Path, path: Path) -> Path:
    path.write_text("N=400\nbeta=0.2\n")
    return path


def _array(good: Path, path: Path) -> Path:
    with open(path, "wb") as fh:
        np.save(fh, np.zeros(3))
    return path


def _truncated(good: Path, path: Path) -> Path:
    path.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    return path


def _foreign(good: Path, path: Path) -> Path:
    with open(path, "wb") as fh:
        np.savez(fh, a=np.zeros(2))
    return path


POPULATIONS = {
    "a text file": (_text, "not a readable population file"),
    "not an npz": (_array, "a single array, not a population archive"),
    "truncated": (_truncated, "not a readable population file"),
    "damaged inside": (_damaged, "not a readable population file"),
    "wrong format version": (lambda good, p: _rewrite(good, p, version=99),
                             "population format version 99, this ics-lab reads version 1"),
    "foreign archive": (_foreign, "no header"),
    "sizes that do not fit": (lambda good, p: _rewrite(good, p, n_bits=10**9),
                              "the header's n_bits=1000000000 does not fit the care column"),
    "absurd action count": (lambda good, p: _rewrite(good, p, n_actions=10**12), "bad header (n_actions="),
}


@pytest.mark.parametrize("case", list(POPULATIONS))
def test_bad_population_file(capsys, tmp_path, recorded, case):
    make, fix = POPULATIONS[case]
    path = make(recorded / "population.npz", tmp_path / "population.npz")
    before = path.read_bytes()
    line = fails(capsys, ["population", str(path)], str(path), fix)
    assert "Expected a population saved by ics-lab" in line or "version" in line
    assert path.read_bytes() == before


def test_missing_population_file(capsys, tmp_path):
    fails(capsys, ["population", str(tmp_path / "nope.npz")], str(tmp_path / "nope.npz"), "no such file")


# -- recordings (ics-lab view RUN) -------------------------------------------------------------

@pytest.mark.parametrize("data,fix", [
    (b"not a recording at all", "not a rerun recording (an .rrd file starts with RRF2, this one with b'not '"),
    (b"PK\x03\x04 a zip", "not a rerun recording"),
    (b"", "the file is empty, not a rerun recording"),
])
def test_view_of_a_file_that_is_not_a_recording(capsys, tmp_path, monkeypatch, data, fix):
    monkeypatch.setattr(viewer.subprocess, "run", lambda *a, **k: pytest.fail("the viewer was started"))
    path = tmp_path / "run.rrd"
    path.write_bytes(data)
    fails(capsys, ["view", str(path)], str(path), fix)
    fails(capsys, ["view", str(tmp_path)], str(path), fix)  # the run folder
    fails(capsys, ["view", str(path), "--print-command"], str(path), fix)


def test_view_of_a_missing_recording_and_of_a_sweep_folder(capsys, tmp_path):
    fails(capsys, ["view", str(tmp_path / "none")], str(tmp_path / "none"), "no recording there")
    (tmp_path / "sweep.json").write_text("{}")
    fails(capsys, ["view", str(tmp_path)], str(tmp_path), "a comparison's folder; view one of its runs")


def test_a_recording_that_is_not_rrd_is_refused_by_the_reader_too(tmp_path):
    from ics_lab.display.read import Recording

    path = tmp_path / "x.rrd"
    path.write_bytes(b"\x00" * 64)
    with pytest.raises(FileFormatError, match=r"not a rerun recording"):
        Recording(path)


def test_view_without_a_display_says_how_to_view_elsewhere(capsys, recorded, monkeypatch):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setattr(viewer.subprocess, "run", lambda *a, **k: pytest.fail("the viewer was started"))
    rrd = recorded / "run.rrd"
    line = fails(capsys, ["view", str(recorded)], str(rrd), "no display here to open the viewer on (neither DISPLAY "
                 "nor WAYLAND_DISPLAY is set", f"run `rerun {rrd.name}` there",
                 f"ics-lab view {recorded} --web")
    assert line.startswith(f"ics-lab: error: {rrd}: ")


def test_view_web_options_are_checked(capsys, recorded):
    fails(capsys, ["view", str(recorded), "--port", "9090"], "--port needs --web")
    fails(capsys, ["view", str(recorded), "--web", "--bind", "0.0.0.0"], "--bind with --web: the web viewer serves on "
          "127.0.0.1 only")
    fails(capsys, ["view", str(recorded), "--web", "--port", "70000"], "--port 70000 is not a port number")


def test_a_viewer_that_fails_is_an_error(capsys, tmp_path, recorded, monkeypatch):
    monkeypatch.setenv("DISPLAY", ":0")
    fake = tmp_path / "rerun"
    fake.write_text("#!/bin/sh\n[ \"$1\" = analytics ] && exit 0\necho \"$RERUN_ANALYTICS $*\" > \"$0.args\"\nexit 3\n")
    fake.chmod(0o755)
    monkeypatch.setattr(viewer, "rerun_binary", lambda: str(fake))
    capsys.readouterr()
    assert cli.main(["view", str(recorded)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    rrd = recorded / "run.rrd"
    assert err[0] == (f"opening {rrd} in the rerun viewer; its gRPC server listens on 127.0.0.1 (rerun's default port "
                      "9876): only this machine can connect; --bind 0.0.0.0 lets other machines")
    assert len(err) == 2 and err[1].startswith(f"ics-lab: error: {rrd}: the rerun viewer exited with status 3")
    assert (tmp_path / "rerun.args").read_text() == f"0 {rrd} --bind 127.0.0.1\n"


# -- who can connect to the viewer ------------------------------------------------------------

def test_view_binds_the_viewer_to_localhost_unless_asked(capsys, recorded):
    rrd = recorded / "run.rrd"
    capsys.readouterr()
    assert cli.main(["view", str(recorded), "--print-command"]) == 0
    assert capsys.readouterr().out.split()[1:] == [str(rrd), "--bind", "127.0.0.1"]
    assert cli.main(["view", str(recorded), "--print-command", "--bind", "0.0.0.0"]) == 0
    assert capsys.readouterr().out.split()[1:] == [str(rrd), "--bind", "0.0.0.0"]
    fails(capsys, ["view", str(recorded), "--bind", "localhost:80"], "--bind 'localhost:80' is not an IP address")


def _listeners(port: int) -> list[tuple[str, str]]:
    """Sockets listening on ``port``, as (/proc/net file, hex address): 127.0.0.1 is 0100007F."""
    found = []
    for name in ("tcp", "tcp6"):
        table = Path("/proc/net") / name
        for row in table.read_text().splitlines()[1:] if table.exists() else []:
            local, state = row.split()[1], row.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:
                found.append((name, address))
    return found


def _listening_with(args: list[str], tmp_path: Path) -> list[tuple[str, str]]:
    """Where rerun's server listens when started headless (saving what it receives) with ``args``."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    proc = subprocess.Popen([viewer.rerun_binary(), "--save", str(tmp_path / "received.rrd"), *args,
                             "--port", str(port)], env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)  # its own group: the launcher script and the binary it starts
    try:
        deadline = time.monotonic() + 30
        while not _listeners(port):
            assert proc.poll() is None, f"rerun exited with {proc.returncode}: {proc.stderr.read().decode()}"
            assert time.monotonic() < deadline, f"nothing listens on port {port}"
            time.sleep(0.05)
        time.sleep(0.2)  # an IPv6 socket opened next to the first would show by now
        return _listeners(port)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads the listening sockets from /proc/net/tcp")
def test_the_viewer_command_makes_rerun_listen_on_localhost_only(capsys, recorded, tmp_path):
    """The flags of the viewer command, given to the real rerun (headless, in its --save mode,
    which serves gRPC as the viewer does): it listens on 127.0.0.1 only; told 0.0.0.0, everywhere
    (rerun's own default was every interface up to 0.46, and is localhost since 0.47: the
    command names the address either way)."""
    capsys.readouterr()
    assert cli.main(["view", str(recorded), "--print-command"]) == 0
    command = capsys.readouterr().out.split()
    flags = command[command.index("--bind"):]
    assert flags == ["--bind", "127.0.0.1"]
    assert _listening_with(flags, tmp_path) == [("tcp", "0100007F")]  # 127.0.0.1, not 0.0.0.0 nor ::
    assert ("tcp", "00000000") in _listening_with(["--bind", "0.0.0.0"], tmp_path)  # the check can tell


# -- options, seeds, teachers, grids, sweep folders -------------------------------------------

# Other modules own these messages; the test holds what every one must do: fail cleanly, naming
# the option and the value that was wrong.
@pytest.mark.parametrize("args,names", [
    (["--seed", "-1"], ["--seed", "-1"]),
    (["--problems", "0"], ["--problems", "0"]),
    (["--option", "max_steps=abc"], ["max_steps", "abc"]),
    (["--option", "max_steps=0"], ["max_steps=0"]),
    (["--option", "bogus=1"], ["bogus"]),
    (["--option", "max_steps"], ["max_steps"]),
    (["--xcs", "N=abc"], ["N", "abc"]),
    (["--xcs", "bogus=1"], ["bogus"]),
    (["--xcs", "beta=5"], ["beta=5"]),
    (["--realtime", "-1"], ["--realtime", "-1"]),
    (["--teacher", "bogus"], ["bogus"]),
    (["--teacher", "noisy:2"], ["noisy", "2"]),
    (["--teacher", "noisy:abc"], ["abc"]),
    (["--teacher", "noisy:rate="], ["rate="]),
    (["--teacher", ""], ["--teacher"]),
    (["--teacher", "oracle,none"], ["--teacher"]),
    (["--teacher", "robot5=oracle"], ["robot5"]),
])
def test_bad_options_of_a_run(capsys, previous, args, names):
    fails(capsys, run_woods2(previous, *args), *names)
    untouched(previous)


@pytest.mark.parametrize("grid,names", [
    ("bogus=1,2", ["--grid", "bogus"]),
    ("task.max_steps", ["--grid", "task.max_steps"]),
    ("task.max_steps=", ["--grid", "task.max_steps="]),
    ("task.max_steps=a,b", ["--grid", "task.max_steps=a"]),
    ("task.max_steps=5,5", ["--grid", "task.max_steps=5,5"]),
    ("xcs.N=-5", ["--grid", "N=-5"]),
])
def test_bad_grid(capsys, tmp_path, grid, names):
    out = tmp_path / "cmp"
    fails(capsys, ["compare", "woods2", "--teachers", "none", "--seeds", "1", "--problems", "1", "--grid", grid,
                   "--out", str(out)], *names)
    assert not out.exists()  # checked before the folder is made


def test_bad_teachers_and_seeds_of_a_comparison(capsys, tmp_path):
    out = tmp_path / "cmp"
    base = ["compare", "woods2", "--problems", "1", "--out", str(out)]
    fails(capsys, [*base, "--teachers", "none,bogus", "--seeds", "1"], "bogus")
    fails(capsys, [*base, "--teachers", "none", "--seeds", "0"], "--seeds", "0")
    fails(capsys, [*base, "--teachers", "none", "--seeds", "-1"], "--seeds", "-1")
    assert not out.exists()  # checked before the folder is made


def test_a_sweep_folder_with_a_corrupt_sweep_json(capsys, tmp_path):
    sweep = tmp_path / "cmp"
    sweep.mkdir()
    (sweep / "sweep.json").write_bytes(b"{not json")
    fails(capsys, ["compare", "woods2", "--teachers", "none", "--seeds", "1", "--problems", "1", "--out", str(sweep)],
          str(sweep / "sweep.json"))
    assert (sweep / "sweep.json").read_bytes() == b"{not json"
    assert sorted(p.name for p in sweep.iterdir()) == ["sweep.json"]


# -- coverers: a rule that does not match its input would make the learner cover forever -------

class _NotMatching:
    name = "inverted"

    def cover(self, xcs, state, missing):
        care = (1 << xcs.n_bits) - 1
        return Cover(care, ~state & care, int(missing[0]))

    def suggest(self, xcs, state):
        return None


class _PresentAction(RandomCovering):
    name = "repeater"

    def cover(self, xcs, state, missing):
        cover = super().cover(xcs, state, missing)
        present = [a for a in range(xcs.n_actions) if a not in set(missing.tolist())]
        return Cover(cover.care, cover.value, present[0] if present else cover.action)


def test_a_coverer_whose_rule_does_not_match_is_an_error_naming_it():
    xcs = XCS(XCSConfig(N=100), n_actions=2, seed=0, coverer=_NotMatching())
    with pytest.raises(UsageError, match=r"coverer 'inverted' made a rule that does not match the input it covers"):
        xcs.act(np.array([0, 1, 0, 1]), explore=True)


def test_a_coverer_that_covers_a_present_action_is_an_error_naming_it():
    xcs = XCS(XCSConfig(N=100, theta_mna=2), n_actions=2, seed=0, coverer=_PresentAction())
    with pytest.raises(UsageError, match=r"coverer 'repeater' made a rule for action 0, which the match set already "
                                         r"has .*missing actions \[1\]"):
        xcs.act(np.array([0, 1, 0, 1]), explore=True)


def test_a_coverer_outside_the_input_bits_and_a_bad_suggestion_are_errors():
    class Wide(RandomCovering):
        name = "x"

        def cover(self, xcs, state, missing):
            return Cover(0b110000, 0, int(missing[0]))

    xcs = XCS(XCSConfig(N=100), n_actions=2, n_bits=4, seed=0, coverer=Wide())
    with pytest.raises(UsageError, match=r"coverer 'x' made a condition outside the input's 4 bits"):
        xcs.act(np.array([1, 0, 1, 0]), explore=True)

    class Suggests(RandomCovering):
        name = "s"

        def suggest(self, xcs, state):
            return 7

    xcs = XCS(XCSConfig(N=100), n_actions=2, n_bits=4, seed=0, coverer=Suggests())
    with pytest.raises(UsageError, match=r"coverer 's' suggested action 7; suggest one of 0..1 or None"):
        xcs.act(np.array([1, 0, 1, 0]), explore=False, learn=False)  # nothing matches, no covering: it is asked


def test_similarity_covering_rules_always_match_their_input():
    rng = np.random.default_rng(1)
    xcs = XCS(XCSConfig(N=200, theta_mna=1), n_actions=3, n_bits=8, seed=0, coverer=SimilarityCovering())
    for _ in range(400):  # covers through its own checks while learning
        xcs.act(rng.integers(0, 2, 8), explore=True)
        xcs.reward(float(rng.random() * 1000), terminal=True)
    similar, parents = SimilarityCovering(), {(c, a) for c, _, a in filter(None, xcs.pop.keys)}
    for state in range(256):  # where nothing matches: the nearest rule, generalised to match the input
        cover = similar.cover(xcs, state, np.arange(3))
        assert (state ^ cover.value) & cover.care == 0 and cover.value == state & cover.care
        assert (cover.care, cover.action) in parents


def test_mujoco_imported_first_without_a_backend_is_a_clear_error():
    """mujoco picks its OpenGL backend when imported: first, and without MUJOCO_GL, it took a
    windowed one, and the camera's failure says why and what to do (not a bare gladLoadGL)."""
    script = ("import mujoco\n"
              "from ics_lab.errors import SetupError\n"
              "from ics_lab.runs.run import RunSpec, run\n"
              "try:\n"
              "    run(RunSpec('wall_follow', problems=1, task_options={'encoder': 'ir+camera', 'episode_steps': 3}))\n"
              "except SetupError as exc:\n"
              "    print(exc)\n")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120)
    assert "mujoco was imported before ics_lab without MUJOCO_GL set" in proc.stdout, (proc.stdout, proc.stderr)
    assert "import ics_lab (or ics_lab.sim) before mujoco, or set MUJOCO_GL=egl" in proc.stdout


# -- the readers of evaluate, agree, population and reproduce ----------------------------------


def test_evaluate_agree_and_population_refuse_bad_policies_and_unfinished_runs(capsys, tmp_path, recorded):
    text = tmp_path / "policy.npz"
    text.write_text("not a population")
    fails(capsys, ["evaluate", "woods2", "--policy", str(text)], str(text))
    fails(capsys, ["agree", "woods2", str(recorded), str(text)], str(text))
    fails(capsys, ["agree", "woods2", str(recorded)], "agree needs two or more populations")
    fails(capsys, ["evaluate", "woods2", "--policy", "orakle"], "orakle")
    fails(capsys, ["evaluate", "woods2", "--policy", "random", "--episodes", "0"], "--episodes 0")
    unfinished = tmp_path / "unfinished"  # a run killed after its table: its populations may be another run's
    unfinished.mkdir()
    for name in ("results.parquet", "population.npz"):
        (unfinished / name).write_bytes((recorded / name).read_bytes())
    for argv in (["evaluate", "woods2", "--policy", str(unfinished)], ["agree", "woods2", str(unfinished), str(recorded)],
                 ["population", str(unfinished)]):
        fails(capsys, argv, str(unfinished), "a run that did not finish")
    fails(capsys, ["population", str(recorded), "--limit", "-1"], "--limit -1")


def test_reproduce_refuses_bad_output_folders_and_options(capsys, tmp_path, previous):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    fails(capsys, ["reproduce", "--out", str(blocker), "--problems", "2", "--seeds", "1"], str(blocker),
          "not a folder")
    fails(capsys, ["reproduce", "--out", str(previous), "--problems", "2", "--seeds", "1"], str(previous))
    assert (previous / "results.csv").read_text() == "earlier results\n"
    fails(capsys, ["reproduce", "wall_follow", "--out", str(tmp_path / "r")], "the paper's experiment is on woods2")
    fails(capsys, ["reproduce", "--out", str(tmp_path / "r"), "--seeds", "0"], "--seeds 0")
    assert not (tmp_path / "r").exists()


def test_a_run_that_fails_before_writing_leaves_no_folder(capsys, tmp_path):
    """The keyboard teacher finds no terminal when the run opens its teachers, after the
    folder was locked: the folder the run made goes again, as nothing was written into it."""
    out = tmp_path / "kb"
    fails(capsys, ["run", "wall_follow", "--teacher", "keyboard", "--problems", "1", "--out", str(out)],
          "--teacher keyboard", "standard input is not one")
    assert not out.exists()
