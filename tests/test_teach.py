"""A person teaches (ics-lab teach): the keyboard through a real pseudo-terminal, the keyboard
and the gamepad through stand-in devices, proximity alarms, teaching sessions as files and
their replay.

No test here is timed: the pseudo-terminal tests wait for what the status line says (with
generous limits that only stop a hung command), and the in-process ones drive a fake clock
that advances with the device's reads, so that "still pressing" is decided the same way at
any speed of the machine.
"""

from __future__ import annotations

import io
import json
import os
import pty
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ics_lab.errors import ConfigError, FileFormatError, IcsLabError
from ics_lab.runs.run import RunSpec, run
from ics_lab.store.populations import load_population
from ics_lab.runs.teach import TeachSettings, _rule_text, teach
from ics_lab.store.teaching_log import read_session
from ics_lab.ics.interactive import InteractiveSession
from ics_lab.plugins import parse_teacher
from ics_lab.teacher import View
from ics_lab.xcs import XCS, XCSConfig
from ics_lab.teachers.keyboard import KeyboardTeacher, parse_keys

from terminal import Pty  # tests/terminal.py

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "RERUN_ANALYTICS": "0"}
ENV.pop("DISPLAY", None)
ENV.pop("WAYLAND_DISPLAY", None)
FORWARD, VEER_LEFT, VEER_RIGHT, SPIN_LEFT, SPIN_RIGHT = range(5)  # wall_follow's actions
SHORT = ["--option", "episode_steps=30"]


# -- stand-in devices -------------------------------------------------------------------------


class FakeTerminal:
    """The keyboard teacher's Terminal: ``script(k)`` gives the bytes of read k; the fake clock
    advances 0.1 s at each read (one step at 10 Hz), so key holding is decided on steps."""

    def __init__(self, script) -> None:
        self.script = script
        self.reads = 0
        self.bells = 0
        self.opened = self.closed = 0

    def clock(self) -> float:
        return 0.1 * self.reads

    def open(self) -> None:
        self.opened += 1

    def read(self) -> bytes:
        self.reads += 1
        return self.script(self.reads)

    def bell(self) -> None:
        self.bells += 1

    def close(self) -> None:
        self.closed += 1


class FakePad:
    """A joystick with pygame's Joystick methods: ``script(k)`` gives the state of poll k as
    (x, y, pressed buttons, hat); y is SDL's (down is +1). Rumbles are counted."""

    def __init__(self, script, can_rumble: bool = True) -> None:
        self.script = script
        self.state = (0.0, 0.0, set(), (0, 0))
        self.polls = 0
        self.rumbles = []
        self.can_rumble = can_rumble
        self.stopped = 0

    def pump(self) -> None:
        self.polls += 1
        self.state = self.script(self.polls)

    def get_name(self) -> str:
        return "stand-in pad"

    def get_numaxes(self) -> int:
        return 4

    def get_axis(self, i: int) -> float:
        return (self.state[0], self.state[1], 0.0, 0.0)[i]

    def get_numbuttons(self) -> int:
        return 10

    def get_button(self, i: int) -> int:
        return int(i in self.state[2])

    def get_numhats(self) -> int:
        return 1

    def get_hat(self, i: int) -> tuple[int, int]:
        return self.state[3]

    def rumble(self, low: float, high: float, duration: int) -> bool:
        self.rumbles.append((low, high, duration))
        return self.can_rumble

    def stop_rumble(self) -> None:
        self.stopped += 1


def teach_with(tmp_path, device, teacher="keyboard", episodes=1, options=None, name="session", **settings):
    spec = RunSpec(task="wall_follow", seed=settings.pop("seed", 0), problems=1,
                   task_options=options or {"episode_steps": 30}, trigger="any", teachings=None, steps_per_teaching=1)
    stream = io.StringIO()
    clock = device.clock if hasattr(device, "clock") else (lambda: 0.1 * device.polls)
    result = teach(spec, tmp_path / name, TeachSettings(teacher=teacher, live=None, realtime=1000.0,
                                                        episodes=episodes, **settings),
                   stream=stream, device=device, clock=clock)
    return result, stream.getvalue(), read_session(result.session_file)


# -- keys -------------------------------------------------------------------------------------


def test_keys_are_parsed_from_terminal_bytes():
    assert parse_keys(b"w\x1b[A\x1b[DD x\x1bOB+\x1b[15~q") == ["w", "up", "left", "d", "space", "x", "down", "+", "q"]


def test_the_keys_drive_the_tasks_actions_by_name():
    from ics_lab.plugins import load_task

    task = load_task("wall_follow")(np.random.default_rng(0), episode_steps=5)
    try:
        keys = KeyboardTeacher(task, np.random.default_rng(0)).drive
        assert keys == {"w": FORWARD, "up": FORWARD, "a": SPIN_LEFT, "left": SPIN_LEFT, "d": SPIN_RIGHT,
                        "right": SPIN_RIGHT, "q": VEER_LEFT, "e": VEER_RIGHT}  # no back, no compass moves
    finally:
        task.close()
    woods = load_task("woods2")(np.random.default_rng(0))
    keys = KeyboardTeacher(woods, np.random.default_rng(0)).drive
    names = woods.robots[0].action_names
    assert {k: names[a] for k, a in keys.items() if len(k) == 1} == {"w": "N", "s": "S", "a": "W", "d": "E", "q": "NW",
                                                                     "e": "NE", "z": "SW", "c": "SE"}


def test_a_key_is_held_until_its_repeats_stop():
    from ics_lab.plugins import load_task

    woods = load_task("woods2")(np.random.default_rng(0))
    teacher = KeyboardTeacher(woods, np.random.default_rng(0), delay=0.5, repeat=0.15)
    now = [0.0]
    sent = {0.0: b"w", 0.45: b"w", 0.5: b"ww", 0.6: b"w", 1.2: b"d", 1.3: b" ", 2.0: b"a"}
    teacher.device = type("T", (), {"read": lambda self: sent.get(round(now[0], 2), b"")})()
    teacher.clock = lambda: now[0]
    held = {}
    for k in range(0, 45):
        now[0] = round(0.05 * k, 2)
        teacher.poll()
        held[now[0]] = teacher.held()
    north, east, west = (woods.robots[0].action_names.index(n) for n in ("N", "E", "W"))
    assert held[0.0] == north and held[0.4] == north  # the first press holds until the repeat delay
    assert held[0.6] == north and held[0.7] == north and held[0.8] is None  # 0.15 s after the last repeat
    assert held[1.2] == east and held[1.3] is None  # space lets go at once
    assert held[2.0] == west and held[1.45] is None


# -- the keyboard through a real pseudo-terminal (tests/terminal.py) -----------------------------


def test_a_person_teaches_at_the_keyboard_in_a_terminal(tmp_path):
    out = tmp_path / "me"
    term = Pty(["wall_follow", "--out", str(out), "--live", "off", "--realtime", "2", *SHORT])
    try:
        term.until(lambda s: s.startswith("[autonomous]"))  # running, nobody pressing
        assert "keys: w/↑ forward" in term.screen.decode()
        status = term.until(lambda s: s.startswith("[teaching]") and "forward by you (taught)" in s
                            and int(re.search(r"teachings (\d+)", s).group(1)) >= 5, keys=b"w")
        assert "last taught:" in status and "-> forward" in status
        taught = int(re.search(r"teachings (\d+)", status).group(1))
        status = term.until(lambda s: s.startswith("[autonomous]"))  # let go: the robot's rules act
        assert "by you" not in status and int(re.search(r"teachings (\d+)", status).group(1)) >= taught
        os.write(term.master, b"x")
        assert term.finish() == 0, term.screen.decode(errors="replace")[-2000:]
    finally:
        term.close()
    screen = term.screen.decode(errors="replace")
    assert "session ended (quit)" in screen and "replay it with --teacher replay:" in screen
    session = read_session(out / "teaching.jsonl")
    assert session.end["reason"] == "quit"
    steps = session.steps
    taught = [s for s in steps if s["mode"] == "teaching"]
    assert len(taught) >= 5
    assert all(s["action"] == FORWARD and s["chosen_by"] == "teacher" for s in taught)  # executed: the step's action
    last = steps.index(taught[-1])
    assert steps[-1]["mode"] == "autonomous" and all(s["mode"] == "autonomous" for s in steps[last + 1:])
    assert all(s["chosen_by"] != "teacher" for s in steps[last + 1:])
    # quitting saved the population, which holds every taught situation's rule
    xcs = load_population(out)
    for s in taught:  # every taught situation has its rule: the fully specific condition, forward
        bits = np.array([int(c) for c in s["bits"]], dtype=np.uint8)
        state, _ = xcs.encode(bits)
        assert xcs.pop.find(xcs.pop.full_mask, state, FORWARD) >= 0, s["bits"]
    meta = json.loads((out / "run.json").read_text())
    assert meta["robots"][0]["teacher"] == "keyboard" and meta["spec"]["teacher"] == "keyboard"
    assert xcs.time >= len(taught)


@pytest.mark.parametrize("stop", ["SIGHUP", "SIGTERM"])
def test_a_hung_up_session_is_saved_and_replays(tmp_path, stop):
    """A dropped ssh connection (SIGHUP) or a kill (SIGTERM) in the middle of teaching, in a
    real pseudo-terminal: the session stops at its next step and saves the session file, the
    population, results and run.json, says so on its last lines, and replays."""
    out = tmp_path / "me"
    term = Pty(["wall_follow", "--out", str(out), "--live", "off", "--realtime", "2", *SHORT])
    try:
        term.until(lambda s: s.startswith("[teaching]") and int(re.search(r"teachings (\d+)", s).group(1)) >= 3,
                   keys=b"w")
        term.proc.send_signal(getattr(signal, stop))
        assert term.finish() == 0, term.screen.decode(errors="replace")[-2000:]
    finally:
        term.close()
    screen = term.screen.decode(errors="replace")
    assert f"session ended (hung up: {stop})" in screen and f"hung up: {stop}: " in screen, screen[-1500:]
    session = read_session(out / "teaching.jsonl")
    assert session.end["reason"] == f"hung up: {stop}" and sum(s["mode"] == "teaching" for s in session.steps) >= 3
    assert not (out / ".teaching.jsonl.partial").exists()
    assert load_population(out).pop.macro_size > 0 and (out / "run.json").is_file()
    replayed = run(RunSpec("wall_follow", f"replay:session={out / 'teaching.jsonl'}", problems=1,
                           task_options={"episode_steps": 30}))
    assert max(replayed.columns["taught_steps"]) > 0  # the saved session teaches a new learner
    again = subprocess.run([sys.executable, "-m", "ics_lab.cli", "run", "wall_follow", "--out", str(out)],
                           capture_output=True, text=True, env=ENV, cwd=ROOT, timeout=120)
    said = f"a teaching session of {len(session.steps)} steps, {len(session.taught())} taught, saved; it ended: " \
           f"hung up: {stop}"
    assert again.returncode == 2 and said in again.stderr and "--force" in again.stderr, again.stderr


class DroppedTerminal(io.StringIO):
    """A status stream whose writes fail after ``after`` of them, as a hung-up terminal's do (EIO)."""

    def __init__(self, after: int) -> None:
        super().__init__()
        self.left = after

    def write(self, text: str) -> int:
        self.left -= 1
        if self.left < 0:
            raise OSError(5, "Input/output error")
        return super().write(text)


def test_a_lost_terminal_ends_the_session_saved(tmp_path):
    spec = RunSpec(task="wall_follow", problems=1, task_options={"episode_steps": 30}, trigger="any",
                   teachings=None, steps_per_teaching=1)
    device = FakeTerminal(zigzag)
    result = teach(spec, tmp_path / "lost", TeachSettings(teacher="keyboard", live=None, realtime=1000.0, episodes=20),
                   stream=DroppedTerminal(after=3), device=device, clock=device.clock)
    assert result.reason == "the terminal was lost" and result.episodes < 20
    session = read_session(result.session_file)
    assert session.end["reason"] == "the terminal was lost" and session.steps
    assert load_population(tmp_path / "lost").pop.macro_size > 0 and (tmp_path / "lost" / "run.json").is_file()


def test_without_a_terminal_the_keyboard_teacher_says_what_it_needs(tmp_path):
    out = tmp_path / "nothing"
    proc = subprocess.run([sys.executable, "-m", "ics_lab.cli", "teach", "wall_follow", "--out", str(out),
                           "--live", "off"], stdin=subprocess.DEVNULL, capture_output=True, text=True, env=ENV,
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert "keyboard reads keys from a terminal" in lines[0] and "standard input is not one" in lines[0]
    assert not out.exists()  # nothing written


def test_without_a_gamepad_the_gamepad_teacher_says_what_it_needs(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "ics_lab.cli", "teach", "wall_follow", "--teacher", "gamepad",
                           "--out", str(tmp_path / "x"), "--live", "off"], stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, env={**ENV, "SDL_JOYSTICK_DRIVER": "dummy"}, cwd=ROOT,
                          timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and ("no gamepad found" in lines[0] or "pip install 'ics-lab[gamepad]'" in lines[0])


@pytest.mark.parametrize("args, words", [
    (["--teacher", "oracle"], "not a person's device"),
    (["--view", "above"], "invalid choice"),
    (["--realtime", "0"], "--realtime 0"),
    (["--robot", "robot7"], "--robot 'robot7'"),
    (["--others", "keyboard", "--option", "robots=2"], "one person teaches one robot"),
    (["--others", "oracle"], "--others 'oracle': the task has one robot (robot0)"),  # not silently ignored
    (["--teacher", "keyboard:delay=-1"], "delay=-1.0 is out of range"),
    (["--viewer", "open", "--live", "serve"], "no display here"),
])
def test_bad_teach_options_are_one_line_errors(tmp_path, args, words):
    master, slave = pty.openpty()  # a terminal, so that only the option is wrong
    try:
        proc = subprocess.run([sys.executable, "-m", "ics_lab.cli", "teach", "wall_follow", "--out",
                               str(tmp_path / "x"), *(["--live", "off"] if "--live" not in args else []), *args],
                              stdin=slave, capture_output=True, text=True, env=ENV, cwd=ROOT, timeout=120)
    finally:
        os.close(slave)
        os.close(master)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in proc.stderr, proc.stderr


def test_the_help_shows_the_teaching_defaults_of_teach(capsys):
    from ics_lab.cli import main

    with pytest.raises(SystemExit):
        main(["teach", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default any: you may step in at any step)" in text and "(default -1: no limit)" in text
    assert "steps of one teaching (default 1)" in text and "(default 50)" not in text


# -- stand-in devices in process --------------------------------------------------------------


def forward_then_go(presses: int):
    """Hold w for ``presses`` reads (a repeat each step), then nothing."""
    return lambda k: b"w" if k <= presses else b""


def test_pressed_steps_are_taught_and_letting_go_is_autonomous(tmp_path):
    device = FakeTerminal(forward_then_go(12))
    result, status, session = teach_with(tmp_path, device, episodes=1)
    assert device.opened == 1 and device.closed == 1  # the device is given back
    modes = [s["mode"] for s in session.steps]
    assert len(modes) == 30 and result.reason == "episodes done"
    # read 1 comes before the first step, read k+1 just before step k: steps 0..11 were driven, and
    # the key, repeating, counts as held 0.15 s (one more read) after its last repeat
    assert modes[:13] == ["teaching"] * 13 and modes[13:] == ["autonomous"] * 17
    assert all(s["action"] == FORWARD for s in session.steps if s["mode"] == "teaching")
    assert result.taught == modes.count("teaching")
    table = __import__("pyarrow.parquet").parquet.read_table(tmp_path / "session" / "results.parquet").to_pydict()
    assert table["taught_steps"] == [modes.count("teaching")] and table["mode"] == ["teach"]
    assert "[teaching]" in status and "[autonomous]" in status and "teachings 1" in status
    assert session.end["taught"] == modes.count("teaching")


def test_the_quit_key_saves_and_learning_can_be_turned_off(tmp_path):
    keys = {3: b"l", 4: b"w", 5: b"w", 6: b"w", 8: b"l", 9: b"d", 10: b"d", 20: b"x"}
    device = FakeTerminal(lambda k: keys.get(k, b""))
    result, status, session = teach_with(tmp_path, device, episodes=0)
    assert result.reason == "quit" and session.end["reason"] == "quit"
    steps = session.steps
    assert len(steps) == 19  # read 20, just before step 19, quits
    off = [s for s in steps if not s["learning"]]
    assert off and all(s["mode"] in ("driving", "autonomous") for s in off)
    assert any(s["mode"] == "driving" and s["action"] == FORWARD and s["chosen_by"] == "person (not taught)"
               for s in off)  # driven, not taught
    assert any(s["mode"] == "teaching" and s["action"] == SPIN_RIGHT for s in steps)
    assert "learning off" in status and (tmp_path / "session" / "population.npz").is_file()
    assert (tmp_path / "session" / "run.json").is_file()
    xcs = load_population(tmp_path / "session")
    assert xcs.pop.macro_size == result.learners[0].pop.macro_size


def test_a_gamepad_stand_in_teaches_with_the_stick_and_quits_with_back(tmp_path):
    def script(k):
        if k <= 8:
            return (0.0, -0.9, set(), (0, 0))  # stick up: forward
        if k <= 12:
            return (0.1, 0.1, set(), (0, 0))  # inside the dead zone: let go
        if k <= 16:
            return (0.9, 0.0, set(), (0, 0))  # right: spin right
        if k == 17:
            return (0.0, 0.0, {7}, (0, 0))  # Start: pause
        if k == 18:
            return (0.0, 0.0, {7}, (0, 0))  # still held: no second command
        if k == 19:
            return (0.0, 0.0, set(), (0, 0))
        if k == 20:
            return (0.0, 0.0, {7}, (0, 0))  # resume
        if k <= 24:
            return (0.0, 0.0, set(), (-1, 1))  # d-pad up-left: veer left
        return (0.0, 0.0, {6}, (0, 0))  # Back: quit

    pad = FakePad(script)
    result, status, session = teach_with(tmp_path, pad, teacher="gamepad:dead_zone=0.3", episodes=0)
    assert result.reason == "quit" and pad.stopped == 1
    modes = [(s["mode"], s["action"]) for s in session.steps]
    assert ("teaching", FORWARD) in modes and ("teaching", SPIN_RIGHT) in modes and ("teaching", VEER_LEFT) in modes
    assert ("autonomous", None) not in modes
    assert any(m == "autonomous" for m, _ in modes[8:12])
    assert "[paused]" in status


# -- proximity alarms ---------------------------------------------------------------------------


def _session_on(task, teacher):
    return InteractiveSession(XCS(XCSConfig(N=100), n_actions=task.robots[0].n_actions, n_bits=task.robots[0].n_bits,
                                  seed=0), teacher, alarm_distance=0.02)


@pytest.mark.parametrize("device", ["keyboard", "gamepad"])
def test_a_planted_obstacle_rings_the_bell_or_rumbles_and_is_an_event(device):
    from ics_lab.plugins import load_task

    task = load_task("wall_follow")(np.random.default_rng(0), episode_steps=5)
    try:
        teacher = parse_teacher(device).build(task, np.random.default_rng(0))
        fake = FakeTerminal(lambda k: b"") if device == "keyboard" else FakePad(lambda k: (0, 0, set(), (0, 0)))
        teacher.device = fake
        session = _session_on(task, teacher)
        session.begin_problem(True)
        ts = task.reset()
        obs = dict(ts.observation[0])
        clear = View(0, obs["bits"], {**obs, "ir": np.full(8, 0.1)}, None, 0)
        session.step(clear)
        assert session.alarm is None and not any("alarm" in e for e in session.events)
        planted = {**obs, "ir": np.array([0.1, 0.1, 0.012, 0.1, 0.1, 0.1, 0.1, 0.1])}  # 1.2 cm ahead, left
        session.reward(0.0, False)
        session.step(View(0, obs["bits"], planted, None, 1))
        assert session.alarm.startswith("proximity alarm: an obstacle 1.2 cm away")
        assert session.alarm in session.events  # what the recorder logs under robot0/events
        told = fake.bells if device == "keyboard" else len(fake.rumbles)
        assert told == 1
    finally:
        task.close()


def test_driving_into_a_wall_rings_the_bell_and_records_the_alarm(tmp_path):
    device = FakeTerminal(lambda k: b"w")  # forward, held all along: into the wall
    result, status, session = teach_with(tmp_path, device, episodes=1, options={"episode_steps": 200}, record=True)
    alarms = [s for s in session.steps if s["alarm"]]
    assert alarms and device.bells == len(alarms)
    assert "ALARM an obstacle" in status
    from ics_lab.display.read import Recording

    events = [v[0] for v in Recording(tmp_path / "session" / "run.rrd").values("/robot0/events", "TextLog:text")]
    assert sum("proximity alarm" in e for e in events) == len(alarms)


def test_a_pad_that_cannot_rumble_is_asked_once():
    from ics_lab.plugins import load_task

    task = load_task("wall_follow")(np.random.default_rng(0), episode_steps=5)
    try:
        teacher = parse_teacher("gamepad").build(task, np.random.default_rng(0))
        teacher.device = pad = FakePad(lambda k: (0, 0, set(), (0, 0)), can_rumble=False)
        teacher.alert("proximity alarm")
        teacher.alert("proximity alarm")
        assert len(pad.rumbles) == 1 and not teacher.rumbles
    finally:
        task.close()


# -- sessions are data, and replay ----------------------------------------------------------------


def zigzag(k):
    """w for a while, then d, then w again: two actions taught, some bits twice."""
    return b"w" if k % 40 < 15 else b"d" if k % 40 < 25 else b""


def test_a_saved_session_replayed_gives_the_same_advice_for_the_same_bits(tmp_path):
    result, _, session = teach_with(tmp_path, FakeTerminal(zigzag), episodes=2, options={"episode_steps": 60})
    taught = session.taught()
    assert len({s["action"] for s in taught}) == 2
    expected = {}
    for s in taught:  # the most taught action in those bits, the first taught on a tie
        counts = expected.setdefault(s["bits"], {})
        counts[s["action"]] = counts.get(s["action"], 0) + 1
    from ics_lab.plugins import load_task

    task = load_task("wall_follow")(np.random.default_rng(5), episode_steps=60)
    try:
        replay = parse_teacher(f"replay:{result.session_file}").build(task, np.random.default_rng(1))
        for s in session.steps:
            bits = np.array([int(c) for c in s["bits"]], dtype=np.uint8)
            advice = replay.advise(View(0, bits, {}, None, 0))
            if s["bits"] in expected:
                counts = expected[s["bits"]]
                best = max(counts.values())
                first = next(t["action"] for t in taught if t["bits"] == s["bits"] and counts[t["action"]] == best)
                assert advice == first
            else:
                assert advice is None
        # a folder serves as well as its file
        again = parse_teacher(f"replay:{tmp_path / 'session'}").build(task, np.random.default_rng(1))
        assert again.advice == replay.advice
    finally:
        task.close()


def test_replay_re_encodes_the_readings_for_other_ir_thresholds(tmp_path):
    result, _, session = teach_with(tmp_path, FakeTerminal(zigzag), episodes=1, options={"episode_steps": 60})
    from ics_lab.plugins import load_task

    task = load_task("wall_follow")(np.random.default_rng(0), episode_steps=60, thresholds="0.03,0.07")
    try:
        replay = parse_teacher(f"replay:{result.session_file}").build(task, np.random.default_rng(0))
        for s in session.taught():
            bits = task.encoder.encode(np.array(s["readings"]["ir"]))
            assert replay.advise(View(0, bits, {}, None, 0)) is not None
        assert len(next(iter(replay.advice))) == 12  # six sensors x two thresholds
    finally:
        task.close()


def test_replay_refuses_a_robot_with_bits_its_readings_do_not_give(tmp_path):
    """memory=turn adds bits that a session's IR readings cannot make again: an error, not a
    teacher that silently never answers."""
    result, _, _ = teach_with(tmp_path, FakeTerminal(zigzag), episodes=1, options={"episode_steps": 60})
    from ics_lab.plugins import load_task

    task = load_task("wall_follow")(np.random.default_rng(0), episode_steps=60, memory="turn")
    try:
        with pytest.raises(ConfigError, match="turned_left, turned_right.*memory=none"):
            parse_teacher(f"replay:{result.session_file}").build(task, np.random.default_rng(0))
    finally:
        task.close()


def test_a_session_replayed_with_the_same_seed_gives_the_same_learner(tmp_path):
    result, _, _ = teach_with(tmp_path, FakeTerminal(zigzag), episodes=1, options={"episode_steps": 60})
    teacher = f"replay:{result.session_file}"
    learners = []
    for k in range(2):
        r = run(RunSpec(task="wall_follow", teacher=teacher, seed=3, problems=2, task_options={"episode_steps": 40}),
                tmp_path / f"replayed{k}")
        learners.append(r)
    a, b = (r.learners[0].population.columns() for r in learners)
    assert learners[0].columns == learners[1].columns
    assert all(np.array_equal(np.asarray(a[c]), np.asarray(b[c])) for c in a)
    assert sum(learners[0].columns["taught_steps"]) > 0  # the session did teach the new learner
    other = run(RunSpec(task="wall_follow", teacher=teacher, seed=4, problems=2, task_options={"episode_steps": 40}))
    assert other.columns["reward"] != learners[0].columns["reward"]


def test_the_same_keys_and_seed_give_the_same_learner(tmp_path):
    results = [teach_with(tmp_path, FakeTerminal(zigzag), episodes=1, name=f"s{k}")[0] for k in range(2)]
    a, b = (r.learners[0].population.columns() for r in results)
    assert all(np.array_equal(np.asarray(a[c]), np.asarray(b[c])) for c in a)


@pytest.mark.parametrize("text, words", [
    ("", "empty"),
    ("not json\n", "not a teaching session"),
    ('{"format": "ics-lab teaching session", "version": 9}\n', "format version 9"),
    ('{"format": "ics-lab teaching session", "version": 1, "task": "wall_follow", "robot": "robot0", '
     '"bits": ["a", "b"], "actions": ["x"]}\n{"mode": "teaching", "bits": "012", "action": 0}\n{}\n', "line 2: bits"),
])
def test_a_bad_session_file_is_an_error_naming_it(tmp_path, text, words):
    path = tmp_path / "teaching.jsonl"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=re.escape(words)) as caught:
        read_session(path)
    assert str(path) in str(caught.value)
    from ics_lab.plugins import load_task

    task = load_task("wall_follow")(np.random.default_rng(0), episode_steps=5)
    try:
        with pytest.raises(ConfigError, match="teacher replay"):
            parse_teacher(f"replay:{path}").build(task, np.random.default_rng(0))
    finally:
        task.close()


def test_replay_refuses_another_task(tmp_path):
    result, _, _ = teach_with(tmp_path, FakeTerminal(zigzag), episodes=1)
    from ics_lab.plugins import load_task

    woods = load_task("woods2")(np.random.default_rng(0))
    with pytest.raises(IcsLabError, match="taught on task 'wall_follow', not 'woods2'"):
        parse_teacher(f"replay:{result.session_file}").build(woods, np.random.default_rng(0))


def test_on_soccer_the_person_teaches_one_robot_and_the_others_follow_their_teachers(tmp_path):
    device = FakeTerminal(lambda k: b"w" if k < 20 else b"s" if k < 30 else b"")
    spec = RunSpec(task="soccer", seed=0, problems=1, task_options={"team_size": 2, "episode_steps": 40},
                   trigger="any", teachings=None, steps_per_teaching=1)
    result = teach(spec, tmp_path / "pitch", TeachSettings(robot="blue_goalkeeper", others="striker", live=None,
                                                           realtime=1000.0, episodes=1),
                   stream=io.StringIO(), device=device, clock=device.clock)
    session = read_session(result.session_file)
    assert session.header["robot"] == "blue_goalkeeper" and session.header["robot_index"] == 1
    names = session.action_names
    taught = [names[s["action"]] for s in session.taught()]
    assert taught[:19] == ["forward"] * 19 and "back" in taught  # s drives back on the pitch
    assert all("mouth" in s["readings"] and len(s["readings"]["ir"]) == 8 for s in session.steps)
    meta = json.loads((tmp_path / "pitch" / "run.json").read_text())
    assert [(r["name"], r["teacher"]) for r in meta["robots"]] == [("blue_striker", "striker"),
                                                                    ("blue_goalkeeper", "keyboard")]
    table = __import__("pyarrow.parquet").parquet.read_table(tmp_path / "pitch" / "results.parquet").to_pydict()
    taught_by = dict(zip(table["robot"], table["taught_steps"]))
    assert taught_by["blue_goalkeeper"] == len(taught) and taught_by["blue_striker"] > 0  # the striker taught its own


# -- the session file in the folder protocol and in a sweep's provenance ---------------------------


def test_a_run_replacing_a_taught_folder_takes_the_session_with_it(tmp_path):
    result, _, _ = teach_with(tmp_path, FakeTerminal(zigzag), episodes=1)
    folder = result.out
    assert (folder / "teaching.jsonl").is_file() and (folder / "run.json").is_file()
    (folder / "notes.txt").write_text("mine")  # not the workbench's: it stays
    spec = RunSpec(task="wall_follow", teacher="wall_follower", problems=1, task_options={"episode_steps": 10})
    with pytest.raises(ConfigError, match="already holds results"):
        run(spec, folder)
    assert (folder / "teaching.jsonl").is_file()  # refused: nothing touched
    run(spec, folder, overwrite=True)
    assert not (folder / "teaching.jsonl").exists()  # no old session beside the new run
    assert json.loads((folder / "run.json").read_text())["spec"]["teacher"] == "wall_follower"
    assert (folder / "notes.txt").read_text() == "mine"


def test_a_killed_session_is_not_overwritten_by_the_next(tmp_path):
    from ics_lab.store.teaching_log import TeachingLog

    folder = tmp_path / "session"
    log = TeachingLog(folder / "teaching.jsonl", {"task": "wall_follow", "robot": "robot0", "bits": [], "actions": []})
    log.flush()  # the process is killed here: only the partial file is left
    partial = folder / ".teaching.jsonl.partial"
    kept = partial.read_bytes()
    with pytest.raises(ConfigError, match=r"already holds results \(\.teaching\.jsonl\.partial\): a teaching session "
                       r"cut off before it was saved \(0 steps written; the process was killed\).*--force"):
        teach_with(tmp_path, FakeTerminal(zigzag), episodes=1)
    assert partial.read_bytes() == kept
    result, _, session = teach_with(tmp_path, FakeTerminal(zigzag), episodes=1, force=True)
    assert not partial.exists() and session.end is not None and session.steps


@pytest.mark.slow  # three sweeps of replayed sessions
def test_a_changed_session_makes_a_resumed_sweep_compute_its_runs_again(tmp_path):
    from ics_lab.sweeps.compare import compare
    from ics_lab.sweeps.sweep import Sweep

    result, _, _ = teach_with(tmp_path, FakeTerminal(zigzag), episodes=1)
    session = result.session_file
    sweep = Sweep(RunSpec("wall_follow", problems=1, task_options={"episode_steps": 20}),
                  ("none", f"replay:{session}", f"replay:{result.out}"), 1)
    out = tmp_path / "sweep"
    compare(sweep, out, workers=1, quiet=True)
    runs = sorted(p for p in (out / "runs").iterdir())
    meta = {p.name: json.loads((p / "run.json").read_text()) for p in runs}
    digests = {name: m["computed_with"].get("inputs", {}).get("teacher.session") for name, m in meta.items()}
    assert digests["none-s0"] is None
    replayed = [name for name in digests if name != "none-s0"]
    assert len(replayed) == 2 and digests[replayed[0]] == digests[replayed[1]] is not None  # the file, or its folder
    import io

    stream = io.StringIO()
    compare(sweep, out, workers=1, stream=stream)  # unchanged: every run kept
    assert "3 already finished; nothing to run" in stream.getvalue()
    lines = session.read_text().splitlines()
    changed = [json.loads(line) for line in lines]
    for step in changed:
        if step.get("mode") == "teaching":
            step["action"] = (step["action"] + 1) % 5
    session.write_text("".join(json.dumps(line) + "\n" for line in changed))  # taught otherwise: another session
    kept = (out / "runs" / "none-s0" / "run.json").stat().st_mtime_ns
    stream = io.StringIO()
    compare(sweep, out, workers=1, stream=stream)
    log = stream.getvalue()
    assert "1 already finished; 2 to run" in log
    assert f"2 finished runs computed from other input files (the file of teacher parameter session was {digests[replayed[0]]} " \
           "there" in log
    assert (out / "runs" / "none-s0" / "run.json").stat().st_mtime_ns == kept
    for name in replayed:
        now = json.loads((out / "runs" / name / "run.json").read_text())["computed_with"]["inputs"]["teacher.session"]
        assert now != digests[name]


def test_the_files_of_teacher_parameters_are_named_per_robot():
    from ics_lab.runs.run import teacher_inputs

    assert teacher_inputs("none") == {} and teacher_inputs("replay:no/such/file") == {}
    here = Path(__file__)
    assert teacher_inputs(f"replay:{here}") == {"teacher.session": here}
    assert teacher_inputs(f"none+replay:{here}") == {"teacher.1.session": here}
    assert teacher_inputs(f"robot1=replay:{here}+robot0=none") == {"teacher.robot1.session": here}


def test_the_last_taught_rule_keeps_its_action_in_view_when_the_line_is_short():
    """A terminal's status line is cut at its width: a long condition gives way, the action stays."""
    names = tuple(f"ir_{i}<0.09" for i in range(12))
    bits = np.ones(12, dtype=np.uint8)
    full = _rule_text(bits, 1, names, ("forward", "veer_left"))
    assert full == ", ".join(names) + " -> veer_left"
    short = _rule_text(bits, 1, names, ("forward", "veer_left"), limit=40)
    assert len(short) <= 40 and short.endswith("… -> veer_left") and short.startswith("ir_0<0.09, ir_1<0.09")
    assert _rule_text(bits, 1, names, ("forward", "veer_left"), limit=len(full)) == full  # it fits: left whole
    assert _rule_text(np.zeros(12, dtype=np.uint8), 0, names, ("forward", "veer_left"), limit=40) == "no bit set -> forward"


def test_a_teaching_session_on_a_full_disk_names_its_file(tmp_path, monkeypatch):
    """A session file that can no longer be written (a full disk) stops the session with an
    error naming the file and the free space; the steps written before stay in it."""
    from ics_lab.store import teaching_log

    real = teaching_log.TeachingLog.step

    def step_then_full(self, *args, **kwargs):
        if self.steps >= 5:
            raise self._failed(OSError(28, "No space left on device"))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(teaching_log.TeachingLog, "step", step_then_full)
    with pytest.raises(IcsLabError, match=r"\.teaching\.jsonl\.partial: cannot write the teaching session \(No space "
                       r"left on device\); [0-9.]+ MB free on its file system; the steps written before are in that"):
        teach_with(tmp_path, FakeTerminal(zigzag), episodes=2)
    # the disk here is not full: the session is closed with the error as its end, its steps kept
    # (on a full disk that fails too, and the partial file keeps them)
    session = read_session(tmp_path / "session" / "teaching.jsonl")
    assert len(session.steps) == 5 and session.end["reason"].startswith("error: IcsLabError: ")
