"""``ics-lab teach``: a person teaches a robot in real time, at the keyboard or with a gamepad.

The run is the workbench's one loop (``Driver``) paced to the wall clock (``Pacer``,
``realtime`` simulated seconds per second) and streamed live to the rerun viewer
(``RerunRecorder``), with the person's robot in an ``InteractiveSession`` (see
``ics_lab.ics.interactive``: driving teaches, letting go leaves the robot to its rules)
and every other robot in a plain Session with its own teacher. Every episode is an
explore problem (learning and teaching on, unless the person turns learning off).

The driver's ``on_step`` hook does the person's side of each step: it writes the step to
the teaching session file (``ics_lab.store.teaching_log``), handles the commands the
device gave (pause, learning off/on, save, faster/slower, quit) and redraws the status
line: mode, learning, speed, teachings so far, the action and who chose it, the last taught
rule in bit names, and the proximity alarm.

At the end, however it comes (the quit key or button, Ctrl-C, the episodes done, a hang-up
or a kill: SIGHUP or SIGTERM, as when an ssh connection drops, or a terminal that can no
longer be written to; an error), the session file is moved into place, and the folder gets what ``ics-lab run``
writes (``population.npz``, the results table of the episodes, ``run.json`` last), so
that ``ics-lab population``, ``evaluate --policy DIR`` and ``differences`` read it; the
teacher ``replay:DIR/teaching.jsonl`` gives the session to new learners.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import IO, Any

import numpy as np

from ics_lab.errors import ConfigError, IcsLabError, SetupError
from ics_lab.runs.driver import Driver, Pacer
from ics_lab.store.folders import claim_run_folder
from ics_lab.runs.run import RunResult, RunSpec, append_rows, build, robot_names, save_run, table_columns
from ics_lab.store.populations import population_files
from ics_lab.store.teaching_log import FILE, TeachingLog
from ics_lab.files import FolderLock
from ics_lab.ics.interactive import InteractiveSession
from ics_lab.plugins import load_teacher, parse_teacher, teacher_parts, teachers
from ics_lab.teacher import PersonTeacher

VIEWS = ("sensors", "world")
VIEWERS = ("auto", "open", "none")
SPEEDS = (1 / 16, 16.0)  # the slowest and the fastest the +/- keys go


class Quit(Exception):
    """The person quit (the quit key or button)."""


class Stopped(Exception):
    """The session was stopped from outside: a signal (SIGHUP, SIGTERM) or a lost terminal."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


STOP_SIGNALS = ("SIGHUP", "SIGTERM")  # a dropped connection, a kill: the session is saved at the next step


@contextlib.contextmanager
def _stop_signals(state: dict) -> Iterator[None]:
    """While teaching and saving, SIGHUP and SIGTERM only note themselves in ``state["stop"]``:
    the step loop stops at its next step, where nothing is half-written, and the session is
    saved."""
    if threading.current_thread() is not threading.main_thread():
        yield  # signals reach the main thread only
        return
    saved = {}

    def note(number: int, frame: Any) -> None:
        state["stop"] = state.get("stop") or f"hung up: {signal.Signals(number).name}"

    for name in STOP_SIGNALS:
        if hasattr(signal, name):
            saved[name] = signal.signal(getattr(signal, name), note)
    try:
        yield
    finally:
        for name, handler in saved.items():
            signal.signal(getattr(signal, name), handler)


@dataclass
class TeachSettings:
    """How a person teaches: the device teacher, the robot, the others' teachers, the pace and the view."""

    teacher: str = "keyboard"
    robot: str | None = None  # the robot the person teaches (default: the task's first)
    others: str = "none"  # the other robots' teachers: one spec for all, or one per robot joined by +
    realtime: float = 1.0
    view: str = "sensors"
    live: str | None = "serve"  # None: no live stream
    viewer: str = "auto"
    record: bool = False  # also write run.rrd
    episodes: int = 0  # 0: until the person quits
    alarm_distance: float = 0.02  # m: an IR range below it is a proximity alarm (the task's own alarm too)
    greedy: bool = True  # autonomous steps greedy (False: the learner's explore-mode choice)
    force: bool = False

    def check(self) -> None:
        if self.view not in VIEWS:
            raise ConfigError(f"--view {self.view!r}: use sensors (what the robot senses) or world (the arena "
                              "from above)")
        if self.viewer not in VIEWERS:
            raise ConfigError(f"--viewer {self.viewer!r}: use auto, open or none")
        if not (self.realtime > 0 and math.isfinite(self.realtime)):
            raise ConfigError(f"--realtime {self.realtime}: give a finite speed factor > 0 (1 is real time, 0.5 "
                              "half speed)")
        if not isinstance(self.episodes, int) or self.episodes < 0:
            raise ConfigError(f"--episodes {self.episodes!r}: give an integer >= 0 (0: until you quit)")
        if not (self.alarm_distance >= 0 and math.isfinite(self.alarm_distance)):
            raise ConfigError(f"--alarm-distance {self.alarm_distance}: give metres >= 0 (0: the task's own alarm "
                              "only)")


@dataclass
class TeachResult:
    out: Path
    session_file: Path
    episodes: int
    steps: int
    taught: int
    reason: str
    learners: list
    robots: tuple[str, ...]
    populations: list[str]


def person_spec(text: str) -> None:
    """Refuse a teacher that is not a person's device (a scripted one belongs to ics-lab run)."""
    spec = parse_teacher(text)
    if not issubclass(load_teacher(spec.name), PersonTeacher):
        people = sorted(n for n, c in teachers().items() if issubclass(c, PersonTeacher))
        raise ConfigError(f"--teacher {text!r} is not a person's device: teach with {' or '.join(people)} "
                          "(ics-lab run runs scripted teachers)")


def _teachers_text(names: list[str], person: int, person_text: str, others: str) -> str:
    rest = [n for k, n in enumerate(names) if k != person]
    if not rest and others.strip() not in ("", "none"):
        raise ConfigError(f"--others {others!r}: the task has one robot ({names[0]}), the one you teach; leave "
                          "--others out, or give the task more robots (--option robots=2 where it has that option)")
    parts = teacher_parts(others) if others.strip() else ["none"]
    if len(parts) == 1:
        parts = parts * len(rest)
    if len(parts) != len(rest):
        raise ConfigError(f"--others {others!r} gives {len(parts)} teachers for the {len(rest)} other robots "
                          f"({', '.join(rest) or 'none'}): give one for all, or one per robot joined by +")
    for part in parts:
        if issubclass(load_teacher(parse_teacher(part).name), PersonTeacher):
            raise ConfigError(f"--others {others!r}: one person teaches one robot; give the others scripted "
                              "teachers or none")
    if len(names) == 1:
        return person_text
    given = dict(zip(rest, parts))
    return "+".join(f"{n}={person_text if k == person else given[n]}" for k, n in enumerate(names))


def _rule_text(bits: np.ndarray, action: int, bit_names: tuple[str, ...], action_names: tuple[str, ...],
               limit: int | None = None) -> str:
    """The taught rule as its set bits -> action; within ``limit`` characters, the bits give way
    first (cut with an ellipsis), so that the action stays in view."""
    ones = [name for name, b in zip(bit_names, bits.tolist()) if b]
    condition, tail = (", ".join(ones) if ones else "no bit set"), f" -> {action_names[action]}"
    if limit is not None and len(condition) + len(tail) > limit:
        condition = condition[:max(limit - len(tail) - 1, 0)].rstrip(", ") + "…"
    return condition + tail


class StatusLine:
    """The status line: redrawn in place on a terminal, printed as a line on each change of mode elsewhere."""

    def __init__(self, stream: IO[str]) -> None:
        self.stream = stream
        try:
            self.tty = stream.isatty()
        except (AttributeError, ValueError):
            self.tty = False
        self._last = ""
        self._last_mode = ""
        self.lost = False  # a write failed: the terminal is gone (a hang-up), and nothing is shown any more

    def _write(self, text: str) -> None:
        if self.lost:
            return
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # EIO on a hung-up terminal, or a closed stream
            self.lost = True

    def width(self) -> int:
        try:
            columns = os.get_terminal_size(self.stream.fileno()).columns
            return max(columns - 1, 40) if columns else 200
        except (OSError, AttributeError, ValueError):
            return 200

    def show(self, mode: str, text: str) -> None:
        if self.tty:
            line = text[:self.width()]
            if line != self._last:
                self._write("\r" + line + "\x1b[K")
                self._last = line
        elif mode != self._last_mode:
            self._write(text + "\n")
        self._last_mode = mode

    def say(self, text: str) -> None:
        """A message on a line of its own (the status line is drawn again after it)."""
        self._write(("\r\x1b[K" if self.tty else "") + text + "\n")
        self._last = ""
        self._last_mode = ""


def _open_viewer(url: str, viewer: str, say: Callable[[str], None]) -> None:
    from ics_lab.display.viewer import has_display, rerun_binary

    if viewer == "none":
        say(f"streaming live to {url}: connect a viewer with rerun --connect {url}")
        return
    if not has_display():
        if viewer == "open":
            raise SetupError("--viewer open: no display here to open the viewer on (neither DISPLAY nor "
                             f"WAYLAND_DISPLAY is set); use --viewer none and connect a viewer from a machine with a "
                             f"display through an ssh tunnel to this port (rerun --connect {url})")
        port = url.rsplit(":", 1)[-1].split("/", 1)[0]
        say(f"no display here: the live view is served at {url}; from a machine with a display, tunnel that port "
            f"(ssh -L {port}:127.0.0.1:{port} THIS-MACHINE) and run rerun --connect {url}; or teach again with "
            "--live web for a browser's page")
        return
    binary = rerun_binary()
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    subprocess.Popen([binary, "--connect", url], env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL, start_new_session=True)
    say(f"opened the rerun viewer on the live stream {url}")


def teach(spec: RunSpec, out: str | Path, settings: TeachSettings, stream: IO[str] | None = None,
          device: Any = None, clock: Callable[[], float] = time.monotonic) -> TeachResult:
    """Run a person's teaching session into ``out``; see the module docstring.

    ``spec`` gives the task, its options, the seed and the learning options (its teacher
    is ignored: ``settings`` says who teaches which robot). ``device`` is a stand-in for the
    person's device (tests); ``stream`` takes the status line (default: standard output).
    """
    settings.check()
    person_spec(settings.teacher)
    stream = sys.stdout if stream is None else stream
    status = StatusLine(stream)
    out = Path(out)
    names = robot_names(spec)  # to say who teaches whom
    if settings.robot is None:
        person = 0
    elif settings.robot in names:
        person = names.index(settings.robot)
    else:
        raise ConfigError(f"--robot {settings.robot!r}: task {spec.task!r} has robots {', '.join(names)}; name one")
    spec = replace(spec, teacher=_teachers_text(names, person, settings.teacher, settings.others))
    if settings.live is not None:
        from ics_lab.display.rerun import live_address

        live_address(settings.live)  # a port taken: an error now, before anything is written
    task, sessions, teacher_texts = build(spec)
    session = InteractiveSession.from_session(sessions[person], greedy=settings.greedy,
                                              alarm_distance=settings.alarm_distance or None)
    sessions[person] = session
    me: PersonTeacher = session.teacher
    if device is not None:
        me.device = device
    if hasattr(me, "clock"):
        me.clock = clock
    robot = task.robots[person]
    pacer = Pacer(settings.realtime)
    try:
        driver = Driver(task, sessions, pacer=pacer)
        with driver:  # opens the device: no terminal, no pad, no pygame: an error before anything is written
            with FolderLock(out):
                claim_run_folder(out, settings.force)
                stop: dict[str, str | None] = {"stop": None}
                with _stop_signals(stop):  # until the session is saved: a second signal waits for that too
                    return _session(spec, task, sessions, teacher_texts, session, me, robot, person, driver, pacer,
                                    settings, out, status, clock, stop)
    finally:
        task.close()


def _session(spec: RunSpec, task: Any, sessions: list, teacher_texts: list[str], session: InteractiveSession,
             me: PersonTeacher, robot: Any, person: int, driver: Driver, pacer: Pacer, settings: TeachSettings,
             out: Path, status: StatusLine, clock: Callable[[], float], stop: dict) -> TeachResult:
    recorder = None
    if settings.live is not None or settings.record:
        from ics_lab.display.records import RunDescription
        from ics_lab.display.rerun import RerunRecorder

        recorder = RerunRecorder(out / "run.rrd" if settings.record else None, image_interval=1 if task.has_camera
                                 else 0, live=settings.live, view=settings.view, focus=robot.name, modes=("explore",))
        driver.recorder = recorder
        recorder.begin_run(task, RunDescription(spec.task, spec.teacher, spec.seed, spec.problems))
        if recorder.live_url:
            if recorder.web_url:  # --live web: a browser's page, here or through a tunnel
                from ics_lab.display.viewer import served_text, web_ports

                status.say(served_text("the live view in rerun's web viewer", recorder.web_url,
                                       web_ports(recorder.web_url)).replace("Ctrl-C stops it.",
                                                                            "It serves until the session ends."))
            else:
                _open_viewer(recorder.live_url, settings.viewer, status.say)
    start = clock()
    log = TeachingLog(out / FILE, {"task": spec.task, "task_options": spec.task_options, "seed": spec.seed,
                                   "robot": robot.name, "robot_index": person, "teacher": settings.teacher,
                                   "control_dt": task.control_dt, "realtime": settings.realtime,
                                   "view": settings.view, "bits": list(robot.bit_names),
                                   "actions": list(robot.action_names)})
    status.say(me.keys())
    files = population_files(tuple(r.name for r in task.robots))
    state: dict[str, Any] = {"paused": False, "problem": 0}

    def stop_if_told() -> None:
        if stop["stop"] is None and status.lost:
            stop["stop"] = "the terminal was lost"
        if stop["stop"] is not None:
            raise Stopped(stop["stop"])

    def save_now() -> None:
        for learner, name in zip([s.xcs for s in sessions], files):
            learner.save(out / name)
        log.event(clock() - start, "save")
        status.say(f"saved {', '.join(str(out / f) for f in files)}")

    def draw(action: int | None = None) -> None:
        mode = "paused" if state["paused"] else session.mode
        who = {"teacher": "you (taught)"}.get(session.chosen_by, session.chosen_by)
        parts = [f"[{mode}]", f"learning {'on' if session.learning else 'off'}", f"x{pacer.factor:g}",
                 f"episode {state['problem']} step {driver.clock.step}", f"teachings {session.teachings}"]
        if action is not None and not state["paused"]:
            parts.append(f"{robot.action_names[action]} by {who}")
        after = []
        if session.alarm:
            after.append("ALARM " + session.alarm.removeprefix("proximity alarm: "))
        if state["paused"]:
            after.append("p resumes, x quits")
        if session.last_taught is not None:  # on a terminal the rule gets the room the rest leaves
            label = "last taught: "
            room = status.width() - len(" | ".join(parts + after)) - len(" | " + label) if status.tty else None
            parts.append(label + _rule_text(*session.last_taught, robot.bit_names, robot.action_names,
                                            None if room is None else max(room, 20)))
        status.show(mode + (" alarm" if session.alarm else ""), " | ".join(parts + after))  # elsewhere: a line per change

    def command(name: str) -> None:
        if name == "quit":
            raise Quit
        if name == "pause":
            state["paused"] = not state["paused"]
            log.event(clock() - start, "pause" if state["paused"] else "resume")
        elif name == "learning":
            session.set_learning(not session.learning)
            log.event(clock() - start, f"learning {'on' if session.learning else 'off'}")
        elif name == "save":
            save_now()
        elif name in ("faster", "slower"):
            factor = pacer.factor * (2.0 if name == "faster" else 0.5)
            pacer.factor = min(max(factor, SPEEDS[0]), SPEEDS[1])
            pacer.pause()
            log.event(clock() - start, f"speed x{pacer.factor:g}")
        elif name == "help":
            status.say(me.keys())

    def on_step(views: list, actions: list[int], ts: Any) -> None:
        view = views[person]
        log.step(clock() - start, state["problem"], view.step, driver.clock.sim_time - task.control_dt, session.mode,
                 session.learning, view.observation, actions[person], robot.action_names[actions[person]],
                 session.chosen_by, session.alarm)
        stop_if_told()
        for name in me.poll():
            command(name)
        draw(actions[person])
        while state["paused"]:  # the loop waits; the device is still read
            time.sleep(0.05)
            stop_if_told()
            for name in me.poll():
                command(name)
            draw()
            if not state["paused"]:
                pacer.pause()  # a new schedule: the next step is due one step from now

    driver.on_step = on_step
    rows = table_columns(task.robots)
    metric_names: list[str] = []
    reason = "episodes done"
    began = time.perf_counter()
    try:
        try:
            for name in me.poll():  # keys pressed before the first step
                command(name)
            while settings.episodes == 0 or state["problem"] < settings.episodes:
                state["problem"] += 1
                outcome = driver.run_problem(explore=True, problem=state["problem"])
                metric_names = append_rows(rows, metric_names, spec, task, sessions, teacher_texts, state["problem"],
                                           "teach", outcome.stats, outcome.goal)[0]
                if recorder is not None:
                    recorder.end_problem(state["problem"], "explore", _figures(rows, task))
                log.flush()
                stop_if_told()  # a signal between episodes
        except (Quit, KeyboardInterrupt, Stopped) as exc:
            reason = {Quit: "quit", Stopped: getattr(exc, "reason", "")}.get(type(exc), "interrupted (Ctrl-C)")
            if driver.clock.step and (not rows["problem"] or rows["problem"][-1] != state["problem"]):
                stats = [c.end_problem(False, None) for c in sessions]  # the episode cut short
                metric_names = append_rows(rows, metric_names, spec, task, sessions, teacher_texts, state["problem"],
                                           "teach", stats, False)[0]
        status.say(f"session ended ({reason}): {log.steps} steps, {log.taught} taught")
    except BaseException as exc:
        with contextlib.suppress(IcsLabError):  # a session file that cannot be written: the error says so
            log.close(f"error: {type(exc).__name__}: {exc}")
        if recorder is not None:
            recorder.fail(f"teaching stopped: {type(exc).__name__}: {exc}")
        raise
    session_file = log.close(reason)
    if recorder is not None:
        recorder.close()
    episodes = max(len(set(rows["problem"])), 1)
    result = RunResult(replace(spec, problems=episodes), rows, [s.xcs for s in sessions], time.perf_counter() - began,
                       tuple(task.summary_metrics), tuple(r.name for r in task.robots), pacer)
    if rows["problem"]:
        save_run(result, out, task, teacher_texts)
    else:  # no step was taken: the learners as they began
        for learner, name in zip(result.learners, files):
            learner.save(out / name)
    return TeachResult(out, session_file, len(set(rows["problem"])), log.steps, log.taught, reason,
                       result.learners, result.robots, files)


def _figures(rows: dict[str, list], task: Any) -> dict[str, dict[str, float]]:
    """The last episode's figures per robot, for the recording's plots."""
    n = task.n_robots
    skip = {"run_id", "task", "teacher", "seed", "robot", "robot_teacher", "problem", "mode", "goal"}
    return {rows["robot"][-n + i]: {k: float(v[-n + i]) for k, v in rows.items() if k not in skip}
            for i in range(n)}
