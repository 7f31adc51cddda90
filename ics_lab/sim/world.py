"""A world: one arena with N diffdrive robots attached through dm_control.mjcf.

Robots are attached with ``arena.worldbody.attach`` (names become ``robot0/...``)
and given a free joint on their attachment frame. The world steps the physics
``substeps`` times per control step in one call, reads each robot's IR ranges and
pose, renders its camera only when asked (without shadows, with rangefinder rays
hidden), and raises SimulationError on any MuJoCo warning or NaN.

An arena may hold a ball (a body named ``ball`` with a free joint, as in pitch.xml)
and goals (box sites named ``goal_<side>``); the world then reads and places the
ball and says which goal it is in. Arenas without them are simulated as before.
``mouth=True`` gives every robot one more rangefinder, low at its front (``MOUTH_*``):
the IR ring sits above a golf ball and the camera cannot see one that touches the
body, so a robot that pushes the ball knows it only from this sensor (``World.mouth``).
``side_mouths=A`` adds two more at the same height, turned A degrees to the left and to the
right (``World.side_mouths``): a ball touching the body off its axis, which the camera does
not see either.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import ics_lab.sim  # noqa: F401  (sets MUJOCO_GL before mujoco loads)
import mujoco
import numpy as np
from dm_control import mjcf

from ics_lab.assets import model_path
from ics_lab.sim.camera import OffscreenCamera
from ics_lab.errors import FileFormatError, UnknownNameError, UsageError, did_you_mean
from ics_lab.errors import SimulationError  # noqa: F401  (defined in ics_lab.errors; importable from here too)

ARENAS = ("square", "lshape", "pillars")  # the wall-following rooms
BALL_ARENAS = ("pitch",)  # arenas with a ball and goals
IR_NAMES = ("ir_left", "ir_left45", "ir_front_left", "ir_front_right", "ir_right45", "ir_right",
            "ir_rear_right", "ir_rear_left")
IR_RANGE = 0.1  # m, the IR range: a ray that sees nothing nearer reads this
# m: diffdrive.xml puts each IR site this far behind its ray's start on the body's rim (36 mm
# from the centre), back along the ray, so inside the 35 mm body. A body pressed against a wall
# sinks into it by up to about 2.5 mm; a site on the rim would then be inside the wall, and a
# MuJoCo ray from inside a box reads the distance to its far face (~0.02 m) instead of ~0. So the
# rangefinders' cutoff is IR_RANGE + IR_SITE_INSET, World.ir subtracts the inset (reading 0 for a
# sensor inside a wall) and World.ir_rays starts the rays on the rim again.
IR_SITE_INSET = 0.006
WHEEL_RADIUS = 0.0205
AXLE = 0.053  # m between the wheels' contact lines
BODY_RADIUS = 0.035
# The mouth sensor (World(mouth=True)): a rangefinder straight ahead at the height of a golf
# ball's centre, set in like the IR sites and with their range and cutoff.
MOUTH_POS = (BODY_RADIUS + 0.001 - IR_SITE_INSET, 0.0, 0.021)


@dataclass(frozen=True)
class Wall:
    """A wall segment in the plane (from the arena's box geoms), or a round pillar (radius > 0)."""

    x0: float
    y0: float
    x1: float
    y1: float
    half_thickness: float
    radius: float = 0.0

    def distance(self, x: float, y: float) -> float:
        """Distance from a point to this wall's surface."""
        if self.radius:
            return math.hypot(x - self.x0, y - self.y0) - self.radius
        dx, dy = self.x1 - self.x0, self.y1 - self.y0
        t = max(0.0, min(1.0, ((x - self.x0) * dx + (y - self.y0) * dy) / (dx * dx + dy * dy)))
        return math.hypot(x - self.x0 - t * dx, y - self.y0 - t * dy) - self.half_thickness

    @property
    def length(self) -> float:
        return 2 * math.pi * self.radius if self.radius else math.hypot(self.x1 - self.x0, self.y1 - self.y0)

    def normal(self, x: float, y: float) -> tuple[float, float]:
        """The unit vector from this wall's nearest point to (x, y): away from the wall ((0, 0) on it)."""
        if self.radius:
            nx, ny = x - self.x0, y - self.y0
        else:
            dx, dy = self.x1 - self.x0, self.y1 - self.y0
            t = max(0.0, min(1.0, ((x - self.x0) * dx + (y - self.y0) * dy) / (dx * dx + dy * dy)))
            nx, ny = x - self.x0 - t * dx, y - self.y0 - t * dy
        norm = math.hypot(nx, ny)
        return (nx / norm, ny / norm) if norm > 0.0 else (0.0, 0.0)


def _load(path: Path, what: str) -> mjcf.RootElement:
    try:
        return mjcf.from_path(str(path))
    except FileNotFoundError:
        raise FileFormatError(f"{path}: {what} file not found; check the path") from None
    except Exception as exc:  # mjcf raises several kinds for malformed XML
        raise FileFormatError(f"{path}: not a valid MJCF {what} ({exc.__class__.__name__}: {exc}); "
                              "fix the XML or use a shipped model") from None


def arena_path(name: str) -> Path:
    if name.endswith(".xml"):
        return Path(name)
    if name not in ARENAS + BALL_ARENAS:
        raise UnknownNameError(f"unknown arena {name!r}: {did_you_mean(name, list(ARENAS + BALL_ARENAS))} "
                               "(or give the path of an arena .xml)")
    return model_path("arenas", f"{name}.xml")


def walls_of(arena: mjcf.RootElement) -> list[Wall]:
    """The wall segments and pillars of an arena, read from its geoms named wall*/pillar*."""
    walls = []
    for geom in arena.worldbody.find_all("geom"):
        name = geom.name or ""
        if not (name.startswith("wall") or name.startswith("pillar")):
            continue
        kind = geom.type or (geom.dclass.geom.type if geom.dclass is not None and geom.dclass.geom is not None
                             else None) or "sphere"
        expected = "cylinder" if name.startswith("pillar") else "box"
        if kind != expected or geom.size is None or geom.quat is not None or geom.axisangle is not None \
                or geom.xyaxes is not None or geom.zaxis is not None:
            rule = "pillars must be cylinders" if expected == "cylinder" else "walls must be boxes"
            raise FileFormatError(f"arena geom {name!r}: {rule} with a size, turned by euler only (got type {kind!r})")
        pos = np.asarray(geom.pos if geom.pos is not None else (0, 0, 0), dtype=float)
        size = np.asarray(geom.size, dtype=float)
        if name.startswith("pillar"):
            walls.append(Wall(pos[0], pos[1], pos[0], pos[1], 0.0, radius=float(size[0])))
            continue
        yaw = math.radians(float(geom.euler[2])) if geom.euler is not None else 0.0
        half = float(size[0]) - float(size[1])  # the boxes overlap at corners by one half thickness
        c, s = math.cos(yaw), math.sin(yaw)
        walls.append(Wall(pos[0] - c * half, pos[1] - s * half, pos[0] + c * half, pos[1] + s * half,
                          float(size[1])))
    return walls


@dataclass(frozen=True)
class Goal:
    """A goal, from its box site over the goal box's inside: the site's -x face (in its own
    frame) is the goal line, its y half-size half the mouth."""

    side: str
    x: float
    y: float
    yaw: float
    half_depth: float
    half_width: float

    def contains(self, x: float, y: float, radius: float) -> bool:
        """Whether a ball of ``radius`` centred at (x, y) is in: its centre past the goal line
        by more than its radius, within the mouth."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        along, across = c * (x - self.x) + s * (y - self.y), -s * (x - self.x) + c * (y - self.y)
        return along + self.half_depth > radius and abs(across) < self.half_width


def goals_of(arena: mjcf.RootElement) -> list[Goal]:
    """The goals of an arena, read from its box sites named goal_<side>."""
    goals = []
    for site in arena.worldbody.find_all("site"):
        name = site.name or ""
        if not name.startswith("goal_"):
            continue
        if site.type != "box" or site.size is None or len(site.size) != 3 or site.quat is not None \
                or site.axisangle is not None or site.xyaxes is not None or site.zaxis is not None:
            raise FileFormatError(f"arena site {name!r}: goals must be box sites with a size, turned by euler only")
        pos = site.pos if site.pos is not None else (0, 0, 0)
        yaw = math.radians(float(site.euler[2])) if site.euler is not None else 0.0
        goals.append(Goal(name[len("goal_"):], float(pos[0]), float(pos[1]), yaw, float(site.size[0]),
                          float(site.size[1])))
    return goals


class World:
    """An arena with ``n_robots`` robots; see the module docstring. ``robot_rgba``: a body
    colour (r, g, b, a in 0-1) per robot, or None to keep the model's, given to the robot's
    visible body (the geom named shell in diffdrive.xml), so that a camera tells teams apart."""

    def __init__(self, arena: str = "square", n_robots: int = 1, *, control_hz: float = 10.0,
                 robot_model: str | Path | None = None, camera: tuple[int, int] | None = None,
                 robot_rgba: list[tuple[float, float, float, float] | None] | None = None,
                 mouth: bool = False, side_mouths: float | None = None) -> None:
        path = arena_path(arena)
        self.arena_name = Path(path).stem
        self.mjcf = _load(path, "arena")
        self.walls = walls_of(self.mjcf)
        if not self.walls:
            raise FileFormatError(f"{path}: the arena has no geoms named wall* or pillar*")
        self.starts = [(float(s.pos[0]), float(s.pos[1]), math.radians(float(s.euler[2]) if s.euler is not None else 0.0))
                       for s in self.mjcf.worldbody.find_all("site") if (s.name or "").startswith("start")]
        if not self.starts:
            raise FileFormatError(f"{path}: the arena has no start sites (sites named start*)")
        self.goals = goals_of(self.mjcf)
        ball = self.mjcf.find("body", "ball")
        if ball is not None and ball.freejoint is None:
            raise FileFormatError(f"{path}: the body named ball needs a free joint (<freejoint/>)")
        robot_file = Path(robot_model) if robot_model else model_path("diffdrive", "diffdrive.xml")
        if robot_rgba is not None and len(robot_rgba) != n_robots:
            raise UsageError(f"robot_rgba gives {len(robot_rgba)} colours for {n_robots} robots: give one per robot "
                             "(None keeps the model's)")
        self.robots = []
        for i in range(n_robots):
            robot = _load(robot_file, "robot")
            robot.model = f"robot{i}"
            if robot_rgba is not None and robot_rgba[i] is not None:
                shell = robot.find("geom", "shell")
                if shell is None:
                    raise FileFormatError(f"{robot_file}: robot colours need the robot's visible body geom named shell, "
                                          "like models/diffdrive/diffdrive.xml")
                shell.rgba = robot_rgba[i]
            if mouth or side_mouths is not None:
                self._add_mouth(robot, robot_file, side_mouths)
            frame = self.mjcf.worldbody.attach(robot)
            frame.add("freejoint")  # named "robot<i>/" by mjcf
            self.robots.append(robot)
        try:
            self.physics = mjcf.Physics.from_mjcf_model(self.mjcf)
        except Exception as exc:
            raise FileFormatError(f"{path}: the arena and robots do not compile ({exc})") from None
        self.model, self.data = self.physics.model.ptr, self.physics.data.ptr
        timestep = self.model.opt.timestep
        self.substeps = max(1, round(1.0 / control_hz / timestep))
        self.control_dt = self.substeps * timestep
        m = self.model
        roots = [self.physics.bind(frame.freejoint).element_id
                 for frame in (self.mjcf.find("attachment_frame", f"robot{i}") for i in range(n_robots))]
        self._qpos = [int(m.jnt_qposadr[j]) for j in roots]
        self._qvel = [int(m.jnt_dofadr[j]) for j in roots]
        self._ctrl = [[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"robot{i}/{w}_wheel")
                       for w in ("left", "right")] for i in range(n_robots)]
        sensor_ids = [[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"robot{i}/{n}") for n in IR_NAMES]
                      for i in range(n_robots)]
        if min(min(ids) for ids in sensor_ids) < 0 or min(min(ids) for ids in self._ctrl) < 0:
            raise FileFormatError(f"{robot_file}: the robot needs rangefinders named {', '.join(IR_NAMES)} and "
                                  "actuators named left_wheel and right_wheel, like models/diffdrive/diffdrive.xml")
        self._ir = [np.array([m.sensor_adr[j] for j in ids]) for ids in sensor_ids]
        self._ir_cutoff = np.array([m.sensor_cutoff[j] for j in sensor_ids[0]])
        if not np.allclose(self._ir_cutoff, IR_RANGE + IR_SITE_INSET, rtol=0.0, atol=1e-9):
            raise FileFormatError(f"{robot_file}: the rangefinders' cutoff must be {IR_RANGE + IR_SITE_INSET:g} m, the "
                                  f"{IR_RANGE:g} m range plus the {1000 * IR_SITE_INSET:g} mm the IR sites sit behind "
                                  "the rim, like models/diffdrive/diffdrive.xml")
        self._ir_sites = [np.array([m.sensor_objid[j] for j in ids]) for ids in sensor_ids]
        self._ir_sites = [slice(int(s[0]), int(s[-1]) + 1) if (np.diff(s) == 1).all() else s for s in self._ir_sites]
        self._mouth = [int(m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"robot{i}/mouth")])
                       for i in range(n_robots)] if mouth or side_mouths is not None else None
        self._side_mouths = [np.array([m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"robot{i}/{n}")]
                                       for n in ("mouth_left", "mouth_right")])
                             for i in range(n_robots)] if side_mouths is not None else None
        self.has_ball = ball is not None
        if self.has_ball:
            joint = self.physics.bind(ball.freejoint).element_id
            self._ball_qpos, self._ball_qvel = int(m.jnt_qposadr[joint]), int(m.jnt_dofadr[joint])
            body = self.physics.bind(ball).element_id
            spheres = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
            if len(spheres) != 1:
                raise FileFormatError(f"{path}: the body named ball needs one sphere geom")
            self.ball_radius = float(m.geom_size[spheres[0], 0])
        self._camera = None  # OffscreenCamera, made at the first render
        self.camera = camera
        self.time = 0.0

    # -- state ------------------------------------------------------------------

    def reset(self, poses: list[tuple[float, float, float]]) -> None:
        """Put robot i at (x, y, yaw) at rest."""
        mujoco.mj_resetData(self.model, self.data)
        for i, (x, y, yaw) in enumerate(poses):
            q = self._qpos[i]
            self.data.qpos[q:q + 7] = (x, y, 0.0, math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        mujoco.mj_forward(self.model, self.data)
        self.time = 0.0

    def pose(self, robot: int = 0) -> tuple[float, float, float]:
        q = self._qpos[robot]
        w, z = self.data.qpos[q + 3], self.data.qpos[q + 6]
        return float(self.data.qpos[q]), float(self.data.qpos[q + 1]), 2.0 * math.atan2(z, w)

    def ir(self, robot: int = 0) -> np.ndarray:
        """The 8 IR ranges in metres (IR_NAMES order), from the body's rim (see IR_SITE_INSET):
        no hit within range reads IR_RANGE, a sensor pressed into a wall reads 0."""
        raw = self.data.sensordata[self._ir[robot]]  # from the site; -cutoff where the ray meets nothing
        near = np.minimum(np.maximum(raw - IR_SITE_INSET, 0.0), IR_RANGE)
        return np.where((raw < 0.0) | (raw >= self._ir_cutoff), IR_RANGE, near)

    def mouth(self, robot: int = 0) -> float:
        """The mouth sensor's range in metres from the body's rim, read like ``ir`` (a world
        made with ``mouth=True``)."""
        if self._mouth is None:
            raise UsageError("this world has no mouth sensors: make it with mouth=True")
        raw = float(self.data.sensordata[self._mouth[robot]])
        return IR_RANGE if raw < 0.0 or raw >= IR_RANGE + IR_SITE_INSET else min(max(raw - IR_SITE_INSET, 0.0), IR_RANGE)

    def side_mouths(self, robot: int = 0) -> np.ndarray:
        """The left and right low sensors' ranges in metres from the body's rim, read like
        ``ir`` (a world made with ``side_mouths=A``)."""
        if self._side_mouths is None:
            raise UsageError("this world has no side mouth sensors: make it with side_mouths=ANGLE")
        raw = self.data.sensordata[self._side_mouths[robot]]
        near = np.minimum(np.maximum(raw - IR_SITE_INSET, 0.0), IR_RANGE)
        return np.where((raw < 0.0) | (raw >= IR_RANGE + IR_SITE_INSET), IR_RANGE, near)

    @staticmethod
    def _add_mouth(robot: mjcf.RootElement, robot_file: Path, side_mouths: float | None = None) -> None:
        chassis = robot.find("body", "chassis")
        if chassis is None:
            raise FileFormatError(f"{robot_file}: a mouth sensor needs the robot's body named chassis, like "
                                  "models/diffdrive/diffdrive.xml")
        sensors = [("mouth", 0.0)]
        if side_mouths is not None:
            sensors += [("mouth_left", math.radians(side_mouths)), ("mouth_right", -math.radians(side_mouths))]
        reach = MOUTH_POS[0]  # from the body's centre, as the front one
        for name, angle in sensors:
            c, s = math.cos(angle), math.sin(angle)
            site = chassis.add("site", name=name, pos=(reach * c, reach * s, MOUTH_POS[2]), zaxis=(c, s, 0.0),
                               size=(0.002,), group=4)
            robot.sensor.add("rangefinder", name=name, site=site, cutoff=IR_RANGE + IR_SITE_INSET)

    def ir_rays(self, robot: int = 0, ranges: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each IR ray's start point on the body's rim (IR_SITE_INSET ahead of its site) and unit
        direction in the world, and its range (``ranges``: the ones already read by ``ir``, if
        at hand). The starts are a new array; where the sites are consecutive, as in
        diffdrive.xml, the directions are a view of the simulation state: valid until the next
        step."""
        sites = self._ir_sites[robot]
        if isinstance(sites, slice):
            directions = self.data.site_xmat[sites, 2::3]  # a rangefinder looks along +z
        else:
            directions = self.data.site_xmat[sites][:, 2::3]
        starts = self.data.site_xpos[sites] + IR_SITE_INSET * directions
        return starts, directions, self.ir(robot) if ranges is None else ranges

    def nearest_wall(self, robot: int = 0) -> Wall:
        """The wall whose surface is nearest the robot's centre."""
        x, y, _ = self.pose(robot)
        return min(self.walls, key=lambda w: w.distance(x, y))

    def wall_distance(self, robot: int = 0) -> float:
        """The true distance from the robot's body to the nearest wall surface."""
        x, y, _ = self.pose(robot)
        return min(w.distance(x, y) for w in self.walls) - BODY_RADIUS

    def robot_gaps(self) -> np.ndarray:
        """The gaps between the robots' bodies, (n, n) in metres (infinite on the diagonal)."""
        xy = np.array([self.data.qpos[q:q + 2] for q in self._qpos])
        gaps = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)) - 2 * BODY_RADIUS
        np.fill_diagonal(gaps, np.inf)
        return gaps

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    def starts_of(self, side: str) -> list[tuple[float, float, float]]:
        """The start poses (x, y, yaw) of one side: the sites named start_<side>0, start_<side>1, ...
        in the arena's order."""
        pattern = re.compile(rf"start_{re.escape(side)}\d+$")
        starts = [(float(s.pos[0]), float(s.pos[1]), math.radians(float(s.euler[2]) if s.euler is not None else 0.0))
                  for s in self.mjcf.worldbody.find_all("site") if pattern.match(s.name or "")]
        if not starts:
            sides = sorted({m.group(1) for s in self.mjcf.worldbody.find_all("site")
                            if (m := re.match(r"start_([a-z]+)\d+$", s.name or ""))})
            raise UnknownNameError(f"arena {self.arena_name!r} has no start sites for side {side!r}: "
                                   f"{did_you_mean(side, sides) if sides else 'it has no sides'}")
        return starts

    # -- the ball -----------------------------------------------------------------

    def _need_ball(self) -> None:
        if not self.has_ball:
            raise UsageError(f"arena {self.arena_name!r} has no ball: use an arena with one, such as pitch")

    def ball_position(self) -> tuple[float, float]:
        """The ball's centre (x, y) in metres."""
        self._need_ball()
        q = self._ball_qpos
        return float(self.data.qpos[q]), float(self.data.qpos[q + 1])

    def ball_velocity(self) -> tuple[float, float]:
        """The ball's velocity (vx, vy) in m/s, in the world frame."""
        self._need_ball()
        v = self._ball_qvel
        return float(self.data.qvel[v]), float(self.data.qvel[v + 1])

    def place_ball(self, x: float, y: float) -> None:
        """Put the ball at (x, y) on the floor, at rest (``reset`` puts it where the arena's
        model has it)."""
        self._need_ball()
        q, v = self._ball_qpos, self._ball_qvel
        self.data.qpos[q:q + 7] = (x, y, self.ball_radius, 1.0, 0.0, 0.0, 0.0)
        self.data.qvel[v:v + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def goal(self) -> str | None:
        """The side whose goal the ball is in ("blue", "yellow", ...), or None: the ball counts
        as in when its centre has crossed the goal line by more than its radius within the mouth."""
        self._need_ball()
        x, y = self.ball_position()
        return next((g.side for g in self.goals if g.contains(x, y, self.ball_radius)), None)

    # -- stepping -----------------------------------------------------------------

    def step(self, wheel_speeds: list[tuple[float, float]]) -> None:
        """Hold each robot's (left, right) wheel speeds in rad/s for one control step."""
        ctrl = self.data.ctrl
        for ids, (left, right) in zip(self._ctrl, wheel_speeds):
            ctrl[ids[0]] = left
            ctrl[ids[1]] = right
        mujoco.mj_step(self.model, self.data, self.substeps)
        self.time += self.control_dt
        self.check()

    def check(self) -> None:
        counts = self.data.warning.number
        if counts.any():
            warnings = [(mujoco.mjtWarning(i).name, int(n)) for i, n in enumerate(counts) if n]
            raise SimulationError(f"MuJoCo warned at t={self.time:.2f} s: {warnings}; lower the timestep "
                                  "or the wheel speeds, or check the model")
        if not np.isfinite(self.data.qpos).all():
            raise SimulationError(f"the simulation state became NaN at t={self.time:.2f} s")

    # -- camera -------------------------------------------------------------------

    def render(self, robot: int = 0) -> np.ndarray:
        """The robot's camera image (height x width x 3, uint8), without shadows or IR rays."""
        if self.camera is None:
            raise UsageError("this world has no camera: make it with camera=(width, height)")
        if self._camera is None:
            self._camera = OffscreenCamera(self.model, *self.camera)
        return self._camera.render(self.data, f"robot{robot}/eye")

    def close(self) -> None:
        if self._camera is not None:
            self._camera.close()
            self._camera = None
