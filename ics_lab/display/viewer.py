"""Opening a recording in the rerun viewer that ships with rerun-sdk, with analytics off:
in a window (``view``), or in a browser through rerun's web viewer served from this machine
(``view_web``), which needs no display here and reaches a laptop through an ssh tunnel.

Before anything starts, the file is checked to be a rerun recording (it starts with
rerun's magic, ``RRF`` and a format digit) and, on Linux, that there is a display to
open a window on; without one, the error says how to view the recording elsewhere.
The viewer's gRPC server (which SDKs and other viewers connect to) is bound to
127.0.0.1 unless another address is asked for, so that only this machine can connect.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from ics_lab.errors import ConfigError, FileFormatError, SetupError

LOCAL = "127.0.0.1"
GRPC_PORT = 9876  # rerun's default port of the viewer's gRPC server
WEB_PORT = 9090  # rerun's default port of the web viewer's page
RRD_MAGIC = b"RRF"  # then a format digit: RRF2 for the rerun-sdk this package installs


def rerun_binary() -> str:
    beside = Path(sys.executable).with_name("rerun")  # installed into the same environment as ics-lab
    found = str(beside) if beside.is_file() else shutil.which("rerun")
    if not found:
        raise SetupError("the rerun viewer is not installed: pip install 'rerun-sdk>=0.41' (scripts/setup does)")
    return found


def recording_path(run: str | Path) -> Path:
    """The .rrd file of ``run`` (a run folder or an .rrd file), checked to be a rerun recording."""
    path = Path(run)
    if path.is_dir():
        path = path / "run.rrd"
    if not path.is_file():
        if (path.parent / "sweep.json").is_file():
            raise FileFormatError(f"{path.parent}: a comparison's folder; view one of its runs, "
                                  f"{path.parent}/runs/NAME (recorded with ics-lab compare ... --record first)")
        raise FileFormatError(f"{path}: no recording there; make one with ics-lab run TASK ... --record --out DIR")
    return check_rrd(path)


def check_rrd(path: Path) -> Path:
    """``path`` (an existing file) if it starts as a rerun recording does."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(4)
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read the recording ({exc.strerror}); check its permissions") from None
    if not head:
        raise FileFormatError(f"{path}: the file is empty, not a rerun recording; record again with "
                              "ics-lab run TASK ... --record --out DIR")
    if not (head[:3] == RRD_MAGIC and head[3:4].isdigit()):
        raise FileFormatError(f"{path}: not a rerun recording (an .rrd file starts with {RRD_MAGIC.decode()}2, "
                              f"this one with {head!r}); pass the run.rrd of a run made with ics-lab run TASK ... "
                              "--record")
    return path


def check_bind(bind: str) -> str:
    """``--bind ADDR`` checked: an IP address, as rerun takes it."""
    try:
        ipaddress.ip_address(bind)
    except ValueError:
        raise ConfigError(f"--bind {bind!r} is not an IP address: give {LOCAL} (only this machine can connect, the "
                          "default), 0.0.0.0 (every IPv4 interface) or :: (every interface)") from None
    return bind


def elsewhere(path: Path) -> str:
    """How to view ``path`` without a display here."""
    run = path.parent if path.name == "run.rrd" else path
    return (f"serve it to a browser from here with ics-lab view {run} --web (it prints the URL and the ssh tunnel "
            f"that reaches it from a laptop), or copy {path} to a machine with a display and run `rerun {path.name}` "
            "there (with RERUN_ANALYTICS=0 to keep rerun's analytics off)")


def has_display(environ: dict[str, str] | None = None, platform: str | None = None) -> bool:
    """Whether a window can be opened: on Linux (and the BSDs) DISPLAY or WAYLAND_DISPLAY must be set."""
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if platform.startswith(("darwin", "win", "cygwin")):
        return True
    return any(environ.get(name) for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"))


def view(run: str | Path, dry_run: bool = False, bind: str = LOCAL) -> list[str]:
    """Open ``run`` (a run folder or an .rrd file) in the viewer; returns the viewer command.

    The viewer's gRPC server listens on ``bind`` (default 127.0.0.1: this machine only).
    A viewer that exits with an error status is an error.
    """
    path = recording_path(run)
    bind = check_bind(bind)
    binary = rerun_binary()
    command = [binary, str(path), "--bind", bind]
    if dry_run:
        print(shlex.join(command), flush=True)
        return command
    if not has_display():
        raise SetupError(f"{path}: no display here to open the viewer on (neither DISPLAY nor WAYLAND_DISPLAY is set; "
                         f"the rerun viewer needs a graphical session); {elsewhere(path)}")
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    subprocess.run([binary, "analytics", "disable"], env=env, capture_output=True, check=False)
    who = "only this machine can connect; --bind 0.0.0.0 lets other machines" \
        if ipaddress.ip_address(bind).is_loopback else "every machine that reaches this address can connect"
    print(f"opening {path} in the rerun viewer; its gRPC server listens on {bind} (rerun's default port {GRPC_PORT}): "
          f"{who}", file=sys.stderr, flush=True)
    status = subprocess.run(command, env=env, check=False).returncode
    if status != 0:
        raise SetupError(f"{path}: the rerun viewer exited with status {status} (its messages are above); if it could "
                         f"not open a window, view the recording elsewhere: {elsewhere(path)}")
    return command


# -- the web viewer -------------------------------------------------------------------


def free_port(wanted: int | None, option: str, default: int | None = None) -> int:
    """A port on 127.0.0.1 that no program holds: ``wanted`` (else an error naming
    ``option``), or ``default`` if it is free, or one the system picks."""
    for port in (wanted,) if wanted is not None else ((default, 0) if default else (0,)):
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                probe.bind((LOCAL, port))
            except OSError:
                continue
            return probe.getsockname()[1]
    raise ConfigError(f"{option}: port {wanted} on {LOCAL} is taken by another program; pick another port, or "
                      "leave --port out for free ones")


def check_port(port: int | None, option: str = "--port") -> int | None:
    if port is not None and not 0 < port < 65536:
        raise ConfigError(f"{option} {port} is not a port number: give one of 1-65535")
    return port


def tunnel_text(ports: list[int]) -> str:
    """How to reach ``ports`` of this machine from a laptop."""
    forwards = " ".join(f"-L {port}:{LOCAL}:{port}" for port in ports)
    return f"ssh -N {forwards} USER@{socket.gethostname()}"


def wait_for(port: int, seconds: float) -> bool:
    """Whether something listens on ``port`` of 127.0.0.1 within ``seconds``."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            socket.create_connection((LOCAL, port), timeout=0.5).close()
            return True
        except OSError:
            time.sleep(0.1)
    return False


def view_web(run: str | Path, port: int | None = None, dry_run: bool = False,
             say: Callable[[str], None] = lambda text: print(text, file=sys.stderr, flush=True)) -> str:
    """Serve ``run`` (a run folder or an .rrd file) in rerun's web viewer on 127.0.0.1, from this
    process (``ics_lab.display.web``: nothing is fetched from the internet; the browser
    downloads the recording from the same port and draws it itself), and say the page's URL
    and the ssh line that reaches it from another machine; until Ctrl-C or SIGTERM. ``port``:
    the page's port (default 9090 if it is free, else a free one). Returns the URL."""
    from ics_lab.display.web import PageServer, page_url

    path = recording_path(run)
    check_port(port)
    web_port = free_port(port, f"--port {port}", WEB_PORT)
    url = page_url(web_port, f"http://{LOCAL}:{web_port}/recording/{path.name}")
    if dry_run:
        print(url, flush=True)
        return url
    with serving_web_viewer() as rerun_page, PageServer(web_port, rerun_page, files={f"/recording/{path.name}": path}):
        say(served_text(f"{path} in rerun's web viewer", url, [web_port]))
        wait_for_stop()
    return url


def web_ports(url: str) -> list[int]:
    """The ports of this machine a page's URL (``ics_lab.display.web.page_url``) needs: the page's,
    and a live stream's where its data comes from one."""
    from urllib.parse import parse_qs, urlsplit

    page = urlsplit(url)
    data = urlsplit(parse_qs(page.query).get("url", [""])[0])
    return [page.port] + ([data.port] if data.port and data.port != page.port else [])


def served_text(what: str, url: str, ports: list[int]) -> str:
    return (f"serving {what} at\n  {url}\n"
            f"only this machine can connect; from a laptop, tunnel {'the ports' if len(ports) > 1 else 'the port'} "
            f"first ({tunnel_text(ports)}) and open the same URL there. Ctrl-C stops it.")


@contextlib.contextmanager
def serving_web_viewer() -> Iterator[int]:
    """rerun's web viewer (its page and code, from the rerun-sdk wheel) served by this process on
    a free port of 127.0.0.1, with rerun's analytics off: the port. It ends with the process."""
    os.environ["RERUN_ANALYTICS"] = "0"
    from ics_lab.display.rerun import import_rerun

    rr = import_rerun()
    port = free_port(None, "rerun's page")
    rr.serve_web_viewer(bind_ip=LOCAL, web_port=port, open_browser=False)
    if not wait_for(port, 30.0):
        raise SetupError(f"rerun's web viewer did not start on port {port} of {LOCAL} within 30 s")
    yield port


def wait_for_stop() -> None:
    """Until Ctrl-C or SIGTERM."""
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr, flush=True)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _interrupt(number: int, frame: object) -> None:
    raise KeyboardInterrupt
