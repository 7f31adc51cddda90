"""Wall following with the simulated diffdrive robot (the seed's section 6 task).

The robot starts at one of the arena's start poses (chosen at random) with a wall
on the chosen ``side``, and should keep that wall inside a distance band while
moving forward. Control runs at 10 Hz. With ``robots=N`` (N > 1) N robots share the
arena, each at its own start pose, each learning on its own: they see each other
with their IR sensors (a robot in the way reads like a wall), and touches between
robots are counted.

- Actions: forward, veer left, veer right, spin left, spin right (wheel speeds below).
- Observation per robot: ``bits`` (the encoder's: IR levels, optionally camera
  thirds; with ``memory=turn`` two more, ``turned_left`` and ``turned_right``: which way
  the robot's last action turned, a memory of one step), ``ir`` (the 8 ranges in metres)
  and, with the ir+camera encoder, ``camera`` (its image).
- Reward (per robot), with ``reward=progress`` (the default): at a step that ends with the side IR
  range inside the band and the robot moving forward (faster than 4 cm/s), 100 times the step's
  progress along the wall (the ``progress`` metric below) over the distance a full-speed step
  drives (12.3 mm), at most 100; else 0. Driving straight along the wall earns about 100 a
  step, a veer about 67, a zigzag less. ``reward=band`` pays 100 at every such step, however
  the robot moves (the task's reward before progress was measured).
- Termination: none; an episode is cut after ``episode_steps`` control steps
  (discount 1 at the cut).
- Metrics per episode: ``in_band`` (fraction of steps in the band), ``along_wall``
  (metres driven while in the band), ``progress`` (metres made along the nearest wall while
  in the band, the wall kept on the chosen side: a step at a slant to the wall makes less
  than it drives), ``collisions`` (touches of a wall), and
  ``perimeter`` (share of the walls' length the robot followed within 10 cm),
  ``robot_contacts`` (touches of another robot; 0 with one robot). Every figure is
  per robot.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from dm_env import specs

from ics_lab.errors import ConfigError
from ics_lab.options import OptionSpec
from ics_lab.sim.world import BODY_RADIUS, IR_NAMES, IR_RANGE, WHEEL_RADIUS, World
from ics_lab.sensing import make_encoder
from ics_lab.task import LIMIT, Robot, Task

SPEED = 6.0  # rad/s, just under the 6.4 rad/s limit
ACTIONS = {  # name: (left, right) wheel speed
    "forward": (SPEED, SPEED),
    "veer_left": (0.35 * SPEED, SPEED),
    "veer_right": (SPEED, 0.35 * SPEED),
    "spin_left": (-0.5 * SPEED, 0.5 * SPEED),
    "spin_right": (0.5 * SPEED, -0.5 * SPEED),
}
# The bits of memory=turn for each action id: (turned left, turned right); forward neither.
_TURNS = {i: (int(name.endswith("_left")), int(name.endswith("_right"))) for i, name in enumerate(ACTIONS)}
IN_BAND_REWARD = 100.0
FULL_STEP = SPEED * WHEEL_RADIUS * 0.1  # m: a full-speed forward step at 10 Hz (12.3 mm)
REWARDS = ("progress", "band")
MEMORIES = ("none", "turn")
TURN_BITS = ("turned_left", "turned_right")  # the bits of memory=turn, after the encoder's

CAMERA_DEFAULT = (64, 48)  # the camera option's default; with the ir encoder, the recorder's view
CELL = 0.05  # m, perimeter bins
TOUCH = 0.003  # m: a body this near a wall or another robot touches it


def _floats(text: str, what: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in str(text).split(","))
    except ValueError:
        raise ConfigError(f"{what}={text!r}: give comma-separated numbers in metres, e.g. 0.02,0.05") from None


class WallFollow(Task):
    """Keep a wall on one side inside a distance band; see the module docstring."""

    name = "wall_follow"
    summary = "diffdrive robot in MuJoCo: follow a wall on one side inside a distance band"
    default_teacher = "wall_follower"
    options = {
        "arena": OptionSpec(str, "square", "square, lshape, pillars, or the path of an arena .xml"),
        "side": OptionSpec(str, "right", "the side to keep the wall on", choices=("right", "left")),
        "band": OptionSpec(str, "0.015,0.06", "distance band of the side IR range, metres: low,high"),
        "encoder": OptionSpec(str, "ir", "ir (IR levels) or ir+camera (plus wall colour in camera thirds)"),
        "ir_sensors": OptionSpec(str, "left,left45,front_left,front_right,right45,right",
                                 "the IR sensors the encoder uses (names without ir_), or all"),
        "thresholds": OptionSpec(str, "0.02,0.04,0.06,0.09", "IR level thresholds in metres, increasing, below 0.1"),
        "episode_steps": OptionSpec(int, 300, "control steps per episode (10 Hz)"),
        "camera": OptionSpec(str, "64x48", "camera image size WIDTHxHEIGHT, for encoder=ir+camera (another size "
                             "with the ir encoder is an error)"),
        "noise": OptionSpec(float, 0.05, "wheel speed noise, as a fraction of the command"),
        "robots": OptionSpec(int, 1, "robots in the arena, each with its own learner and teacher "
                             "(at most the arena's start poses)"),
        "reward": OptionSpec(str, "progress", "progress: pay for distance made along the wall in the band; band: "
                             "100 at every step in the band moving forward", choices=REWARDS),
        "memory": OptionSpec(str, "none", "none, or turn: two more bits say which way the robot's last action "
                             "turned (left, right; neither after forward and at an episode's start)",
                             choices=MEMORIES),
    }
    # The robot study's learner (docs/wall-following.md, chosen on seeds 0-2): a discount of 0.9
    # (at 0.7 every action that keeps moving in the band predicts within 3% of the others), 10%
    # random actions in explore episodes (at 30% the learner hardly meets the loops its greedy
    # policy falls into), and condensation after 80 explore episodes (24000 steps).
    # The teaching study's (docs/wall-following.md, chosen on seeds 0-4): no GA in taught steps
    # (its children, with a mutated action and the taught parent's prediction, outvoted the
    # taught actions after two taught episodes), and greedy choices that keep a taught action
    # unless another predicts more by over 3 times their errors added; and taught rules' last copies
    # kept by deletion (without them the learner's own rules took over a state at a time, from
    # few updates, and fell behind the untaught learner around episode 100).
    xcs_defaults = {"N": 2000, "beta": 0.2, "gamma": 0.9, "theta_GA": 25, "epsilon_0": 3.0, "chi": 0.8,
                    "mu": 0.04, "P_hash": 0.33, "p_explr": 0.1, "doActionSetSubsumption": False,
                    "condense_after": 24000, "ga_in_teaching": False, "taught_margin": 3.0, "taught_floor": 1,
                    "tie_tolerance": 0.0}  # exact ties: this task's figures were measured so (XCSConfig)
    # The teaching of the robot study (docs/wall-following.md): 200 teachings of up to 10 steps
    # (about 2000 of a 150-episode run's 45000 explore steps), new rules covered from the most
    # similar rule, at the paper's trigger.
    teaching_defaults = {"trigger": "paper", "teachings": 200, "steps_per_teaching": 10, "covering": "similar"}
    summary_metrics = ("progress", "in_band", "perimeter", "collisions", "system_error")
    rewarded_steps = "in the band, moving along the wall (rewarded)"
    baselines = ("random", "wall_follower")
    conformance_options = ({"episode_steps": 30}, {"episode_steps": 30, "robots": 2},
                           {"episode_steps": 20, "encoder": "ir+camera"})

    @classmethod
    def robot_names(cls, robots: int = 1, **options: Any) -> tuple[str, ...]:
        _check_robots(robots)
        return tuple(f"robot{i}" for i in range(robots))

    def __init__(self, rng: np.random.Generator, arena: str = "square", side: str = "right",
                 band: str = "0.015,0.06", encoder: str = "ir", thresholds: str = "0.02,0.04,0.06,0.09",
                 episode_steps: int = 300, camera: str = "64x48", noise: float = 0.05,
                 ir_sensors: str = "left,left45,front_left,front_right,right45,right", robots: int = 1,
                 reward: str = "progress", memory: str = "none") -> None:
        if side not in ("right", "left"):
            raise ConfigError(f"side={side!r} is invalid: use right or left")
        if reward not in REWARDS:
            raise ConfigError(f"reward={reward!r} is invalid: use {' or '.join(REWARDS)}")
        if memory not in MEMORIES:
            raise ConfigError(f"memory={memory!r} is invalid: use {' or '.join(MEMORIES)}")
        values = _floats(band, "band")
        if len(values) != 2 or not 0.0 <= values[0] < values[1] < IR_RANGE:
            raise ConfigError(f"band={band!r} is invalid: give low,high with 0 <= low < high < {IR_RANGE} "
                              "(the range reads 0.1 where no wall is seen)")
        low, high = values
        if episode_steps < 1:
            raise ConfigError(f"episode_steps={episode_steps} is invalid: use an integer >= 1")
        if not 0.0 <= noise < 1.0:
            raise ConfigError(f"noise={noise} is invalid: use a fraction in [0, 1)")
        use = None if ir_sensors == "all" else [
            name.strip() if name.strip().startswith("ir_") else f"ir_{name.strip()}" for name in ir_sensors.split(",")]
        unknown = [n for n in use or () if n not in IR_NAMES]
        if unknown or (use is not None and len(set(use)) != len(use)):  # errors that name the option
            what = f"{unknown[0]!r} is unknown" if unknown else "a sensor is named twice"
            raise ConfigError(f"ir_sensors={ir_sensors!r}: {what}; choose from "
                              f"{', '.join(n.removeprefix('ir_') for n in IR_NAMES)}, or all")
        self.thresholds = _floats(thresholds, "thresholds")
        self.encoder = make_encoder(encoder, IR_NAMES, self.thresholds, IR_RANGE, use)
        try:  # checked with any encoder, so that a malformed value is not silently ignored
            size = tuple(int(v) for v in camera.lower().split("x"))
        except ValueError:
            size = ()
        if len(size) != 2 or not (0 < size[0] <= 640 and 0 < size[1] <= 480):
            raise ConfigError(f"camera={camera!r} is invalid: give WIDTHxHEIGHT up to 640x480 (the "
                              "offscreen buffer of the arenas), e.g. 64x48")
        if not self.encoder.needs_camera and size != CAMERA_DEFAULT:  # it would be ignored: say so
            raise ConfigError(f"camera={camera!r} is used only by encoder=ir+camera, and encoder={encoder!r} does "
                              "not look at the camera: set encoder=ir+camera to sense the image at that size, or "
                              "leave camera out (the recorder's view is then 64x48)")
        self.rng = rng
        self.side = side
        self.band = (low, high)
        self.max_steps = int(episode_steps)
        self.noise = float(noise)
        self.pay_progress = reward == "progress"
        _check_robots(robots)
        self.sim = World(arena, n_robots=robots, camera=size)
        if self.sim.has_ball:  # a loose ball and goal openings: not a room to follow walls in
            self.sim.close()
            raise ConfigError(f"arena={arena!r} is a soccer pitch (it has a ball and goals): wall_follow runs in "
                              "arenas of walls only (square, lshape, pillars, or such an .xml); the soccer task "
                              "plays on the pitch")
        if robots > len(self.sim.starts):
            raise ConfigError(f"robots={robots}: arena {self.sim.arena_name!r} has {len(self.sim.starts)} start "
                              f"poses, one per robot; use at most {len(self.sim.starts)} robots or another arena")
        self.control_dt = self.sim.control_dt
        self.memory = memory == "turn"
        bit_names = tuple(self.encoder.names) + (TURN_BITS if self.memory else ())
        self.robots = tuple(Robot(f"robot{i}", bit_names, tuple(ACTIONS)) for i in range(robots))
        self._turned = [(0, 0)] * robots
        self._wheels = tuple(ACTIONS.values())  # (left, right) per action id
        self._camera_size = size
        self._side_ir = IR_NAMES.index("ir_right" if side == "right" else "ir_left")
        cells = self._perimeter_cells()
        self._cx = np.array([c[0] for c in cells])
        self._cy = np.array([c[1] for c in cells])
        self._reach = np.array([c[2] for c in cells])  # how near the robot's centre counts as visiting
        self._reset_metrics()

    # -- geometry for metrics -----------------------------------------------------

    def _perimeter_cells(self) -> list[tuple[float, float, float]]:
        cells = []
        for wall in self.sim.walls:
            n = max(1, int(wall.length / CELL))
            for k in range(n):
                if wall.radius:  # on the pillar's surface
                    a = 2 * math.pi * (k + 0.5) / n
                    cells.append((wall.x0 + wall.radius * math.cos(a), wall.y0 + wall.radius * math.sin(a), 0.1))
                else:  # on the wall's centre line, half a thickness behind its surface
                    t = (k + 0.5) / n
                    cells.append((wall.x0 + t * (wall.x1 - wall.x0), wall.y0 + t * (wall.y1 - wall.y0),
                                  0.1 + wall.half_thickness))
        return cells

    def _reset_metrics(self) -> None:
        n = self.n_robots  # per robot, as Python numbers: cheaper than small arrays at every step
        self.steps = 0
        self._in_band = [0] * n
        self._along = [0.0] * n
        self._progress = [0.0] * n
        self._collisions = [0] * n
        self._touching = [False] * n
        self._contacts = [0] * n
        self._in_contact = [False] * n
        self._visited = np.zeros((n, len(self._cx)), dtype=bool)

    # -- dm_env interface ------------------------------------------------------------

    def observation_spec(self) -> tuple[dict[str, specs.Array], ...]:
        out = []
        for i, robot in enumerate(self.robots):
            spec = {"bits": self.bits_spec(i),
                    "ir": specs.BoundedArray((len(IR_NAMES),), np.float64, 0.0, IR_RANGE, name=f"{robot.name}/ir")}
            if self.encoder.needs_camera:
                width, height = self._camera_size
                spec["camera"] = specs.Array((height, width, 3), np.uint8, name=f"{robot.name}/camera")
            out.append(spec)
        return tuple(out)

    def _observe(self) -> tuple[dict[str, np.ndarray], ...]:
        sim, encoder = self.sim, self.encoder
        robots = range(len(self.robots))
        self._ir = irs = [sim.ir(i) for i in robots]
        if not encoder.needs_camera:
            self._image = None
            out = [{"bits": encoder.encode(ir), "ir": ir} for ir in irs]
        else:
            self._image = images = [sim.render(i) for i in robots]
            out = [{"bits": encoder.encode(ir, image), "ir": ir, "camera": image} for ir, image in zip(irs, images)]
        if self.memory:
            for obs, turned in zip(out, self._turned):
                obs["bits"] = np.concatenate([obs["bits"], np.array(turned, dtype=obs["bits"].dtype)])
        return tuple(out)

    def _reset(self):
        starts = self.sim.starts
        if self.n_robots == 1:
            chosen = [int(self.rng.integers(len(starts)))]
        else:
            chosen = self.rng.choice(len(starts), size=self.n_robots, replace=False).tolist()
        turn = math.pi if self.side == "left" else 0.0
        self.sim.reset([(starts[k][0], starts[k][1], starts[k][2] + turn) for k in chosen])
        self._reset_metrics()
        self._turned = [(0, 0)] * self.n_robots
        return self._observe()

    def _step(self, actions: tuple[int, ...]):
        n = self.n_robots
        sim = self.sim
        jitter = 1.0 + self.noise * self.rng.standard_normal(2 * n)
        before = [sim.pose(i) for i in range(n)]
        wheels = self._wheels
        sim.step([(wheels[a][0] * jitter[2 * i], wheels[a][1] * jitter[2 * i + 1]) for i, a in enumerate(actions)])
        self.steps += 1
        self._turned = [_TURNS.get(a, (0, 0)) for a in actions]
        observations = self._observe()
        rewards = []
        low, high = self.band
        for i in range(n):
            x, y, yaw = sim.pose(i)
            forward = (x - before[i][0]) * math.cos(yaw) + (y - before[i][1]) * math.sin(yaw)
            side = self._ir[i][self._side_ir]
            in_band = low <= side <= high and forward > 0.004  # 4 cm/s at 10 Hz
            if in_band:
                made = self._along_the_wall(i, x - before[i][0], y - before[i][1])
                self._in_band[i] += 1
                self._along[i] += forward
                self._progress[i] += made
                self._visited[i] |= np.hypot(self._cx - x, self._cy - y) < self._reach
                rewards.append(min(IN_BAND_REWARD, max(0.0, IN_BAND_REWARD * made / FULL_STEP))
                               if self.pay_progress else IN_BAND_REWARD)
            else:
                rewards.append(0.0)
            touching = sim.wall_distance(i) < TOUCH
            self._collisions[i] += touching and not self._touching[i]
            self._touching[i] = touching
        if n > 1:
            for i, gap in enumerate(sim.robot_gaps().min(axis=1)):
                contact = bool(gap < TOUCH)
                self._contacts[i] += contact and not self._in_contact[i]
                self._in_contact[i] = contact
        return observations, rewards, LIMIT if self.steps >= self.max_steps else None

    def _along_the_wall(self, robot: int, dx: float, dy: float) -> float:
        """A step's displacement along the nearest wall, in the direction that keeps it on the
        chosen side: the full step when driving parallel to the wall, less at a slant."""
        x, y, _ = self.sim.pose(robot)
        nx, ny = self.sim.nearest_wall(robot).normal(x, y)
        sign = 1.0 if self.side == "left" else -1.0  # the way along the wall: the away normal turned by 90 degrees
        return dx * -sign * ny + dy * sign * nx

    def reward_scale(self, gamma: float) -> float:
        """The most reward paid at every step from here on, discounted: 100 / (1 - gamma)."""
        return IN_BAND_REWARD / (1 - gamma)

    def world(self, robot: int = 0) -> WallFollow:
        return self

    has_camera = True

    def layout(self) -> dict[str, list]:
        walls = [w for w in self.sim.walls]
        return {"segments": [(w.x0, w.y0, w.x1, w.y1) for w in walls if not w.radius],
                "circles": [(w.x0, w.y0, w.radius) for w in walls if w.radius], "robot_radius": BODY_RADIUS,
                "ray_reach": IR_RANGE, "ray_levels": tuple(self.thresholds),
                "ray_band": {"ray": self._side_ir, "name": IR_NAMES[self._side_ir], "low": self.band[0],
                             "high": self.band[1]}}

    def pose(self, robot: int = 0) -> tuple[float, float, float]:
        return self.sim.pose(robot)

    def rays(self, robot: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        return self.sim.ir_rays(robot, self._ir[robot])

    def image(self, robot: int = 0) -> np.ndarray:
        return self.sim.render(robot) if self._image is None else self._image[robot]  # the sensed frame, if any

    def alarm(self, robot: int = 0) -> str | None:
        near = float(self._ir[robot].min())
        return f"proximity alarm: an obstacle {100 * near:.1f} cm away" if near < 0.01 else None

    def problem_metrics(self, robot: int = 0) -> dict[str, float]:
        n = max(self.steps, 1)
        return {"in_band": self._in_band[robot] / n, "along_wall": float(self._along[robot]),
                "progress": float(self._progress[robot]),
                "collisions": float(self._collisions[robot]), "perimeter": float(self._visited[robot].mean()),
                "robot_contacts": float(self._contacts[robot])}

    def close(self) -> None:
        self.sim.close()


def _check_robots(robots: int) -> None:
    if not isinstance(robots, int) or robots < 1:
        raise ConfigError(f"robots={robots!r} is invalid: use an integer >= 1")
