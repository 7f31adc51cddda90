"""The rerun recorder: a run as an ``.rrd`` file for the rerun viewer.

rerun is imported here only, lazily. Entity paths, one set per robot under the
robot's name ``{robot}`` (``task.robots[i].name``: ``robot0``, ``robot1``, ...):

- ``world/walls`` (static line strips) or ``world/grid`` (static boxes: Woods2)
- ``world/{robot}`` (the pose, as a transform) with ``world/{robot}/body`` (static, in
  the robot's frame: a box and an arrow along its heading, in the robot's colour: the
  task's ``layout()["robot_colours"]`` where it gives them, else ROBOT_COLOURS)
- ``world/path/{robot}`` (the position at every step, in the robot's colour; the "path"
  view shows the last PATH_STEPS of them: the trail), ``world/ir/{robot}`` (IR rays as
  arrows in world coordinates, coloured by the IR encoder's level their range falls in where
  the task's layout gives ``ray_levels``, else by distance) and ``world/ir_hits/{robot}``;
  where the layout gives a ``ray_band`` (wall following: the side ray's band), ``world/band/{robot}``
  marks the band on that ray at each step: in the band when the ray's hit point lies on it
- ``world/things/{thing}``: the task's moving things that are not robots (``Task.things``:
  a ball, robots the task drives itself), a point of the thing's radius per step, with
  its colour (``layout()["things"]``) and name static
- ``{robot}/camera`` (image, every ``image_interval`` steps; over it ``{robot}/camera/thirds``,
  the encoder's thirds, and ``{robot}/camera/found``, what it found in each: the labels of
  its bits that are 1 and name a third, ``ball.left``, ``wall_right_third``), ``{robot}/bits``
  (the condition bits; their names once, static, at ``{robot}/bit_names``)
- ``{robot}/now`` (a Markdown document per step, for a person: the step, the action and who
  chose it, the bits that are 1 by name, the band ray's range against its band, and the match
  set as a table of rules, their conditions in bit names, the action set first)
- ``{robot}/rules/match_set`` (one row per step, columns id, condition, action,
  prediction, error, fitness, numerosity, in_action_set), ``{robot}/rules/
  prediction_array``, ``{robot}/decision`` (action and who chose it),
  ``{robot}/events`` (teaching started/ended, budget left, taught rules,
  proximity alarms)
- ``plots/reward/{robot}`` per step; ``plots/{explore,exploit}/{robot}/{figure}`` per problem
  (on the ``step`` timeline at the problem's last step too, so the plots show them on the
  timeline a viewer opens with)

The blueprint (the viewer's layout) is sent when the run begins and, for a file, again when
it ends without the views that got no data (a two-problem run has no exploit figures yet,
Woods2 no camera): every view of a finished recording shows something.

Every field of a step is of the state in which its action was chosen; the step's
reward is the one that action earned. Timelines: ``step``, ``sim_time`` and ``problem``. Saving to a file never spawns a
viewer and sends nothing over the network. Streaming live (``live``) goes to
127.0.0.1 only, through the same recorder (a file and a stream can be written at
once), and sends what is buffered at least every LIVE_SECONDS.
"""

from __future__ import annotations

import math
import re
import shutil
import socket
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa

from ics_lab.display.records import DEFAULT_IMAGE_INTERVAL, RULE_COLUMNS, Recorder, StepRecord
from ics_lab.errors import IcsLabError
from ics_lab.task import ROBOT_COLOURS
from ics_lab.xcs import RuleLog

if TYPE_CHECKING:
    from ics_lab.display.records import RunDescription
    from ics_lab.task import Task

PATH_STEPS = 400  # the trail: the positions of the last steps, shown by the "path" view
FLUSH_STEPS = 2000  # steps buffered before they are sent
FLUSH_IMAGE_BYTES = 32 << 20  # or camera frames buffered
LIVE_SECONDS = 0.1  # streaming live: what is buffered is sent at least this often
# IR rays by the level their range falls in (layout()["ray_levels"]: the encoder's thresholds):
# below the first red, then orange, yellow, green; beyond the last level blue, and a ray
# that sees nothing grey
RAY_LEVEL_COLOURS = np.array([(230, 40, 40), (245, 140, 30), (225, 200, 40), (120, 200, 80), (120, 200, 80)],
                             dtype=np.uint8)
RAY_FAR, RAY_NOTHING = (70, 130, 220), (170, 170, 170)
BAND_COLOUR, BAND_RADIUS = (255, 255, 255), 0.004  # layout()["ray_band"]: the band, on its ray, wider than a ray
NOW_ROWS = 12  # rules in a step's "now" table: the action set first, then the best of the others
# Writing a file: its sink writes in a thread of its own and says nothing of a failed write
# until it is flushed, so a full disk would end the run only at its end. Every SINK_CHECK_SECONDS
# the file system's free space is read (a full one has less than LOW_SPACE), and every
# FLUSH_CHECK_SECONDS (without a live stream, whose failure would look the same) the sink is
# flushed, which fails if a write did: a failed write ends the run within seconds. A flush
# waits for the writes, so it is not asked for more often.
SINK_CHECK_SECONDS = 2.0
FLUSH_CHECK_SECONDS = 8.0
LOW_SPACE = 1 << 16
# --live WHERE: serve (a free port), serve:PORT, web (a browser's page on a free port, and the
# stream), web:PORT, or the URL of a viewer listening on this machine
LIVE_SERVE = re.compile(r"serve(?::(.*))?")
LIVE_WEB = re.compile(r"web(?::(.*))?")
LIVE_URL = re.compile(r"rerun\+http://(?:127\.0\.0\.1|localhost):([^/]*)/proxy")
LIVE_FORMS = ("give serve, serve:PORT, web (rerun's web viewer for a browser), web:PORT, or the URL of a viewer on "
              "this machine, rerun+http://127.0.0.1:PORT/proxy (streams stay on localhost; reach them from another "
              "machine through an ssh tunnel)")


def import_rerun() -> ModuleType:
    try:
        import rerun
        import rerun.blueprint
    except ImportError:
        raise IcsLabError("recording needs rerun-sdk: pip install 'rerun-sdk>=0.41' "
                          "(scripts/setup installs it)") from None
    return rerun


class StepColumns:
    """One robot's steps as columns: scalars in lists, arrays preallocated and filled one
    row per step, the match sets' rules copied by the learner's RuleLog (``row_end[i]``:
    rules up to step i). Used once: rerun reads the sent arrays in place, so they are
    never refilled."""

    def __init__(self, first: StepRecord, capacity: int) -> None:
        self.capacity = capacity
        self.step: list[int] = []
        self.sim_time: list[float] = []
        self.problem: list[int] = []
        self.reward: list[float] = []
        self.action: list[int] = []
        self.decisions: list[tuple[str, str]] = []  # action name, who chose it
        self.pose: list[tuple] | None = None if first.pose is None else []
        self.events: list[tuple[int, str]] = []
        self.row_end = np.empty(capacity, dtype=np.int64)
        self.bits = np.empty((capacity, len(first.bits)), dtype=np.uint8)
        self.pa = np.empty((capacity, len(first.prediction_array)))
        self.ray_start = self.ray_direction = self.ray_length = None
        # the task's things (x, y, radius), world data: in robot 0's columns only (StepRecord.things)
        self.thing_names = tuple(first.things or ())
        self.things = np.empty((capacity, len(self.thing_names), 3)) if self.thing_names else None
        if first.rays is not None:
            k = len(first.rays[0])
            self.ray_start, self.ray_direction = np.empty((capacity, k, 3)), np.empty((capacity, k, 3))
            self.ray_length = np.empty((capacity, k))
        self.rules = RuleLog(len(first.bits), capacity * 64)
        self.n = 0

    @property
    def full(self) -> bool:
        return self.n == self.capacity

    def add(self, r: StepRecord) -> None:
        i = self.n
        things = r.things
        if self.things is not None and (things is None or len(things) != len(self.thing_names)
                                        or not all(name in things for name in self.thing_names)):
            raise IcsLabError(f"Task.things() gave {sorted(things or ())} at step {r.step}, "  # before any column grows
                              f"{sorted(self.thing_names)} before: give the same things at every step")
        self.step.append(r.step)
        self.sim_time.append(r.sim_time)
        self.problem.append(r.problem)
        self.action.append(r.action)
        self.decisions.append((r.action_name, r.chosen_by))
        self.bits[i] = r.bits
        self.pa[i] = r.prediction_array
        if self.pose is not None:
            self.pose.append(r.pose)
        if self.ray_start is not None:
            self.ray_start[i], self.ray_direction[i], self.ray_length[i] = r.rays  # copies of views
        if self.things is not None:
            self.things[i] = [things[name] for name in self.thing_names]
        self.row_end[i] = self.rules.append(r.rules)  # the match set, copied now
        if r.events:
            for event in r.events:
                self.events.append((r.step, event))
        self.n = i + 1


def _one_of_each(ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For ids (non-negative integers): a position of each distinct id, in id order, and
    for every position the index of its id among them (``np.unique``'s return_index and
    return_inverse, without sorting; any occurrence serves, as an id's condition never
    changes)."""
    if len(ids) == 0:
        return ids.astype(np.intp), ids.astype(np.intp)
    low = int(ids.min())
    offset = ids - low
    at = np.full(int(offset.max()) + 1, -1, dtype=np.intp)
    at[offset] = np.arange(len(ids))  # where an id repeats, one of its positions stays
    present = at >= 0
    rank = np.cumsum(present) - 1
    return at[present], rank[offset]


def _extent(layout: dict) -> tuple[float, float, float] | None:
    """The centre (x, y) and size of the task's static geometry (None: it has none)."""
    points = [(x, y) for x0, y0, x1, y1 in layout.get("segments") or () for x, y in ((x0, y0), (x1, y1))]
    points += [(x + dx, y + dy) for x, y, r in layout.get("circles") or () for dx, dy in ((-r, -r), (r, r))]
    points += [(x, y) for x, y, _ in layout.get("cells") or ()]
    if not points:
        return None
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    return (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, max(max(xs) - min(xs), max(ys) - min(ys), 1e-3)


CAMERA_BIT = re.compile(r"(?P<what>[a-z_]+?)(?:\.|_)(?P<where>left|centre|right)(?:_third)?")
THIRDS = {"left": 0, "centre": 1, "right": 2}


def _camera_bits(bit_names: Sequence[str]) -> list[tuple[int, int, str]]:
    """The bits a camera encoder sets for a third of the image: (bit, third, what it found)."""
    found = []
    for j, name in enumerate(bit_names):
        match = CAMERA_BIT.fullmatch(name)
        if match:
            found.append((j, THIRDS[match["where"]], match["what"]))
    return found


def _groups(bit_names: list[str]) -> list[tuple[str, list[int]]]:
    """The bits by group, in order: a bit's group is its name before the first ``<`` or ``.``
    (``ir_left<0.02`` and ``ir_left<0.04``: ``ir_left``; ``ball.held``: ``ball``)."""
    groups: dict[str, list[int]] = {}
    for j, name in enumerate(bit_names):
        groups.setdefault(re.split(r"[<.]", name, maxsplit=1)[0], []).append(j)
    return list(groups.items())


def _strings(texts: list[str], codes: np.ndarray) -> pa.Array:
    """An Arrow string column: row i is ``texts[codes[i]]``."""
    return pa.array(texts, type=pa.string()).take(pa.array(codes, type=pa.int32()))


def _texts(chars: np.ndarray, rows: np.ndarray) -> pa.Array:
    """An Arrow string column of equal-length ASCII texts: row i is ``chars[rows[i]]``
    (``chars``: one text per row, as character codes)."""
    width = chars.shape[1]
    data = np.ascontiguousarray(chars).view(f"V{width}").ravel().take(rows)  # one copy of each text's bytes
    offsets = np.arange(len(rows) + 1, dtype=np.int32) * width
    return pa.StringArray.from_buffers(len(rows), pa.py_buffer(offsets), pa.py_buffer(data))


class RerunRecorder(Recorder):
    """Writes every step of a run to ``path`` (an .rrd file)."""

    active = True

    def __init__(self, path: str | Path | None, image_interval: int = DEFAULT_IMAGE_INTERVAL,
                 application: str = "ics-lab", live: str | None = None, view: str | None = None,
                 focus: str | None = None, modes: tuple[str, ...] = ("exploit", "explore")) -> None:
        if image_interval < 0:
            raise IcsLabError(f"image interval {image_interval} is invalid: use 0 (no images) or more steps")
        if path is None and live is None:
            raise IcsLabError("a recorder needs a file to write or a live stream (--record, --live)")
        self.rr = import_rerun()
        self.path = None if path is None else Path(path)
        self.image_interval = image_interval
        # The layout: None, every view; "sensors", what robot ``focus`` senses (its IR rays and
        # hits in place of the arena, its camera); "world", the arena from above (ics-lab teach --view).
        self.view, self.focus = view, focus
        self.modes = modes  # the kinds of problem the run has: each has its plot (a teaching session: explore)
        self.live_url: str | None = None
        self.web_url: str | None = None  # with --live web: the browser's page
        self.web_ports: list[int] = []  # and the ports a laptop's ssh tunnel needs
        self._web = None
        self.live = live is not None
        self.rec = self.rr.RecordingStream(application)
        sinks = []
        if live is not None:
            sinks.append(self._live_sink(live))
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(self.rr.FileSink(str(self.tmp_path)))
        try:
            self.rec.set_sinks(*sinks)  # a server sink binds its port here
        except RuntimeError as exc:
            if self.path is not None:
                self.tmp_path.unlink(missing_ok=True)
            if not self.live:
                raise
            raise IcsLabError(f"--live {live}: cannot stream there ({exc}); pick another port "
                              "(serve:PORT), or --live serve for a free one") from None
        if live is not None and LIVE_WEB.fullmatch(live):
            self._serve_page(web_page_port(live))
        self._columns: dict[int, StepColumns] = {}  # per robot
        self._robot_step: dict[int, int] = {}  # per robot, its last step recorded
        self._full = False  # a robot's columns are full: send
        self._figures: list[tuple] = []
        self._late_events: dict[int, list[tuple[int, str]]] = {}  # per robot: (step, text), see events()
        self._images: list[tuple] = []
        self._image_bytes = 0
        self._last_step = 0
        self._last_send = self._last_check = self._last_file_flush = time.perf_counter()
        self._ray_reach = None
        self._ray_levels: np.ndarray | None = None
        self._ray_band: tuple[int, str, float, float] | None = None  # layout()["ray_band"]: ray, name, low, high
        self._task_name = ""
        self._names: list[str] = []  # the robots' names: their entity paths
        self._colours: list[tuple[int, int, int]] = []  # the robots' colours (their paths are sent in them)
        self._task: Task | None = None
        self._extent: tuple[float, float, float] | None = None  # the arena's centre and size
        self._camera_bits: dict[int, list[tuple[int, int, str]]] = {}  # per robot: see _camera_bits
        self._sent: set[str] = set()  # entities that got data (the final blueprint keeps their views)
        self._styled: set[str] = set()  # figure series given their style
        self._condition_names: dict[tuple[int, str], str] = {}  # (robot, condition's text): it in bit names
        self._bit_groups: dict[int, list[tuple[str, list[int]]]] = {}  # per robot (see _groups)

    def _live_sink(self, live: str):
        """A server sink on 127.0.0.1 or a sink to a viewer there (see ``live_address``)."""
        serve, port = live_address(live)
        self.live_url = f"rerun+http://127.0.0.1:{port}/proxy"  # the address checked (localhost may be ::1)
        if serve:
            # localhost only, whatever rerun's default; rerun 0.47 renamed the sink (the old name is deprecated)
            server_sink = getattr(self.rr, "RelayServerSink", None) or self.rr.GrpcServerSink
            return server_sink("127.0.0.1", port)
        return self.rr.GrpcSink(self.live_url)

    def _serve_page(self, page_port: int) -> None:
        """rerun's web viewer on ``page_port`` of 127.0.0.1, showing the live stream, from this
        process (ics_lab.display.web): it ends with the recorder."""
        import contextlib

        from ics_lab.display.viewer import serving_web_viewer
        from ics_lab.display.web import PageServer, page_url

        stack = contextlib.ExitStack()
        rerun_page = stack.enter_context(serving_web_viewer())
        stack.enter_context(PageServer(page_port, rerun_page))
        self._web = stack
        self.web_url = page_url(page_port, self.live_url)
        self.web_ports = [page_port, int(self.live_url.rsplit(":", 1)[1].split("/", 1)[0])]

    @property
    def tmp_path(self) -> Path:
        return self.path.with_name(f".{self.path.name}.tmp")

    # -- layout ---------------------------------------------------------------------

    def begin_run(self, task: Task, spec: RunDescription) -> None:
        rr, rec = self.rr, self.rec
        self._task = task
        layout = task.layout() if hasattr(task, "layout") else {}
        self._extent = _extent(layout)
        rec.send_blueprint(self._blueprint(task))
        self._task_name = spec.task
        self._names = [robot.name for robot in task.robots]
        self._ray_reach = layout.get("ray_reach")  # rays are coloured by length / reach
        levels = layout.get("ray_levels") or ()  # or by the IR encoder's levels
        self._ray_levels = np.array(sorted(levels)[:len(RAY_LEVEL_COLOURS) - 1], dtype=float) if levels else None
        band = layout.get("ray_band")
        self._ray_band = (int(band["ray"]), str(band["name"]), float(band["low"]), float(band["high"])) if band else None
        if layout.get("segments"):
            strips = [[(x0, y0, 0.0), (x1, y1, 0.0)] for x0, y0, x1, y1 in layout["segments"]]
            rec.log("world/walls", rr.LineStrips3D(strips, colors=(217, 140, 77)), static=True)
        if layout.get("circles"):
            circles = [[(x + r * math.cos(a), y + r * math.sin(a), 0.0) for a in np.linspace(0, 2 * math.pi, 25)]
                       for x, y, r in layout["circles"]]
            rec.log("world/pillars", rr.LineStrips3D(circles, colors=(217, 140, 77)), static=True)
        if layout.get("cells"):
            colours = {"rock": (120, 90, 60), "food": (60, 180, 75)}
            cells = layout["cells"]
            rec.log("world/grid", rr.Boxes3D(centers=[(x, y, 0.0) for x, y, _ in cells],
                                             half_sizes=[(0.45, 0.45, 0.05)] * len(cells),
                                             colors=[colours.get(kind, (200, 200, 200)) for _, _, kind in cells]),
                    static=True)
        rec.log("run", rr.TextDocument(f"task {spec.task}, teacher {spec.teacher}, seed {spec.seed}, "
                                       f"{spec.problems} problems"), static=True)
        for name, colour in (layout.get("things") or {}).items():  # the positions come per step
            rec.log(f"world/things/{name}", rr.Points3D.from_fields(colors=[colour], labels=[name]), static=True)
        radius = layout.get("robot_radius", 0.05)
        colours = layout.get("robot_colours")
        if colours is not None and len(colours) != len(task.robots):
            raise IcsLabError(f"task {spec.task!r}: layout()['robot_colours'] gives {len(colours)} colours for "
                              f"{len(task.robots)} robots: give one (R, G, B) per robot")
        self._colours = []
        self._camera_bits = {i: _camera_bits(robot.bit_names) for i, robot in enumerate(task.robots)} \
            if getattr(task, "has_camera", False) else {}
        for i, robot in enumerate(task.robots):
            colour = tuple(colours[i]) if colours is not None else ROBOT_COLOURS[i % len(ROBOT_COLOURS)]
            rec.log(f"{robot.name}/bit_names", rr.TextDocument("\n".join(robot.bit_names)), static=True)
            self._colours.append(colour)
            rec.log(f"world/{robot.name}/body", rr.Boxes3D(half_sizes=[(radius, radius, radius / 2)], colors=colour),
                    static=True)
            rec.log(f"world/{robot.name}/body/heading", rr.Arrows3D(
                origins=[(0.0, 0.0, radius / 2)], vectors=[(2 * radius, 0.0, 0.0)], colors=colour), static=True)

    def _blueprint(self, task: Task, has_data: Any = None) -> Any:
        """The layout; ``has_data(entity)``: whether an entity prefix got data (None: every view)."""
        rrb = self.rr.blueprint
        names = [robot.name for robot in task.robots]
        keep = (lambda *entities: True) if has_data is None else \
            (lambda *entities: any(has_data(entity) for entity in entities))
        steps_back = rrb.TimeRangeBoundary.cursor_relative(seq=-PATH_STEPS)
        above = {}
        if self._extent is not None:  # the arena from above, north up
            x, y, size = self._extent
            above = {"eye_controls": rrb.EyeControls3D(position=(x, y - 0.05 * size, 1.2 * size), look_target=(x, y, 0.0),
                                                       eye_up=(0.0, 0.0, 1.0))}
        left = [rrb.Spatial3DView(origin="world", name="world (from above)", contents=["$origin/**", "- $origin/path/**"],
                                  **above),
                rrb.Spatial3DView(origin="world", name=f"path (last {PATH_STEPS} steps)", **above,
                                  contents=["$origin/walls", "$origin/pillars", "$origin/grid", "$origin/path/**",
                                            "$origin/things/**",  # a ball's trail too
                                            *[f"$origin/{name}/**" for name in names]],
                                  time_ranges=rrb.VisibleTimeRange("step", start=steps_back,
                                                                   end=rrb.TimeRangeBoundary.cursor_relative()))]
        if self.view == "sensors":
            me = self.focus or names[0]
            left = [rrb.Spatial3DView(origin="world", name=f"what {me} senses (IR rays and hits)",
                                      contents=[f"$origin/ir/{me}", f"$origin/ir_hits/{me}", f"$origin/band/{me}",
                                                f"$origin/{me}/**"])]
        elif self.view == "world":
            left = left[:1]
        if getattr(task, "has_camera", False):
            cameras = [rrb.Spatial2DView(origin=f"{name}/camera", name=f"{name} view") for name in names
                       if keep(f"{name}/camera")]
            if cameras:
                left.append(cameras[0] if len(cameras) == 1 else rrb.Tabs(*cameras, name="robot views"))
        rules = []
        for name in names:
            views = [(view, share) for view, share, entity in (
                (rrb.TextDocumentView(origin=f"{name}/now", name=f"{name}: now (what it senses, its rules, who chose)"),
                 3, f"{name}/now"),
                (rrb.TimeSeriesView(origin=f"{name}/rules/prediction_array", name=f"{name}: prediction array"),
                 1, f"{name}/rules/prediction_array"),
                (rrb.TextLogView(origin=name, name=f"{name}: decisions and events"), 1, f"{name}/decision"),
            ) if keep(entity)]
            rules.append(rrb.Vertical(*[view for view, _ in views], row_shares=[share for _, share in views],
                                      name=name))
        main = (getattr(task, "summary_metrics", None) or ("steps",))[0]  # the task's main figure
        plots = [view for view, entities in (
            *((rrb.TimeSeriesView(origin=f"plots/{mode}", name=f"{mode} problems: {main}",
                                  contents=[f"$origin/{name}/{main}" for name in names]),
               [f"plots/{mode}/{name}/{main}" for name in names]) for mode in self.modes),
            (rrb.TimeSeriesView(origin="plots/explore", name="rules (macroclassifiers)",
                                contents=[f"$origin/{name}/macro_size" for name in names]),
             [f"plots/explore/{name}/macro_size" for name in names]),
            (rrb.TimeSeriesView(origin="plots/reward", name="reward per step"), ["plots/reward"])) if keep(*entities)]
        columns = [rrb.Vertical(*left), rules[0] if len(rules) == 1 else rrb.Tabs(*rules)]
        if plots:
            columns.append(rrb.Vertical(*plots))
        return rrb.Blueprint(rrb.Horizontal(*columns), collapse_panels=False)

    def _send(self, entity: str, indexes: list, columns: Any) -> None:
        self.rec.send_columns(entity, indexes=indexes, columns=columns)
        self._sent.add(entity)

    def _has_data(self, prefix: str) -> bool:
        return any(entity == prefix or entity.startswith(prefix + "/") for entity in self._sent)

    # -- steps ------------------------------------------------------------------------
    # Each robot's steps are written into preallocated columns (StepColumns) and sent
    # with rerun's send_columns every FLUSH_STEPS steps and at the end: a few calls per
    # entity, whatever the number of steps, and no per-step objects kept alive.

    def step(self, record: StepRecord) -> None:
        columns = self._columns.get(record.robot)
        if columns is None:
            if record.rays is not None and not self._ray_reach:
                raise IcsLabError(f"task {self._task_name!r} gives IR rays but no layout()['ray_reach']: give the "
                                  "length of a ray that sees nothing (rays are (starts, directions, lengths))")
            if record.rays is not None and self._ray_band is not None \
                    and not 0 <= self._ray_band[0] < len(record.rays[2]):
                raise IcsLabError(f"task {self._task_name!r}: layout()['ray_band'] names ray {self._ray_band[0]}, but "
                                  f"its robots have {len(record.rays[2])} rays: give the index of one of them")
            columns = self._columns[record.robot] = StepColumns(record, FLUSH_STEPS)
        columns.add(record)
        self._robot_step[record.robot] = record.step
        self._full |= columns.full
        if record.image is not None:
            self._images.append((record.robot, record.step, record.sim_time, record.problem, record.image,
                                 self._found(record.robot, record.bits)))
            self._image_bytes += record.image.nbytes

    def rewards(self, rewards: np.ndarray) -> None:
        values = rewards.tolist()
        for robot, columns in self._columns.items():
            columns.reward.append(values[robot])
        if self._due():
            self._flush()

    def events(self, robot: int, texts: list[str]) -> None:
        """Events a problem's end brought, at the robot's last step: sent with the next steps,
        after that step's own events (a reader orders one step's rows as they were sent)."""
        if robot not in self._robot_step:
            return
        step = self._robot_step[robot]
        self._late_events.setdefault(robot, []).extend((step, text) for text in texts)

    def _due(self) -> bool:
        """Whether the buffered steps are sent now: every FLUSH_STEPS steps, when the camera
        frames fill FLUSH_IMAGE_BYTES, and when streaming live every LIVE_SECONDS."""
        if self._full or self._image_bytes >= FLUSH_IMAGE_BYTES:
            return True
        since = time.perf_counter() - self._last_send
        return (self.live and since >= LIVE_SECONDS) or (self.path is not None and since >= SINK_CHECK_SECONDS)

    def _flush(self) -> None:
        if self.path is not None:  # a full file system before anything more is sent: once rerun's
            self._check_space()   # writer has failed, a send may wait for it for ever
        self._last_send = time.perf_counter()
        self._full = False
        for robot, columns in self._columns.items():
            if columns.n:
                self._last_step = int(columns.step[columns.n - 1])
                self._send_steps(robot, columns)
        # rerun keeps (without copying) the arrays it was given until it has written them:
        # the next steps go into new columns.
        self._columns = {}
        for robot, late in self._late_events.items():
            self._send(f"{self._names[robot]}/events", indexes=[self.rr.TimeColumn("step", sequence=np.array(
                [step for step, _ in late]))], columns=self.rr.TextLog.columns(
                text=[text for _, text in late], level=["WARN" if "alarm" in text else "INFO" for _, text in late]))
        self._late_events = {}
        if self._figures:
            self._send_figures(self._figures)
            self._figures = []
        if self._images:
            self._send_images(self._images)
            self._images, self._image_bytes = [], 0
        if self.path is not None and self._last_send - self._last_check >= SINK_CHECK_SECONDS:
            self._last_check = self._last_send
            self._check_file()

    def _free_bytes(self) -> int | None:
        try:
            return shutil.disk_usage(self.path.parent).free
        except OSError:
            return None

    def _check_space(self) -> None:
        free = self._free_bytes()
        if free is not None and free < LOW_SPACE:
            raise self._write_failed("no space left on device")

    def _check_file(self) -> None:
        """Whether the file sink's writes went through (the comment on SINK_CHECK_SECONDS)."""
        if self.live or self._last_send - self._last_file_flush < FLUSH_CHECK_SECONDS:
            return
        self._last_file_flush = self._last_send
        try:
            self.rec.flush()
        except RuntimeError as exc:
            raise self._write_failed(str(exc)) from None

    def _write_failed(self, why: str) -> IcsLabError:
        """The error of a recording that could not be written; its partial file is removed (it
        is no recording), which also gives back the space it took."""
        free = self._free_bytes()
        try:
            held = self.tmp_path.stat().st_size
            self.tmp_path.unlink()
        except OSError:
            held = None
        if free is not None and free < LOW_SPACE:
            why = f"no space left on device: {free / 1e6:.2f} MB free on its file system"
        else:
            why = f"the writer stopped: {why}; {free / 1e6:.1f} MB free" if free is not None else why
        kept = "" if held is None else f"; the partial recording ({held / 1e6:.1f} MB) is removed"
        return IcsLabError(f"--record {self.path}: writing the recording failed ({why}){kept}; free some space, or "
                           "record into a folder on another disk (--out)")

    def _index(self, steps: np.ndarray, sim_times: np.ndarray, problems: np.ndarray) -> list:
        """The three timelines (given as numpy arrays: rerun converts those at once)."""
        rr = self.rr
        return [rr.TimeColumn("step", sequence=np.asarray(steps)),
                rr.TimeColumn("sim_time", duration=np.asarray(sim_times, dtype=float)),
                rr.TimeColumn("problem", sequence=np.asarray(problems))]

    def _send_steps(self, robot: int, c: StepColumns) -> None:
        rr = self.rr
        n = c.n
        action = np.array(c.action, dtype=np.int64)
        index = self._index(np.array(c.step, dtype=np.int64), np.array(c.sim_time),
                            np.array(c.problem, dtype=np.int64))
        p = self._names[robot]
        reward = c.reward[:n] + [math.nan] * (n - len(c.reward))  # a run that failed mid-step
        self._send(f"plots/reward/{p}", indexes=index,
                         columns=rr.Scalars.columns(scalars=np.array(reward, dtype=float)))
        kinds: dict[tuple[str, str], int] = {}
        codes = [kinds.setdefault(decision, len(kinds)) for decision in c.decisions]
        self._send(f"{p}/decision", indexes=index, columns=rr.TextLog.columns(
            text=_strings([f"{name} by {who}" for name, who in kinds], codes), level=_strings(["INFO"], [0] * n)))
        # AnyValues columns are handed over as Arrow arrays: from numpy, rerun would
        # convert them element by element.
        n_bits = c.bits.shape[1]
        self._send(f"{p}/bits", indexes=index, columns=rr.AnyValues.columns(
            bits=pa.array(c.bits[:n].ravel())).partition([n_bits] * n))
        rows = int(c.row_end[n - 1])
        lengths = np.diff(c.row_end[:n], prepend=0)
        rules = c.rules.columns(rows)
        ids, actions = rules["id"], rules["action"]
        one, inverse = _one_of_each(ids)  # each rule's text is made once
        conditions = _texts(c.rules.conditions(one), inverse)
        chosen = np.repeat(action, lengths)
        values = {"id": ids.astype(np.uint32), "condition": conditions, "action": actions.astype(np.uint16),
                  # float32 is exact to 7 digits and halves the file
                  "prediction": rules["prediction"].astype(np.float32),
                  "error": rules["error"].astype(np.float32), "fitness": rules["fitness"].astype(np.float32),
                  "numerosity": rules["numerosity"].astype(np.uint32),
                  "in_action_set": (actions == chosen).astype(np.uint8)}  # 1: in [A]
        self._send(f"{p}/rules/match_set", indexes=index, columns=rr.AnyValues.columns(
            **{name: values[name] if name == "condition" else pa.array(values[name]) for name in RULE_COLUMNS}
        ).partition(lengths.tolist()))
        self._send(f"{p}/now", indexes=index, columns=rr.TextDocument.columns(
            text=self._now_documents(robot, c, rules, inverse, one, conditions, lengths),
            media_type=["text/markdown"] * n))
        k = c.pa.shape[1]
        self._send(f"{p}/rules/prediction_array", indexes=index, columns=rr.Scalars.columns(
            scalars=np.nan_to_num(c.pa[:n], nan=0.0).ravel()).partition([k] * n))
        if c.pose is not None:
            poses = np.array(c.pose, dtype=float)
            half = poses[:, 2] / 2.0  # yaw about z as quaternions (x, y, z, w)
            zeros = np.zeros(n)
            translation = np.column_stack([poses[:, 0], poses[:, 1], zeros])
            self._send(f"world/{p}", indexes=index, columns=rr.Transform3D.columns(
                translation=translation, quaternion=np.column_stack([zeros, zeros, np.sin(half), np.cos(half)])))
            # the trail in the robot's colour, sent with each position (a static colour would add a row)
            self._send(f"world/path/{p}", indexes=index, columns=rr.Points3D.columns(
                positions=translation, colors=np.tile(np.array(self._colours[robot], dtype=np.uint8), (n, 1))))
        if c.things is not None:  # robot 0's columns: the things at its steps, one row per step
            zeros = np.zeros(n)
            for j, name in enumerate(c.thing_names):
                self._send(f"world/things/{name}", indexes=index, columns=rr.Points3D.columns(
                    positions=np.column_stack([c.things[:n, j, 0], c.things[:n, j, 1], zeros]),
                    radii=c.things[:n, j, 2].astype(np.float32)))
        if c.ray_start is not None:
            per_step = c.ray_start.shape[1]
            starts = c.ray_start[:n].reshape(-1, 3)
            ray_lengths = c.ray_length[:n].ravel()
            vectors = c.ray_direction[:n].reshape(-1, 3) * ray_lengths[:, None]
            ends = starts + vectors
            fraction = np.clip(ray_lengths / self._ray_reach, 0.0, 1.0)
            if self._ray_levels is not None:  # by the encoder's level: nearest red, then orange, yellow, green; nothing grey
                colours = RAY_LEVEL_COLOURS[np.searchsorted(self._ray_levels, ray_lengths, side="right")
                                            .clip(0, len(self._ray_levels))]
                colours[fraction >= 1.0] = RAY_NOTHING
                colours[(fraction < 1.0) & (ray_lengths >= self._ray_levels[-1])] = RAY_FAR
            else:
                colours = np.column_stack([255 * (1 - fraction), 200 * fraction,
                                           np.full(len(fraction), 60)]).astype(np.uint8)
            self._send(f"world/ir/{p}", indexes=index, columns=rr.Arrows3D.columns(
                origins=starts, vectors=vectors, colors=colours).partition([per_step] * n))
            hit = fraction < 1.0
            self._send(f"world/ir_hits/{p}", indexes=index, columns=rr.Points3D.columns(
                positions=ends[hit]).partition(hit.reshape(n, per_step).sum(axis=1).tolist()))
            if self._ray_band is not None:  # the band on its ray: the ray's hit point on it is in the band
                j, _, low, high = self._ray_band
                start, direction = c.ray_start[:n, j], c.ray_direction[:n, j]
                self._send(f"world/band/{p}", indexes=index, columns=rr.LineStrips3D.columns(
                    strips=np.stack([start + low * direction, start + high * direction], axis=1),  # (n, 2, 3): a strip a row
                    colors=np.tile(np.array(BAND_COLOUR, dtype=np.uint8), (n, 1)),
                    radii=np.full(n, BAND_RADIUS, dtype=np.float32)))
        if c.events:
            steps = np.array([step for step, _ in c.events])
            texts = [text for _, text in c.events]
            self._send(f"{p}/events", indexes=[rr.TimeColumn("step", sequence=steps)],
                             columns=rr.TextLog.columns(text=texts, level=["WARN" if "alarm" in t else "INFO"
                                                                           for t in texts]))

    def _found(self, robot: int, bits: np.ndarray) -> list[tuple[int, int, str]]:
        """What the camera encoder found in a frame, from its bits that are 1: (third, row,
        label) for each bit named for a third of the image (``ball.left``, ``opp_goal.centre``,
        ``wall_right_third``), the rows of one third stacked."""
        found, rows = [], [0, 0, 0]
        for j, third, what in self._camera_bits.get(robot, ()):
            if bits[j]:
                found.append((third, rows[third], what))
                rows[third] += 1
        return found

    def _now_documents(self, robot: int, c: StepColumns, rules: dict[str, np.ndarray], inverse: np.ndarray,
                       one: np.ndarray, conditions: pa.Array, lengths: np.ndarray) -> list[str]:
        """Each step's Markdown document for ``{robot}/now`` (see the module docstring). What
        repeats is made once: a rule's action and condition cells per distinct rule, the
        senses line per distinct input, the legend per robot."""
        task = self._task
        bit_names = list(task.robots[robot].bit_names) if task is not None else []
        action_names = list(task.robots[robot].action_names) if task is not None else []
        texts = conditions.take(pa.array(one.astype(np.int64))).to_pylist() if len(one) else []
        actions = rules["action"].tolist()
        rule_actions = [actions[position] for position in one.tolist()]
        cells = [f"{action_names[act] if act < len(action_names) else act} | "  # one per distinct rule
                 f"{self._named_condition(robot, text, bit_names)} | " for act, text in zip(rule_actions, texts)]
        prediction, error = rules["prediction"].tolist(), rules["error"].tolist()
        fitness, numerosity = rules["fitness"].tolist(), rules["numerosity"].tolist()
        which = inverse.tolist()
        legend = self._legend(robot, bit_names)
        senses: dict[bytes, str] = {}
        band = self._band_lines(c)
        documents = []
        start = 0
        for i in range(c.n):
            end = start + int(lengths[i])
            action = c.action[i]
            name, who = c.decisions[i]
            bits = c.bits[i]
            sensed = senses.get(bits.tobytes())
            if sensed is None:
                ones = [bit_names[j] if j < len(bit_names) else str(j) for j in np.flatnonzero(bits).tolist()]
                sensed = senses[bits.tobytes()] = "senses (the bits that are 1): " + (
                    ", ".join(f"`{b}`" for b in ones) if ones else "none")
            if band is not None:
                sensed += "\n\n" + band[i]
            chosen = [r for r in range(start, end) if actions[r] == action]
            others = [r for r in range(start, end) if actions[r] != action]
            chosen.sort(key=prediction.__getitem__, reverse=True)
            others.sort(key=prediction.__getitem__, reverse=True)
            lines = [f"**step {c.step[i]}**, problem {c.problem[i]}: **{name}**, chosen by **{who}**", "", sensed, "",
                     f"match set: {end - start} rule{'' if end - start == 1 else 's'} (● the action set)", "",
                     "| | action | condition | prediction | error | fitness | n |", "|---|---|---|---:|---:|---:|---:|"]
            shown = [("●", r) for r in chosen[:NOW_ROWS]] + [("", r) for r in others[:max(NOW_ROWS - len(chosen), 0)]]
            lines += [f"| {mark} | {cells[which[r]]}{prediction[r]:.1f} | {error[r]:.1f} | {fitness[r]:.3f} | "
                      f"{numerosity[r]} |" for mark, r in shown]
            if end - start > len(shown):
                lines.append(f"\n{end - start - len(shown)} more, of lower prediction (every rule: "
                             f"{self._names[robot]}/rules/match_set)")
            lines.append(legend)
            documents.append("\n".join(lines))
            start = end
        return documents

    def _band_lines(self, c: StepColumns) -> list[str] | None:
        """Per step, the band ray's range against its band (``layout()["ray_band"]``), or None."""
        if self._ray_band is None or c.ray_length is None:
            return None
        j, name, low, high = self._ray_band
        span = f"the band {1000 * low:.1f}-{1000 * high:.1f} mm"  # the range alone (a task may ask more of a step)
        lines = []
        for reading in c.ray_length[:c.n, j].tolist():
            if reading >= self._ray_reach:
                lines.append(f"`{name}` sees nothing: range outside {span}")
            else:
                where = "inside" if low <= reading <= high else "outside"
                lines.append(f"`{name}` reads {1000 * reading:.2f} mm: range {where} {span}")
        return lines

    def _legend(self, robot: int, bit_names: list[str]) -> str:
        groups = [(group, members) for group, members in _groups(bit_names) if len(members) > 1]
        return "\nbit groups, one digit per bit: " + "; ".join(
            f"{group} = {' '.join(bit_names[j][len(group):] for j in members)}" for group, members in groups)

    def _named_condition(self, robot: int, text: str, bit_names: list[str]) -> str:
        """A condition's text (``01#...``) in bit names, by group (the name before its first
        ``<`` or ``.``): a group with one or two bits specified names them (``ball.held``, ``not
        ball.seen``), one with more gives its pattern (``ir_right45 #111``: see ``_groups``)."""
        key = (robot, text)
        named = self._condition_names.get(key)
        if named is None:
            parts = []
            groups = self._bit_groups.get(robot)
            if groups is None:
                groups = self._bit_groups[robot] = _groups(bit_names)
            for group, members in groups:
                specified = [j for j in members if j < len(text) and text[j] != "#"]
                if not specified:
                    continue
                if len(specified) <= 2 or len(members) == 1:
                    parts += [bit_names[j] if text[j] == "1" else f"not {bit_names[j]}" for j in specified]
                else:
                    parts.append(f"{group} {''.join(text[j] for j in members)}")
            named = ", ".join(parts) if parts else "any input"
            if len(self._condition_names) > 200_000:
                self._condition_names.clear()
            self._condition_names[key] = named
        return named

    def _send_images(self, images: list) -> None:
        rr = self.rr
        groups: dict[tuple, list] = {}
        for image in images:
            groups.setdefault((image[0], image[4].shape), []).append(image)
        for (robot, shape), group in groups.items():
            height, width = shape[:2]
            channels = shape[2] if len(shape) == 3 else 1
            image_format = rr.components.ImageFormat(width=width, height=height,
                                                     color_model={1: "L", 3: "RGB", 4: "RGBA"}[channels],
                                                     channel_datatype="U8")
            index = self._index(*zip(*[g[1:4] for g in group]))
            camera = f"{self._names[robot]}/camera"
            self._send(camera, indexes=index,
                       columns=rr.Image.columns(buffer=np.stack([g[4] for g in group]).reshape(len(group), -1),
                                                format=[image_format] * len(group)))
            if self._camera_bits.get(robot):  # the encoder's thirds, and what it found in each
                if camera not in self._styled:
                    self._styled.add(camera)
                    self.rec.log(f"{camera}/thirds", rr.LineStrips2D(
                        [[(width * k / 3, 0), (width * k / 3, height)] for k in (1, 2)], colors=(255, 255, 255),
                        radii=0.25), static=True)
                labels = [g[5] for g in group]
                self._send(f"{camera}/found", indexes=index, columns=rr.Points2D.columns(
                    positions=np.array([(width * (k + 0.5) / 3, height * (0.12 + 0.16 * row))
                                        for found in labels for k, row, _ in found], dtype=np.float32).reshape(-1, 2),
                    labels=[text for found in labels for _, _, text in found],
                    radii=np.full(sum(len(f) for f in labels), 0.5, dtype=np.float32)).partition(
                        [len(f) for f in labels]))

    def end_problem(self, problem: int, mode: str, figures: dict[str, dict[str, float]]) -> None:
        self._figures.append((problem, max(self._robot_step.values(), default=0), mode, figures))

    def _send_figures(self, rows: list) -> None:
        rr, rec = self.rr, self.rec
        series: dict[str, tuple[list, list, list]] = {}
        for problem, step, mode, per_robot in rows:
            for robot, figures in per_robot.items():
                for name, value in figures.items():
                    if value == value:  # NaN: nothing to plot
                        problems, steps, values = series.setdefault(f"plots/{mode}/{robot}/{name}", ([], [], []))
                        problems.append(problem)
                        steps.append(step)
                        values.append(float(value))
        for entity, (problems, steps, values) in series.items():
            if entity not in self._styled:  # a line with a mark at each problem: one problem shows too
                self._styled.add(entity)
                label = " ".join(entity.split("/")[-2:])  # robot and figure
                rec.log(entity, rr.SeriesLines(names=label), rr.SeriesPoints(names=label, marker_sizes=3.0),
                        static=True)
            self._send(entity, indexes=[rr.TimeColumn("problem", sequence=np.array(problems)),
                                        rr.TimeColumn("step", sequence=np.array(steps))],
                       columns=rr.Scalars.columns(scalars=np.array(values)))

    def fail(self, reason: str) -> None:
        """Keep what was recorded, with the reason as the last event (a failed run is worth
        a look). Best effort: a failure here must not hide the one that stopped the run."""
        try:
            last = max((int(c.step[c.n - 1]) for c in self._columns.values() if c.n), default=self._last_step)
            self._flush()  # the steps and their events first: the reason comes after them
            self.rec.set_time("step", sequence=last)
            for name in self._names or ["run"]:
                self.rec.log(f"{name}/events", self.rr.TextLog(reason, level="ERROR"))
            self.close()
        except Exception:  # noqa: BLE001
            if self.path is not None:
                self.tmp_path.unlink(missing_ok=True)

    def close(self) -> None:
        """Send what is buffered, finish the file and move it into place (written to a
        temporary name until then, so a killed process leaves no half recording)."""
        self._flush()
        if self.path is not None and self._task is not None:  # every view of the file with data
            self.rec.send_blueprint(self._blueprint(self._task, self._has_data))
        try:
            self.rec.flush()
        except RuntimeError as exc:  # the live viewer went away: the run and its file matter more
            if not self.live:
                raise self._write_failed(str(exc)) from None
            free = self._free_bytes() if self.path is not None else None
            if free is not None and free < LOW_SPACE:
                raise self._write_failed(f"{exc}; no space left on device") from None
            print(f"ics-lab: warning: --live {self.live_url}: the stream was cut ({exc}); the run went on "
                  "without it", file=sys.stderr, flush=True)
        self.rec.disconnect()
        if self._web is not None:
            self._web.close()
            self._web = None
        if self.path is not None:
            self.tmp_path.replace(self.path)


def check_live_form(live: str) -> None:
    """The form of a --live value (serve, serve:PORT, web, web:PORT or a localhost URL), checked
    without touching the network: whether a viewer listens, or a port is free, ``live_address``
    tells."""
    form = LIVE_SERVE.fullmatch(live) or LIVE_WEB.fullmatch(live) or LIVE_URL.fullmatch(live)
    if not form:
        raise IcsLabError(f"--live {live}: {LIVE_FORMS}")
    if form.group(1) is not None:
        _port(form.group(1), live)


def web_page_port(live: str) -> int | None:
    """For --live web or web:PORT, the port of the browser's page (checked free: PORT, else
    9090 or a free one); None for the other forms."""
    web = LIVE_WEB.fullmatch(live)
    if web is None:
        return None
    from ics_lab.display.viewer import WEB_PORT, free_port

    wanted = None if web.group(1) is None else _port(web.group(1), live)
    try:
        return free_port(wanted, f"--live {live}", WEB_PORT)
    except IcsLabError as exc:
        raise IcsLabError(str(exc).replace("leave --port out", "use --live web")) from None


def live_address(live: str) -> tuple[bool, int]:
    """Check a --live value before anything is written: (serve, port). ``serve`` or
    ``serve:PORT``: host a stream on 127.0.0.1 that viewers connect to (a free port, or
    PORT if no other program holds it); a ``rerun+http://127.0.0.1:PORT/proxy`` URL: send
    to a viewer listening there (it must be listening now). Needs no rerun import."""
    check_live_form(live)
    if LIVE_WEB.fullmatch(live):  # the stream on a free port, beside the page's
        web_page_port(live)
        return True, _free_port(None, live)
    serve = LIVE_SERVE.fullmatch(live)
    if serve:
        return True, _free_port(None if serve.group(1) is None else int(serve.group(1)), live)
    port = int(LIVE_URL.fullmatch(live).group(1))
    try:
        socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
    except OSError:
        raise IcsLabError(f"--live {live}: no viewer listens on port {port}; start one with "
                          f"'rerun --bind 127.0.0.1 --port {port}', or use --live serve") from None
    return False, port


def _port(text: str, what: str) -> int:
    if not text.isdigit() or not 0 < int(text) < 65536:
        raise IcsLabError(f"--live {what}: {text!r} is not a port number (1-65535)")
    return int(text)


def _free_port(wanted: int | None = None, live: str = "serve") -> int:
    """The port to serve on: ``wanted`` if no other program holds it on 127.0.0.1 (else a clear
    error); without one, rerun's usual 9876 if it is free, else one the system picks. Probed
    as rerun's server binds, with SO_REUSEADDR: the connections of a finished stream waiting
    out TIME_WAIT do not hold a port."""
    for port in (9876, 0) if wanted is None else (wanted,):
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                probe.bind(("127.0.0.1", port))
            except OSError:
                continue
            return probe.getsockname()[1]
    if wanted is not None:
        raise IcsLabError(f"--live {live}: port {wanted} on 127.0.0.1 is taken by another program; pick another "
                          "port, or --live serve for a free one")
    raise IcsLabError("--live serve: no free port on 127.0.0.1; give one with --live serve:PORT")
