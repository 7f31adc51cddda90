"""Where a sweep's runs are computed: in this process, in local worker processes, or as Ray tasks.

Every backend takes the jobs and yields ``(job, files, error)`` as runs end, in any
order: ``files`` maps file names to contents (the run's folder, computed in a temporary
folder) and ``error`` is the text of what went wrong. The sweep writes the files; a
backend writes nothing a user sees. A run's numbers depend on its spec alone, so they
are the same whatever the backend and the number of workers.

The local backend runs its own worker processes (``spawn``: no state of this process
leaks into the runs), one job at a time each, and watches them through their process
sentinels: a worker that dies (killed, out of memory, a crash in native code) is
noticed at once, its run reported failed with the worker's exit code, and a fresh
worker takes the next job.
"""

from __future__ import annotations

import os
import tempfile
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ics_lab.errors import IcsLabError
from ics_lab.runs.run import run

if TYPE_CHECKING:
    from ics_lab.sweeps.sweep import Job

BACKENDS = ("local", "ray")
Outcome = tuple["Job", "dict[str, bytes] | None", "str | None"]  # files, or the error text


def execute(job: Job, scratch: str | None = None) -> dict[str, bytes]:
    """Compute one run in a temporary folder (under ``scratch``, or the system's) and hand
    back its files."""
    if scratch is not None:
        Path(scratch).mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"{job.name}.", dir=scratch) as tmp:
        run(job.spec, tmp, record=job.record, image_interval=job.image_interval, durable=False)  # the sweep syncs
        return {p.relative_to(tmp).as_posix(): p.read_bytes() for p in sorted(Path(tmp).rglob("*"))
                if p.is_file() and not p.name.startswith(".")}  # snapshots/K/... as well


def error_text(exc: BaseException) -> str:
    return "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))


def in_process(jobs: list[Job], scratch: str, started: Callable[[Job], None]) -> Iterator[Outcome]:
    """One run after the other in this process: no start-up cost."""
    for job in jobs:
        started(job)
        try:
            yield job, execute(job, scratch), None
        except Exception as exc:  # noqa: BLE001 - a failed run is reported, the others go on
            yield job, None, error_text(exc)


def _worker(connection: Any, scratch: str) -> None:
    """A worker process: computes the jobs it receives until it receives None. An interrupt
    (Ctrl-C reaches the whole process group) is the sweep's to handle: it ends the workers."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            job = connection.recv()
        except (EOFError, ConnectionResetError):  # the sweep is gone (killed): no more jobs
            return
        if job is None:
            return
        try:
            reply = (execute(job, scratch), None)
        except Exception as exc:  # noqa: BLE001 - reported to the sweep
            reply = (None, error_text(exc))
        try:
            connection.send(reply)
        except (BrokenPipeError, ConnectionResetError):  # the sweep is gone (killed): no one to hand the run to
            return
        except Exception as exc:  # noqa: BLE001 - a result that cannot be sent is reported as the run's error
            connection.send((None, error_text(exc)))


def _death(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        import signal

        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        cause = ": killed, out of memory?" if name == "SIGKILL" else ""
        return f"a worker process died while running this run ({name}{cause})\n"
    return f"a worker process died while running this run (exit status {exitcode})\n"


def local(jobs: list[Job], workers: int, scratch: str, started: Callable[[Job], None]) -> Iterator[Outcome]:
    """The jobs on ``workers`` local worker processes (in this process for one worker)."""
    if workers == 1:
        yield from in_process(jobs, scratch, started)
        return
    import multiprocessing
    from multiprocessing.connection import wait

    context = multiprocessing.get_context("spawn")
    queue = list(jobs)
    busy: dict[Any, tuple[Any, Any, Job]] = {}  # process sentinel -> (process, connection, job)
    idle: list[tuple[Any, Any]] = []

    def start_worker() -> tuple[Any, Any]:
        here, there = context.Pipe()
        process = context.Process(target=_worker, args=(there, scratch), daemon=True)
        process.start()
        there.close()
        return process, here

    def fill() -> None:  # a job goes out when a worker is free: "running" is exact
        while queue and len(busy) < workers:
            fresh = not idle
            process, connection = start_worker() if fresh else idle.pop()
            job = queue[0]
            try:
                if not process.is_alive():  # it died after its last answer
                    raise BrokenPipeError
                connection.send(job)
            except OSError as exc:  # then the job goes to a fresh worker
                connection.close()
                process.join()
                if fresh:  # not even a new one takes it: say so rather than start workers forever
                    raise IcsLabError(f"cannot start a worker process ({exc.strerror or exc}, exit status "
                                      f"{process.exitcode}); try --workers 1, which runs in this process") from None
                continue
            queue.pop(0)
            busy[process.sentinel] = (process, connection, job)
            started(job)

    try:
        fill()
        while busy:
            ready = wait([c for _, c, _ in busy.values()] + list(busy))
            ended: list[Outcome] = []
            for sentinel, (process, connection, job) in list(busy.items()):
                if connection in ready or sentinel in ready:
                    del busy[sentinel]
                    try:
                        files, error = connection.recv()  # the answer, if it was sent before any death
                    except (EOFError, OSError):
                        process.join()
                        connection.close()
                        ended.append((job, None, _death(process.exitcode)))
                        continue
                    idle.append((process, connection))
                    ended.append((job, files, error))
            fill()  # before the files are written: the workers do not wait for this process
            yield from ended
    finally:  # done, failed or interrupted: every worker ends now (the finished runs are already written)
        for _, connection in idle:
            try:
                connection.send(None)
            except OSError:
                pass
        for process, _, _ in busy.values():
            process.terminate()
        for process, connection in idle + [(p, c) for p, c, _ in busy.values()]:
            process.join(timeout=5)
            if process.is_alive():
                process.kill()
                process.join()
            connection.close()


def import_ray() -> Any:
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # nothing is sent anywhere
    try:
        import ray
    except ImportError:
        raise IcsLabError("--backend ray needs Ray: pip install 'ics-lab[ray]' (or pip install ray); "
                          "the local backend needs nothing more") from None
    return ray


def on_ray(jobs: list[Job], workers: int | None, address: str | None, started: Callable[[Job], None],
           say: Callable[[str], None] = lambda text: None) -> Iterator[Outcome]:
    """The jobs as Ray tasks: on the cluster at ``address`` (as many at once as ``workers``,
    or as it has cores), or on a local Ray started here with ``workers`` cores and its
    dashboard off. Ray's own services listen on the node's network address, which Ray has
    no setting to keep on localhost: ``say`` is told where."""
    ray = import_ray()
    started_here = not ray.is_initialized()
    if started_here:
        options = {"address": address} if address else {"num_cpus": workers or os.cpu_count() or 1}
        try:
            ray.init(include_dashboard=False, log_to_driver=False, logging_level="ERROR",
                     configure_logging=True, **options)
        except Exception as exc:  # noqa: BLE001 - Ray's own errors, named for the user
            raise IcsLabError(f"--backend ray: cannot start or reach Ray"
                              f"{' at ' + address if address else ''} ({exc})") from None
        if not address:
            say(f"a local Ray started for this sweep (no dashboard); its services listen on "
                f"{ray.util.get_node_ip_address()}, which Ray cannot keep to localhost: on a network you do not "
                "trust, use --backend local")
    if workers is None:  # as many runs at once as Ray has cores
        workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
    remote = ray.remote(num_cpus=1, max_retries=0)(execute)
    queue = list(jobs)
    refs: dict = {}
    try:
        while queue or refs:
            while queue and len(refs) < workers:  # a window of running tasks: "running" is exact
                job = queue.pop(0)
                refs[remote.remote(job)] = job
                started(job)
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                job = refs.pop(ref)  # and the object store may let the files go
                try:
                    yield job, ray.get(ref), None
                except Exception as exc:  # noqa: BLE001 - a RayTaskError wraps the run's own error
                    cause = getattr(exc, "cause", None)
                    yield job, None, error_text(cause if isinstance(cause, BaseException) else exc)
    except BaseException:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started_here:  # a Ray this sweep started ends with it; a cluster or a caller's Ray stays
            ray.shutdown()
