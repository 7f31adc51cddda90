"""Runs seen in a real browser: `ics-lab view RUN --web` on a headless machine, loaded in headless
Chromium, shows every view of its recording with data and fetches nothing from the internet;
SIGTERM ends it and every process it started.

Each recording's views are checked one by one against the recording in tests/test_views.py;
here the browser's own word is asked: no warning badge on any view ("Unknown timeline" was
one), no error or warning of the viewer in the console, the arena drawn.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from browser import chromium, page  # tests/browser.py
from commands import command  # tests/commands.py

ROOT = Path(__file__).resolve().parents[1]
WALL = (217, 140, 77)  # the recorder's colour of walls (world/walls)
ROCK = (120, 90, 60)  # Woods2's rocks (world/grid)

pytestmark = pytest.mark.slow  # a browser starts and renders in software
# the browser's checks take about two minutes of a core: the CI-only tier (scripts/test --ci, .ci/run)
in_browser = pytest.mark.ci

RUNS = {  # the issue's own command, soccer 2 vs 2 and Woods2; what the arena is drawn in
    "wall_follow": (["wall_follow", "--teacher", "wall_follower", "--problems", "2"], WALL),
    "soccer": (["soccer", "--teacher", "striker", "--problems", "1", "--option", "team_size=2",
                "--option", "episode_steps=40"], WALL),
    "woods2": (["woods2", "--teacher", "oracle", "--problems", "5"], ROCK),
}


def _processes_with(text: str) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != os.getpid():
            try:
                if text.encode() in (entry / "cmdline").read_bytes():
                    stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                    if stat[0] != "Z":
                        found.append(int(entry.name))
            except OSError:
                continue
    return found


def serve(folder: Path, *args: str) -> tuple[subprocess.Popen, str, str]:
    """``ics-lab view FOLDER --web`` in the background: the process, the URL it prints, its text."""
    process = subprocess.Popen([sys.executable, "-m", "ics_lab.cli", "view", str(folder), "--web", *args],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env={**os.environ, "PYTHONPATH": str(ROOT)}, start_new_session=True)
    lines = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            break
        lines.append(line)
        if "Ctrl-C stops it" in line:  # the last line of what it says when it serves
            url = next((item.strip() for item in lines if item.strip().startswith("http://")), "")
            return process, url, "".join(lines)
    process.kill()
    pytest.fail(f"ics-lab view --web printed no URL: {''.join(lines)}")


@in_browser
def test_runs_in_the_web_viewer_show_every_view(tmp_path):
    """One after the other: two browsers rendering in software at once would starve each other."""
    chromium()  # skips (fails in CI) before any work if the browser is missing
    for task in sorted(RUNS):
        _check_in_browser(task, tmp_path / task)


def _check_in_browser(task: str, out: Path) -> None:
    arguments, arena = RUNS[task]
    done = command("run", *arguments, "--record", "--out", str(out))
    assert done.returncode == 0, done.stderr
    process, url, text = serve(out)
    try:
        assert url.startswith("http://127.0.0.1:") and "hide_welcome_screen" in url
        assert "ssh -N -L" in text and "Ctrl-C stops it" in text
        shown = page(url, ready=lambda image: int((abs(image.astype(int) - arena).max(axis=2) <= 12).sum()) > 200)
    finally:
        process.send_signal(signal.SIGTERM)
        status = process.wait(timeout=30)
        rest = process.stdout.read()
    assert status == 0, rest
    assert "stopped" in rest
    assert _processes_with(str(out / "run.rrd")) == []  # rerun's own process ended with it
    assert shown.outside() == [], (task, shown.outside())  # nothing from the internet
    assert shown.problems() == [], (task, shown.problems())
    assert shown.badges() == 0, task  # no view shows a warning ("Unknown timeline")
    assert shown.pixels(arena) > 200, task  # the arena, drawn in the world views


def test_a_taken_port_is_a_clear_error(tmp_path):
    import socket

    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        port = holder.getsockname()[1]
        done = command("run", "woods2", "--problems", "2", "--record", "--out", str(tmp_path / "w"))
        assert done.returncode == 0
        taken = command("view", str(tmp_path / "w"), "--web", "--port", str(port))
    assert taken.returncode == 2
    assert f"--port {port}: port {port} on 127.0.0.1 is taken by another program" in taken.stderr
    assert "Traceback" not in taken.stderr


@in_browser
def test_a_teaching_session_live_in_the_web_viewer(tmp_path):
    """`ics-lab teach --live web` in a real terminal: the page it prints shows the session as it
    goes, every view with data, nothing from the internet; quitting ends the page with it."""
    import re
    import threading

    from terminal import Pty  # tests/terminal.py

    chromium()
    out = tmp_path / "me"
    term = Pty(["wall_follow", "--out", str(out), "--live", "web", "--view", "world", "--realtime", "2",
                "--option", "episode_steps=30"])
    reading = threading.Event()

    def keep_reading() -> None:  # a terminal nobody reads would block the session's writes
        while not reading.is_set() and term.proc.poll() is None:
            term.read(0.05)

    try:
        term.until(lambda s: s.startswith("[autonomous]"))
        url = re.search(r"http://127\.0\.0\.1:\d+/\?url=\S+", term.screen.decode(errors="replace")).group(0)
        assert "ssh -N -L" in term.screen.decode(errors="replace")
        reader = threading.Thread(target=keep_reading)
        reader.start()
        try:
            shown = page(url, ready=lambda image: int((abs(image.astype(int) - WALL).max(axis=2) <= 12).sum()) > 200)
        finally:
            reading.set()
            reader.join()
        os.write(term.master, b"x")
        assert term.finish() == 0, term.screen.decode(errors="replace")[-2000:]
    finally:
        term.close()
    assert shown.outside() == [], shown.outside()
    assert shown.problems() == [], shown.problems()
    assert shown.badges() == 0
    assert shown.pixels(WALL) > 200
    port = int(re.search(r"http://127\.0\.0\.1:(\d+)/", url).group(1))
    import socket

    with socket.socket() as probe:  # the page went with the session
        assert probe.connect_ex(("127.0.0.1", port)) != 0
