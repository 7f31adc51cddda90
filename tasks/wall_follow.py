"""Wall following with the simulated diffdrive robot (the seed's section 6 task).

The robot starts at one of the arena's start poses (chosen at random) with a wall
on the chosen ``side``, and should keep that wall inside a distance band while
moving forward. Control runs at 10 Hz.

- Actions: forward, veer left, veer right, spin left, spin right (wheel speeds below).
- Observation: the encoder's bits (IR levels, optionally camera thirds) and the raw
  IR ranges.
- Reward: 100 at a step that ends with the side IR range inside the band and the
  robot moving forward (faster than 4 cm/s), else 0.
- Termination: none; an episode is cut after ``episode_steps`` control steps
  (discount 1 at the cut).
- Metrics per episode: ``in_band`` (fraction of steps in the band), ``along_wall``
  (metres driven while in the band), ``collisions`` (touches of a wall), and
  ``perimeter`` (share of the walls' length the robot followed within 10 cm).
"""

from __future__ import annotations

import math

import dm_env
import numpy as np

from ics_lab.errors import ConfigError
from ics_lab.options import OptionSpec
from ics_lab.sim.world import BODY_RADIUS, IR_NAMES, IR_RANGE, World
from ics_lab.sensing import make_encoder
from ics_lab.task import Observation, Task

SPEED = 6.0  # rad/s, just under the 6.4 rad/s limit
ACTIONS = {  # name: (left, right) wheel speed
    "forward": (SPEED, SPEED),
    "veer_left": (0.35 * SPEED, SPEED),
    "veer_right": (SPEED, 0.35 * SPEED),
    "spin_left": (-0.5 * SPEED, 0.5 * SPEED),
    "spin_right": (0.5 * SPEED, -0.5 * SPEED),
}
IN_BAND_REWARD = 100.0
CELL = 0.05  # m, perimeter bins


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
        "camera": OptionSpec(str, "64x48", "camera image size WIDTHxHEIGHT, used by ir+camera"),
        "noise": OptionSpec(float, 0.05, "wheel speed noise, as a fraction of the command"),
    }
    xcs_defaults = {"N": 2000, "beta": 0.2, "gamma": 0.7, "theta_GA": 25, "epsilon_0": 3.0, "chi": 0.8,
                    "mu": 0.04, "P_hash": 0.33, "p_explr": 0.3, "doActionSetSubsumption": False}
    summary_metrics = ("in_band", "perimeter", "collisions", "system_error")
    baselines = ("random", "wall_follower")
    n_actions = len(ACTIONS)
    action_names = tuple(ACTIONS)
    reward_scale = IN_BAND_REWARD / (1 - 0.7)  # the most a state can be worth, at the default gamma 0.7

    def __init__(self, rng: np.random.Generator, arena: str = "square", side: str = "right",
                 band: str = "0.015,0.06", encoder: str = "ir", thresholds: str = "0.02,0.04,0.06,0.09",
                 episode_steps: int = 300, camera: str = "64x48", noise: float = 0.05,
                 ir_sensors: str = "left,left45,front_left,front_right,right45,right") -> None:
        if side not in ("right", "left"):
            raise ConfigError(f"side={side!r} is invalid: use right or left")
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
        self.encoder = make_encoder(encoder, IR_NAMES, _floats(thresholds, "thresholds"), IR_RANGE, use)
        size = (64, 48)  # the recorder's view when the encoder does not use the camera
        if self.encoder.needs_camera:
            try:
                size = tuple(int(v) for v in camera.lower().split("x"))
            except ValueError:
                size = ()
            if len(size) != 2 or not (0 < size[0] <= 640 and 0 < size[1] <= 480):
                raise ConfigError(f"camera={camera!r} is invalid: give WIDTHxHEIGHT up to 640x480 (the "
                                  "offscreen buffer of the arenas), e.g. 64x48")
        self.rng = rng
        self.side = side
        self.band = (low, high)
        self.max_steps = int(episode_steps)
        self.noise = float(noise)
        self.sim = World(arena, camera=size)
        self.bit_names = self.encoder.names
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
        self.steps = 0
        self._in_band = 0
        self._along = 0.0
        self._collisions = 0
        self._touching = False
        self._visited = np.zeros(len(self._cx), dtype=bool)

    # -- dm_env-style interface ----------------------------------------------------

    def _observe(self) -> tuple[Observation, ...]:
        ir = self._ir = self.sim.ir()
        image = self._image = self.sim.render() if self.encoder.needs_camera else None
        return (Observation(self.encoder.encode(ir, image), ir),)

    def reset(self) -> dm_env.TimeStep:
        x, y, yaw = self.sim.starts[int(self.rng.integers(len(self.sim.starts)))]
        if self.side == "left":
            yaw += math.pi
        self.sim.reset([(x, y, yaw)])
        self._reset_metrics()
        return dm_env.TimeStep(dm_env.StepType.FIRST, (0.0,), 1.0, self._observe())

    def step(self, actions: tuple[int, ...]) -> dm_env.TimeStep:
        (action,) = actions
        left, right = ACTIONS[self.action_names[action]]
        jitter = 1.0 + self.noise * self.rng.standard_normal(2)
        before = self.sim.pose()
        self.sim.step([(left * jitter[0], right * jitter[1])])
        self.steps += 1
        obs = self._observe()
        x, y, yaw = self.sim.pose()
        forward = (x - before[0]) * math.cos(yaw) + (y - before[1]) * math.sin(yaw)
        side = obs[0].readings[self._side_ir]
        in_band = self.band[0] <= side <= self.band[1] and forward > 0.004  # 4 cm/s at 10 Hz
        reward = IN_BAND_REWARD if in_band else 0.0
        if in_band:
            self._in_band += 1
            self._along += forward
            self._visited |= np.hypot(self._cx - x, self._cy - y) < self._reach
        touching = self.sim.wall_distance() < 0.003
        if touching and not self._touching:
            self._collisions += 1
        self._touching = touching
        step_type = dm_env.StepType.LAST if self.steps >= self.max_steps else dm_env.StepType.MID
        return dm_env.TimeStep(step_type, (reward,), 1.0, obs)

    def world(self, robot: int = 0) -> WallFollow:
        return self

    has_camera = True

    def layout(self) -> dict[str, list]:
        walls = [w for w in self.sim.walls]
        return {"segments": [(w.x0, w.y0, w.x1, w.y1) for w in walls if not w.radius],
                "circles": [(w.x0, w.y0, w.radius) for w in walls if w.radius], "robot_radius": BODY_RADIUS,
                "ray_reach": IR_RANGE}

    def pose(self, robot: int = 0) -> tuple[float, float, float]:
        return self.sim.pose(robot)

    def rays(self, robot: int = 0):
        return self.sim.ir_rays(robot, self._ir)

    def image(self, robot: int = 0) -> np.ndarray:
        return self.sim.render(robot) if self._image is None else self._image  # the sensed frame, if any

    def alarm(self, robot: int = 0) -> str | None:
        near = float(self._ir.min())
        return f"proximity alarm: an obstacle {100 * near:.1f} cm away" if near < 0.01 else None

    def problem_metrics(self) -> dict[str, float]:
        n = max(self.steps, 1)
        return {"in_band": self._in_band / n, "along_wall": self._along, "collisions": float(self._collisions),
                "perimeter": float(self._visited.mean())}
