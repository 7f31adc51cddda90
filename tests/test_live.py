"""Live streaming (--live) and real-time pacing (--realtime), headless.

A stream sent to a URL is received by rerun's own CLI running as a headless server
(``rerun --save F --bind 127.0.0.1 --port P``), a served stream (--live serve) by rerun's
CLI as a headless client (``rerun --connect URL --save F``); both write what they receive
to an .rrd file that is read back here. No display, no network beyond 127.0.0.1, and no
upper bounds on times: pacing is checked with a fake clock, and on the wall clock only
as a lower bound.
"""

from __future__ import annotations

import json
import math
import os
import re
import select
import signal
import socket
import subprocess
import sys
import time
import types
import warnings
from collections import defaultdict
from pathlib import Path

import pytest

import ics_lab.display.rerun as rerun_recorder
from ics_lab.cli.report import pacer_text
from ics_lab.display.read import Recording
from ics_lab.errors import ConfigError, IcsLabError
from ics_lab.runs import run as run_module
from ics_lab.runs.driver import Pacer
from ics_lab.runs.run import RunSpec, run

from commands import command  # tests/commands.py

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "RERUN_ANALYTICS": "0"}
TWO_ROBOTS = ("wall_follow", "--option", "robots=2", "--teacher", "wall_follower,none",
              "--option", "episode_steps=30", "--problems", "1", "--quiet")
STEPS = 60  # per robot: one explore and one exploit problem of 30 steps
DT = 0.1  # wall_follow's control step (10 Hz)
PER_STEP = ("rules/match_set", "rules/prediction_array", "decision", "bits")  # under /{robot}
PER_STEP_WORLD = ("world/{robot}", "world/path/{robot}", "world/ir/{robot}", "world/ir_hits/{robot}",
                  "plots/reward/{robot}")


def rerun_binary() -> str:
    """rerun's CLI binary itself. The venv's ``rerun`` is a Python script that runs it with
    subprocess.call: a signal sent to that script alone reaches the binary as a SIGKILL
    (after 0.25 s), or not at all (SIGTERM)."""
    try:
        import rerun_cli

        binary = Path(rerun_cli.__file__).parent / "rerun"
        if binary.is_file():
            return str(binary)
    except ImportError:
        pass
    return str(Path(sys.executable).parent / "rerun")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def wait_listening(port: int, proc: subprocess.Popen, seconds: float = 30.0) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"rerun exited with {proc.returncode} before listening"
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            return
        except OSError:
            time.sleep(0.02)
    raise AssertionError(f"nothing listens on port {port} after {seconds} s")


def stop(proc: subprocess.Popen) -> None:
    """Stop a rerun process as Ctrl-C does. rerun --save writes every message as it
    arrives and dies at once on SIGINT (as on SIGTERM), so nothing is lost, but the file
    has no footer (rerun.chunk.RrdReader(...).store() and Recording refuse it; stream()
    reads it)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def recordings(path: Path) -> dict[str, Recording]:
    """Every recording in an .rrd file, by recording id, read with RrdReader.stream() (a
    file a server is still writing, or one without a footer, reads up to its last complete
    message), as Recording objects (rows, values)."""
    if not path.is_file():
        return {}
    rr = rerun_recorder.import_rerun()
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "RRD file has no footer": expected of a streamed file
        try:
            reader = rr.chunk.RrdReader(str(path))
            for entry in reader.recordings():
                rec = Recording.__new__(Recording)
                rec.rows, rec._batches = defaultdict(int), defaultdict(list)
                for chunk in reader.stream(store=entry).to_chunks():
                    rec.rows[chunk.entity_path] += chunk.num_rows
                    rec._batches[chunk.entity_path].append(chunk.to_record_batch())
                out[entry.recording_id] = rec
        except Exception:  # noqa: BLE001 - a file whose first message is not complete yet
            return {}
    return out


def per_step_entities(robots=("robot0", "robot1")) -> list[str]:
    return [f"/{robot}/{e}" for robot in robots for e in PER_STEP] + \
           ["/" + e.format(robot=robot) for robot in robots for e in PER_STEP_WORLD]


def steps_per_robot(out: Path) -> dict[str, int]:
    import pyarrow.parquet as pq

    table = pq.read_table(out / "results.parquet").to_pydict()
    steps: dict[str, int] = defaultdict(int)
    for robot, n in zip(table["robot"], table["steps"]):
        steps[robot] += n
    return dict(steps)


def cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ics_lab.cli", "run", *args], env=ENV, capture_output=True,
                          text=True, timeout=120, **kwargs)


# -- a stream sent to a viewer's URL, received by a headless rerun ------------------------

@pytest.fixture(scope="module")
def streamed(tmp_path_factory):
    """Two runs of two robots streamed to one headless receiver: A with --realtime 4 (the
    file watched while it runs), B with --record too, given the viewer as localhost."""
    tmp = tmp_path_factory.mktemp("live")
    port, received = free_port(), tmp / "received.rrd"
    with open(tmp / "rerun.log", "wb") as log:
        server = subprocess.Popen([rerun_binary(), "--save", str(received), "--bind", "127.0.0.1", "--port",
                                   str(port)], env=ENV, stdout=log, stderr=log)
    try:
        wait_listening(port, server)
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        started = time.perf_counter()
        with open(tmp / "a.out", "w") as stdout, open(tmp / "a.err", "w") as stderr:  # files: never a full pipe
            a = subprocess.Popen([sys.executable, "-m", "ics_lab.cli", "run", *TWO_ROBOTS, "--out", str(tmp / "a"),
                                  "--live", url, "--realtime", "4"], env=ENV, stdout=stdout, stderr=stderr)
        seen = []  # robot1's decisions in the receiver's file, while A runs
        while a.poll() is None:
            recs = list(recordings(received).values())
            seen.append(recs[0].rows["/robot1/decision"] if recs else 0)
            time.sleep(0.05)
        a_seconds = time.perf_counter() - started
        a_out, a_err = (tmp / "a.out").read_text(), (tmp / "a.err").read_text()
        assert a.returncode == 0, a_err
        b = cli(*TWO_ROBOTS, "--out", str(tmp / "b"), "--live", url.replace("127.0.0.1", "localhost"), "--record",
                "--seed", "1")
        assert b.returncode == 0, b.stderr
        # The runs have sent everything; give the receiver time to write it.
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            recs = recordings(received)
            if len(recs) == 2 and all(r.rows["/world/robot1"] == STEPS for r in recs.values()):
                break
            time.sleep(0.1)
    finally:
        stop(server)
    return types.SimpleNamespace(tmp=tmp, url=url, received=received, recordings=recordings(received),
                                 a=(a_out, a_err, a_seconds), b=b, seen=seen)


@pytest.mark.slow  # a headless rerun receives live runs
def test_a_stream_to_a_url_holds_both_robots_every_step(streamed):
    assert streamed.a[1].splitlines()[0] == f"streaming live to {streamed.url}"
    assert streamed.b.stderr.splitlines()[0] == f"streaming live to {streamed.url}"  # to the address checked
    recs = streamed.recordings
    assert len(recs) == 2  # one per run
    for out in ("a", "b"):
        assert steps_per_robot(streamed.tmp / out) == {"robot0": STEPS, "robot1": STEPS}
    for rec in recs.values():
        for entity in per_step_entities():
            assert rec.rows[entity] == STEPS, entity
        for static in ("/world/walls", "/robot0/bit_names", "/robot1/bit_names", "/world/robot1/body", "/run"):
            assert rec.rows[static] == 1, static
        # a camera frame every 20 steps of the run (the default interval): at its steps 20, 40 and 60
        assert rec.rows["/robot0/camera"] == rec.rows["/robot1/camera"] == STEPS // 20 == 3
        assert rec.values("/robot1/camera", "Image:format")[0][0]["width"] == 64
        for mode in ("explore", "exploit"):
            assert len(rec.values(f"/plots/{mode}/robot1/steps", "Scalars:scalars")) == 1
    assert not (streamed.tmp / "a" / "run.rrd").exists()  # --live alone writes no file


@pytest.mark.slow  # a headless rerun receives live runs
def test_live_and_record_write_the_same_steps(streamed):
    """One recorder, two sinks: run.rrd and the stream hold the same rows, in the same order."""
    file = Recording(streamed.tmp / "b" / "run.rrd")
    rr = rerun_recorder.import_rerun()
    recording_id = rr.chunk.RrdReader(str(streamed.tmp / "b" / "run.rrd")).recordings()[0].recording_id
    live = streamed.recordings[recording_id]
    for entity in per_step_entities():
        assert file.rows[entity] == live.rows[entity] == STEPS, entity
    for robot in ("robot0", "robot1"):
        decisions = file.values(f"/{robot}/decision", "TextLog:text")
        assert live.values(f"/{robot}/decision", "TextLog:text") == decisions and len(decisions) == STEPS
        assert live.values(f"/{robot}/rules/match_set", "numerosity") == \
            file.values(f"/{robot}/rules/match_set", "numerosity")
    assert "run.rrd (ics-lab view" in streamed.b.stdout


@pytest.mark.slow  # a headless rerun receives live runs
def test_steps_arrive_while_the_run_goes(streamed):
    """The receiver's file held some of run A's steps, not none and not all, while A was still
    running (A is paced: at least 1.5 s for 60 steps, against sends every LIVE_SECONDS)."""
    seen = streamed.seen
    assert seen == sorted(seen)
    assert any(0 < n < STEPS for n in seen), seen


@pytest.mark.slow  # a headless rerun receives live runs
def test_realtime_run_takes_at_least_simulated_time_over_the_factor(streamed):
    out, err, seconds = streamed.a
    simulated = STEPS * DT  # the robots step together: 60 steps of 0.1 s
    meta = json.loads((streamed.tmp / "a" / "run.json").read_text())
    assert meta["seconds"] >= simulated / 4 - 1e-3  # the loop alone (run.json rounds to ms)
    assert seconds >= simulated / 4
    figures = meta["realtime"]
    assert figures["factor"] == 4.0 and set(figures) == {"factor", "lag_mean_s", "lag_max_s", "late_steps"}
    assert 0 <= figures["lag_mean_s"] <= figures["lag_max_s"] and 0 <= figures["late_steps"] <= STEPS
    match = re.search(rf"real time x4: {STEPS} steps, (\d+) late; lag behind the wall clock mean ([\d.]+) ms, "
                      r"max ([\d.]+) ms", out)
    assert match, out
    # what the run printed is what run.json keeps (the exact figures are checked on a fake clock
    # in test_the_lag_figures_of_a_run_are_the_ones_its_steps_had)
    assert int(match.group(1)) == figures["late_steps"]
    assert match.group(2) == f"{1000 * figures['lag_mean_s']:.2f}" and match.group(3) == f"{1000 * figures['lag_max_s']:.1f}"
    # the mean is over all steps, of lags no larger than the largest, and only late steps lag
    assert figures["lag_mean_s"] * STEPS <= figures["late_steps"] * figures["lag_max_s"] + 1e-12
    assert (figures["late_steps"] == 0) == (figures["lag_max_s"] == 0.0)


@pytest.mark.slow  # a headless rerun receives a live run and is killed
def test_a_viewer_that_goes_away_mid_run_costs_the_stream_only(tmp_path):
    """The receiver is killed once the first steps have arrived: the run goes on to the end,
    writes its results and its complete run.rrd, and says the stream was cut."""
    port, received = free_port(), tmp_path / "received.rrd"
    server = subprocess.Popen([rerun_binary(), "--save", str(received), "--bind", "127.0.0.1", "--port", str(port)],
                              env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    run_proc = None
    try:
        wait_listening(port, server)
        with open(tmp_path / "run.err", "w") as stderr:
            run_proc = subprocess.Popen([sys.executable, "-m", "ics_lab.cli", "run", *TWO_ROBOTS, "--out",
                                         str(tmp_path / "out"), "--live", url, "--record", "--realtime", "4"],
                                        env=ENV, stdout=subprocess.DEVNULL, stderr=stderr)
        arrived = 0
        while run_proc.poll() is None and not arrived:
            recs = list(recordings(received).values())
            arrived = recs[0].rows["/robot0/decision"] if recs else 0
            time.sleep(0.02)
        server.kill()
        run_proc.wait(timeout=120)
        err = (tmp_path / "run.err").read_text()
    finally:
        for proc in (server, run_proc):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
    assert 0 < arrived < STEPS
    assert run_proc.returncode == 0, err
    assert f"ics-lab: warning: --live {url}: the stream was cut (" in err and "Traceback" not in err
    assert steps_per_robot(tmp_path / "out") == {"robot0": STEPS, "robot1": STEPS}
    rec = Recording(tmp_path / "out" / "run.rrd")
    for entity in per_step_entities():
        assert rec.rows[entity] == STEPS, entity


# -- sending while the run goes: the flushes on a fake clock ---------------------------------

def test_live_flushes_every_live_seconds_not_more_often(tmp_path, monkeypatch):
    """Streaming live, what is buffered is sent once LIVE_SECONDS have passed, with far fewer
    than FLUSH_STEPS steps buffered; written to a file only, it is sent at the end."""
    assert 0 < rerun_recorder.LIVE_SECONDS <= 0.2  # "within a fraction of a second"
    clock = types.SimpleNamespace(now=0.0)
    monkeypatch.setattr(rerun_recorder, "time", types.SimpleNamespace(perf_counter=lambda: clock.now))
    monkeypatch.setattr(rerun_recorder, "LIVE_SECONDS", 0.125)
    rewards, flush = rerun_recorder.RerunRecorder.rewards, rerun_recorder.RerunRecorder._flush
    flushes: list[tuple[float, dict[int, int]]] = []

    def timed_rewards(self, values):
        clock.now += 1 / 32  # every step takes 1/32 s: LIVE_SECONDS is 4 steps (exact in binary)
        rewards(self, values)

    def counted_flush(self):
        flushes.append((clock.now, {robot: c.n for robot, c in self._columns.items()}))
        flush(self)

    monkeypatch.setattr(rerun_recorder.RerunRecorder, "rewards", timed_rewards)
    monkeypatch.setattr(rerun_recorder.RerunRecorder, "_flush", counted_flush)
    spec = RunSpec("wall_follow", "wall_follower+none", problems=1, task_options={"robots": 2, "episode_steps": 10})
    run(spec, None, live=f"serve:{free_port()}")  # a served stream nobody watches
    steps = 20  # per robot
    assert flushes[:-1] == [(k / 8, {0: 4, 1: 4}) for k in range(1, steps // 4 + 1)]
    assert flushes[-1] == (steps / 32, {})  # close: nothing left
    assert all(n < rerun_recorder.FLUSH_STEPS for _, sent in flushes for n in sent.values())

    flushes.clear()
    run(spec, tmp_path / "file", record=True)  # no stream: one flush at the end
    assert flushes == [(2 * steps / 32, {0: steps, 1: steps})]
    assert Recording(tmp_path / "file" / "run.rrd").rows["/robot1/decision"] == steps


# -- --live serve ------------------------------------------------------------------------------

def _listeners(port: int) -> list[tuple[str, str]]:
    """Sockets listening on ``port``, as (/proc/net file, hex address): 127.0.0.1 is 0100007F."""
    found = []
    for name in ("tcp", "tcp6"):
        table = Path("/proc/net") / name
        if not table.exists():
            continue
        for line in table.read_text().splitlines()[1:]:
            fields = line.split()
            address, hex_port = fields[1].rsplit(":", 1)
            if fields[3] == "0A" and int(hex_port, 16) == port:  # 0A: LISTEN
                found.append((name, address))
    return found


def _read_line(stream, seconds: float) -> str:
    deadline = time.monotonic() + seconds
    line = b""
    while not line.endswith(b"\n"):
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([stream], [], [], left)[0]:
            raise AssertionError(f"no line on stderr within {seconds} s (got {line!r})")
        byte = os.read(stream.fileno(), 1)
        if not byte:
            break
        line += byte
    return line.decode()


@pytest.mark.slow  # a live run serves a headless rerun
@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads the listening sockets from /proc/net/tcp")
def test_serve_listens_on_localhost_only_and_a_viewer_gets_every_step(tmp_path):
    run_proc = subprocess.Popen([sys.executable, "-m", "ics_lab.cli", "run", *TWO_ROBOTS, "--out",
                                 str(tmp_path / "out"), "--live", "serve", "--realtime", "4"], env=ENV,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    viewer = None
    try:
        line = _read_line(run_proc.stderr, 60)
        match = re.fullmatch(r"streaming live to (rerun\+http://127\.0\.0\.1:(\d+)/proxy) \(point a viewer at it: "
                             r"rerun --connect (\S+) --bind 127\.0\.0\.1; it serves until the run ends\)\n", line)
        assert match and match.group(3) == match.group(1), line
        url, port = match.group(1), int(match.group(2))
        assert _listeners(port) == [("tcp", "0100007F")]  # 127.0.0.1, not 0.0.0.0 nor ::
        # A headless viewer: receives the served stream, saves it, and stops when it ends.
        saved = tmp_path / "viewer.rrd"
        viewer = subprocess.Popen([rerun_binary(), "--connect", url, "--bind", "127.0.0.1", "--save", str(saved)],
                                  env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        out, err = run_proc.communicate(timeout=120)
        assert run_proc.returncode == 0, err.decode()
        try:
            viewer.wait(timeout=30)
        except subprocess.TimeoutExpired:
            stop(viewer)
        assert viewer.returncode == 0, viewer.stderr.read().decode()
    finally:
        for proc in (run_proc, viewer):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
    rec = Recording(saved)  # the viewer stopped cleanly: a complete file
    for entity in per_step_entities():
        assert rec.rows[entity] == STEPS, entity
    assert b"real time x4" in out


def test_serve_on_a_port_another_program_holds_is_a_clear_error(tmp_path, monkeypatch):
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        port = holder.getsockname()[1]
        proc = cli(*TWO_ROBOTS, "--out", str(tmp_path / "out"), "--live", f"serve:{port}")
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.strip() == (f"ics-lab: error: --live serve:{port}: port {port} on 127.0.0.1 is taken by "
                                       "another program; pick another port, or --live serve for a free one")
        assert not any((tmp_path / "out").glob("*"))
        # Taken between the check and rerun's bind: rerun's error, as clearly.
        monkeypatch.setattr(rerun_recorder, "_free_port", lambda wanted=None, live="serve": port)
        with pytest.raises(IcsLabError, match=rf"--live serve:{port}: cannot stream there \(.*{port}.*\); pick "
                                              r"another port"):
            rerun_recorder.RerunRecorder(tmp_path / "r" / "run.rrd", live=f"serve:{port}")
        assert not any((tmp_path / "r").glob("*"))  # no temporary file left


def test_a_port_in_time_wait_is_free_to_serve_on():
    """The connections of a finished stream wait out TIME_WAIT on the port; rerun's server
    binds it anyway (SO_REUSEADDR), and so does the check."""
    with socket.socket() as listener:
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        port = listener.getsockname()[1]
        client = socket.create_connection(("127.0.0.1", port))
        accepted, _ = listener.accept()
        accepted.close()  # the server's side closes first: it waits out TIME_WAIT
        client.recv(1)
        client.close()
    assert rerun_recorder._free_port(port) == port


# -- pacing on a fake clock ----------------------------------------------------------------

class FakeTime:
    def __init__(self) -> None:
        self.now = 0.0
        self.sleeps: list[float] = []

    def clock(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        assert seconds > 0
        self.sleeps.append(seconds)
        self.now += seconds


@pytest.mark.parametrize("factor", [1, 0.5, 4])
def test_pacer_sleeps_add_up_to_simulated_time_over_the_factor(factor):
    fake = FakeTime()
    pacer = Pacer(factor, clock=fake.clock, sleep=fake.sleep)
    dt, n = 0.125, 40
    pacer.pause()
    for _ in range(n):
        fake.now += 1 / 1024  # a quick step
        pacer.wait(dt)
    assert sum(fake.sleeps) + n / 1024 == fake.now == n * dt / factor  # every step, the first too
    assert pacer.steps == n and pacer.late_steps == 0 and pacer.lag_sum == pacer.lag_max == 0.0
    assert pacer_text(pacer) == (f"real time x{factor:g}: {n} steps, 0 late; lag behind the wall clock mean "
                               "0.00 ms, max 0.0 ms")


def test_a_slow_step_shows_as_lag_and_the_loop_catches_up():
    fake = FakeTime()
    pacer = Pacer(1.0, clock=fake.clock, sleep=fake.sleep)
    pacer.pause()
    for step in range(1, 9):
        if step == 3:
            fake.now += 0.5  # due at 0.375: ready 0.375 s late
        pacer.wait(0.125)
    # late by 0.375, then 0.25 and 0.125 while catching up (no sleeps), then on time again
    assert pacer.late_steps == 3 and pacer.lag_max == 0.375 and pacer.lag_sum == 0.75
    assert fake.now == 8 * 0.125  # back on schedule
    assert len(fake.sleeps) == 4  # steps 1, 2, 7, 8 (step 6 is ready exactly when due)
    assert pacer_text(pacer) == ("real time x1: 8 steps, 3 late; lag behind the wall clock mean 93.75 ms, "
                               "max 375.0 ms")


def test_pause_restarts_the_schedule():
    fake = FakeTime()
    pacer = Pacer(2.0, clock=fake.clock, sleep=fake.sleep)
    pacer.pause()
    for _ in range(4):
        pacer.wait(0.25)
    fake.now += 10.0  # between problems: a reset, an evaluation, a pause
    pacer.pause()
    fake.sleeps.clear()
    start = fake.now
    for _ in range(4):
        pacer.wait(0.25)
    assert fake.sleeps == [0.125] * 4 and fake.now == start + 0.5 and pacer.late_steps == 0
    # without pause() the gap would count as lag, and the loop would race to catch up
    fake.now += 10.0
    pacer.wait(0.25)
    assert pacer.late_steps == 1 and pacer.lag_max == 10.0 - 0.125


def test_pacer_without_pause_starts_with_its_first_step():
    fake = FakeTime()
    pacer = Pacer(1.0, clock=fake.clock, sleep=fake.sleep)
    pacer.wait(0.5)  # due as it is ready
    pacer.wait(0.5)
    assert fake.sleeps == [0.5] and pacer.late_steps == 0


@pytest.mark.parametrize("factor", [0, -1, math.nan, math.inf])
def test_pacer_refuses_a_bad_factor(factor):
    with pytest.raises(ConfigError, match="--realtime .*give a finite speed factor > 0"):
        Pacer(factor)


def test_the_driver_paces_every_step_of_every_problem(monkeypatch):
    fake = FakeTime()
    pacers = []

    def fake_pacer(factor):
        pacers.append(Pacer(factor, clock=fake.clock, sleep=fake.sleep))
        return pacers[-1]

    monkeypatch.setattr(run_module, "Pacer", fake_pacer)
    result = run(RunSpec("woods2", "oracle", problems=3), realtime=4)  # woods2: one step is 1 s
    steps = sum(result.columns["steps"])
    assert result.pacer is pacers[0] and pacers[0].steps == steps
    assert sum(fake.sleeps) == fake.now == steps / 4  # the loop takes no (fake) time


def test_the_lag_figures_of_a_run_are_the_ones_its_steps_had(tmp_path, monkeypatch):
    """run.json and the summary line keep the lag the loop had: here the first step of the run
    takes 100 (fake) seconds, every other step none. At x4 a step of woods2 (1 s) is due every
    0.25 s, so the k-th step of the first problem is 100 - 0.25 k late, and the later problems,
    each on a schedule of its own, are on time."""
    from ics_lab.plugins import load_task

    fake = FakeTime()
    monkeypatch.setattr(run_module, "Pacer", lambda factor: Pacer(factor, clock=fake.clock, sleep=fake.sleep))
    woods2 = load_task("woods2")
    step = woods2.step
    calls = []

    def slow_first_step(self, actions):
        calls.append(1)
        if len(calls) == 1:
            fake.now += 100.0
        return step(self, actions)

    monkeypatch.setattr(woods2, "step", slow_first_step)
    result = run(RunSpec("woods2", "none", seed=1, problems=3), tmp_path, realtime=4)
    first, total = result.columns["steps"][0], sum(result.columns["steps"])
    assert 1 < first < 400 and total > first  # every step of the first problem is late, and only those
    lags = [100.0 - 0.25 * k for k in range(1, first + 1)]
    figures = json.loads((tmp_path / "run.json").read_text())["realtime"]
    assert figures == {"factor": 4.0, "lag_mean_s": pytest.approx(sum(lags) / total, rel=1e-12),
                       "lag_max_s": 99.75, "late_steps": first}
    assert pacer_text(result.pacer) == (f"real time x4: {total} steps, {first} late; lag behind the wall clock mean "
                                      f"{1000 * sum(lags) / total:.2f} ms, max 99750.0 ms")


# -- bad input through the command line --------------------------------------------------------

def _held(folder: Path) -> dict[str, bytes]:
    """A folder that holds a finished run (as far as the checks go): its files and bytes."""
    folder.mkdir()
    for name, text in (("results.parquet", "old"), ("run.json", "{}\n"), ("results.csv", "old\n")):
        (folder / name).write_text(text)
    return _contents(folder)


def _contents(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.parametrize("args, message", [
    (("--realtime", "0"), r"--realtime 0: give a finite speed factor > 0 \(1: real time"),
    (("--realtime", "abc"), r"--realtime abc: give a finite speed factor > 0"),
    (("--realtime", "inf"), r"--realtime inf: give a finite speed factor > 0"),
    (("--live", "ftp://x"), r"--live ftp://x: give serve, serve:PORT, web \(rerun's web viewer for a browser\), "
                            r"web:PORT, or the URL of a viewer on this machine, rerun\+http://127\.0\.0\.1:PORT/proxy"),
    (("--live", "rerun+http://10.0.0.1:9876/proxy"), r"--live rerun\+http://10\.0\.0\.1:9876/proxy: give serve, "
                                                     r".*streams stay on localhost"),
    (("--live", "serve:99999"), r"--live serve:99999: '99999' is not a port number \(1-65535\)"),
], ids=["realtime-0", "realtime-abc", "realtime-inf", "live-ftp", "live-not-localhost", "live-bad-port"])
def test_bad_realtime_and_live_options_are_one_line_errors_before_anything_is_written(tmp_path, args, message):
    for out, force in ((tmp_path / "new", ()), (tmp_path / "held", ()), (tmp_path / "held", ("--force",))):
        before = _contents(out) if out.exists() else _held(out) if out.name == "held" else None
        proc = command("run", *TWO_ROBOTS, "--out", str(out), *force, *args)
        assert proc.returncode == 2, proc.stderr
        assert re.fullmatch(f"ics-lab: error: {message}.*\n", proc.stderr), proc.stderr
        assert proc.stdout == ""
        assert (_contents(out) if out.exists() else None) == before  # a new folder is not even made


def test_a_live_url_nothing_listens_on_is_refused_and_no_results_are_written(tmp_path):
    url = f"rerun+http://127.0.0.1:{free_port()}/proxy"
    port = url.split(":")[2].split("/")[0]
    fix = f"ics-lab: error: --live {url}: no viewer listens on port {port}; start one with 'rerun --bind " \
          f"127.0.0.1 --port {port}', or use --live serve\n"
    proc = command("run", *TWO_ROBOTS, "--out", str(tmp_path / "new"), "--live", url, "--record")
    assert (proc.returncode, proc.stderr, proc.stdout) == (2, fix, "")
    assert not (tmp_path / "new").exists()  # checked before the folder is claimed
    before = _held(tmp_path / "held")
    proc = command("run", *TWO_ROBOTS, "--out", str(tmp_path / "held"), "--force", "--live", url)
    assert (proc.returncode, proc.stderr) == (2, fix)
    assert _contents(tmp_path / "held") == before  # refused before anything of the old run was replaced
    proc = command("run", *TWO_ROBOTS, "--out", str(tmp_path / "held"), "--live", url)  # without --force: the same
    assert (proc.returncode, proc.stderr) == (2, fix)
    assert _contents(tmp_path / "held") == before
