"""Soccer on the pitch (models/arenas/pitch.xml): the seed's section 6.2, a simplified game
with several learning robots.

Two sides, named after the goal each defends: ``blue`` (its goal at -x, attacking the yellow
goal at +x) and ``yellow``. The learning team is blue, ``team_size`` robots (1, 2 or 3: the
VSS league's size). The
other side, by ``opponents``: ``none`` (no one), ``scripted`` (``team_size`` robots driven by
the task itself, not learning and not task robots, at ``opponent_speed`` of the wheel
speeds: a player or striker plays the ``striker`` teacher's moves (to a point behind the
ball, then pushing it towards the blue goal), a goalkeeper the ``goalkeeper`` teacher's, a
supporter the ``supporter`` teacher's),
or ``learners`` (both sides are task robots, each with its own learner and teacher). Robots
wear their side's colour (magenta for blue, cyan for yellow;
``ics_lab.sensing.soccer_vision.TEAM_RGBA``), which no goal, ball or floor shares.
The robots decide ``control_hz`` times a second (default 5: each action holds the wheels
for 0.2 s). At 10 Hz one action changes so little that the learners' predictions of the
actions lay close together, within their noise, and taught learners drifted off their
teacher's moves (docs/multi-robot.md, soccer).

- Robots: ``Robot(f"{side}_{role}", ...)``, blue first; roles ``player`` (team_size 1),
  ``striker`` and ``goalkeeper`` (team_size 2), or ``striker``, ``supporter`` and
  ``goalkeeper`` (team_size 3). Summaries pool robots by role (and side, when both sides learn).
- Actions: forward, veer left, veer right, spin left, spin right (as wall_follow) and back.
- Observation per robot: ``bits`` (IR levels of the six front and side sensors at 3 cm,
  ``ball.held`` from the mouth sensor; with ``touch``, ``ball.touch_left`` and
  ``ball.touch_right`` from two more low sensors ``TOUCH_ANGLE`` degrees to either side (a
  ball touching the body there is out of the camera's view); with ``ball_memory``,
  ``ball.was_left`` (the ball was last sensed on the left); then the camera bits of
  ``ics_lab.sensing.soccer_vision``: ball, own goal, opponents' goal, team-mates (team_size
  2 or 3), opponents (with opponents), each seen / left / centre / right / near), ``ir`` (8
  ranges in metres), ``mouth`` (the low front range, m: a ball touching the front is seen
  by no other sensor), ``side_mouths`` (with ``touch``: the low left and right ranges, m)
  and ``camera`` (its 64x48 image). Only the task robots' cameras are
  rendered, once per step.
- Reward per robot and step (``reward=``):
  - a goal is worth ``GOAL_REWARD`` = 1000 (Woods2's food): ``cooperative``: +1000 to every
    robot of the scoring side, -1000 to every robot of the side that conceded;
    ``competitive``: only the robot that touched the ball last is paid, +1000 if the goal is
    its side's, -1000 for an own goal;
  - with ``shaping`` (default on), small terms at every step: ``APPROACH`` = 200 per metre
    the robot came nearer the ball (cooperative: the side's nearest robot, paid to all of it;
    competitive: each robot its own) and ``PROGRESS`` = 500 per metre the ball came nearer
    the opponents' goal (cooperative: to the whole side; competitive: only to the side's
    last toucher of the ball). At full speed (0.12 m/s) that is about 5 and 12 a step at 5 Hz.
    With ``credit``, a cooperative side is paid or charged for the ball's progress only
    while one of its own robots touched it last: the opponents' dribbling is not the
    learners' doing (competitive rewards are so already). The shaping then pays a side for its
    own pushes forward and not for the opponents' pushes back: it is no longer a difference of
    potentials, and a side can be paid for a ball that ends where it began.
- Kick-off: after a goal, or when the ball has moved less than ``STUCK_DISTANCE`` (2 cm) for
  ``STUCK_SECONDS`` (10 s), every robot goes back to a start pose of its side (a
  goalkeeper to the one in front of its goal, others drawn from the rest with the task's
  rng) and the ball to the centre spot. Goals do not end a problem: an episode is one
  problem, cut after ``episode_steps`` (default 150: 30 s at 5 Hz; discount 1).
- Metrics per robot and episode: ``goal_difference`` (goals_for - goals_against),
  ``goals_for`` and ``goals_against`` (its side's), ``touches`` (its contacts with the ball:
  the body within 5 mm of it, counted when they begin), ``possession`` (fraction of steps
  it was the robot nearest the ball, within 5 cm of it), ``ball_distance`` (mean distance
  from its centre to the ball's, m), ``unsensed`` (fraction of steps after which none of its
  bits sensed the ball: not seen, held or touching).
"""

from __future__ import annotations

import math
from typing import Any
from collections.abc import Sequence

import numpy as np
from dm_env import specs

from ics_lab.errors import ConfigError
from ics_lab.options import OptionSpec
from ics_lab.sensing.encoders import IrLevels
from ics_lab.sensing.soccer_vision import TEAM_RGBA, SoccerEncoder, SoccerVision, other
from ics_lab.sim.world import BODY_RADIUS, IR_NAMES, IR_RANGE, World
from ics_lab.task import LIMIT, Robot, Task
from ics_lab.tasks._soccer_moves import goalkeeper_action, striker_action, supporter_action

SPEED = 6.0  # rad/s, as wall_follow
ACTIONS = {  # name: (left, right) wheel speed
    "forward": (SPEED, SPEED),
    "veer_left": (0.35 * SPEED, SPEED),
    "veer_right": (SPEED, 0.35 * SPEED),
    "spin_left": (-0.5 * SPEED, 0.5 * SPEED),
    "spin_right": (0.5 * SPEED, -0.5 * SPEED),
    "back": (-0.5 * SPEED, -0.5 * SPEED),
}
GOAL_REWARD = 1000.0
APPROACH = 200.0  # per metre nearer the ball
PROGRESS = 500.0  # per metre the ball comes nearer the opponents' goal
STUCK_SECONDS, STUCK_DISTANCE = 10.0, 0.02
TOUCH = 0.005  # m between the body and the ball: a touch
POSSESSION = 0.05  # m between the body and the ball: near enough to have it
CAMERA = (64, 48)
IR_USED = ("ir_left", "ir_left45", "ir_front_left", "ir_front_right", "ir_right45", "ir_right")
IR_THRESHOLD = 0.03
ROLES = {1: ("player",), 2: ("striker", "goalkeeper"), 3: ("striker", "supporter", "goalkeeper")}
# degrees: the side mouth sensors (touch), left and right of the front one. With the mouth and the
# camera they sense a ball within 2 cm of the body from -50 to +50 degrees without a gap (at 45
# degrees: to +-60, but not at +-20 degrees 5 mm away); the camera sees it beyond, within +-30.
TOUCH_ANGLE = 35.0
OPPONENTS = ("none", "scripted", "learners")
REWARDS = ("cooperative", "competitive")
ENCODERS = ("camera+ir", "camera")


class Soccer(Task):
    """A simplified soccer game of learning robots; see the module docstring."""

    name = "soccer"
    summary = ("diffdrive robots in MuJoCo play soccer on a pitch: 1 vs 1, 2 vs 2 or 3 vs 3, against nobody, a script "
               "or learners")
    default_teacher = "striker"
    options = {
        "team_size": OptionSpec(int, 1, "robots per side: 1 (1 vs 1), 2 (2 vs 2: a striker and a goalkeeper) or 3 "
                                "(3 vs 3: a striker, a supporter and a goalkeeper)"),
        "opponents": OptionSpec(str, "scripted", "the other side: none, scripted (driven by the task) or learners",
                                choices=OPPONENTS),
        "reward": OptionSpec(str, "cooperative", "cooperative (a side shares its rewards) or competitive (each robot "
                             "is paid for its own part)", choices=REWARDS),
        "shaping": OptionSpec(bool, True, "small per-step rewards for approaching the ball and moving it "
                              "towards the opponents' goal"),
        "credit": OptionSpec(bool, True, "shaping pays a cooperative side for the ball's progress only while one "
                             "of its robots touched it last (the opponents' dribbling is not charged to it)"),
        "touch": OptionSpec(bool, True, f"two more low sensors beside the mouth, {TOUCH_ANGLE:g} degrees left and "
                            "right: ball.touch_left and ball.touch_right, a ball touching the body out of the "
                            "camera's view"),
        "ball_memory": OptionSpec(bool, True, "a bit of memory, ball.was_left: the ball was last sensed on the "
                                  "robot's left"),
        "episode_steps": OptionSpec(int, 150, "control steps per episode (at control_hz: 150 at 5 Hz is 30 s)"),
        "control_hz": OptionSpec(float, 5.0, "decisions per second: each action holds the wheels for 1/control_hz s"),
        "encoder": OptionSpec(str, "camera+ir", "camera+ir (camera bits and IR levels) or camera", choices=ENCODERS),
        "noise": OptionSpec(float, 0.05, "wheel speed noise, as a fraction of the command"),
        "opponent_speed": OptionSpec(float, 0.5, "the scripted opponents' wheel speeds, as a fraction of the "
                                     "learners' (opponents=scripted)"),
    }
    # Teaching that is kept (docs/multi-robot.md, chosen on seeds 0-2 as for wall_follow): no GA in
    # taught steps, taught actions kept in greedy choices unless another predicts more by over 3
    # times their errors added, taught rules' last copies kept by deletion; and 300 teachings of up
    # to 10 steps (3000 of a 200-game run's 30000 explore steps): where a taught rule matched the
    # learner did what the striker does, and the states never taught were the rest. Gamma 0.95
    # (soccer that learns, on seeds 0-2 with touch, ball_memory and credit: goal difference in
    # games 51-100 0.53 against 0.32 at 0.9 and 0.41 at 0.97): a goal comes many 0.2 s steps
    # after the moves that made it.
    xcs_defaults = {"N": 2000, "beta": 0.2, "gamma": 0.95, "theta_GA": 25, "epsilon_0": 10.0, "chi": 0.8,
                    "mu": 0.04, "P_hash": 0.33, "p_explr": 0.3, "doActionSetSubsumption": False,
                    "ga_in_teaching": False, "taught_margin": 3.0, "taught_floor": 1,
                    "tie_tolerance": 0.0}  # exact ties: this task's figures were measured so (XCSConfig)
    teaching_defaults = {"teachings": 300, "steps_per_teaching": 10}
    summary_metrics = ("goal_difference", "goals_for", "goals_against", "touches", "possession", "ball_distance",
                       "unsensed", "system_error")
    lower_is_better = frozenset({"goals_against", "ball_distance", "unsensed", "steps", "system_error"})
    group_by = ("team", "role")  # by role when one side learns; "blue striker", "yellow striker" when both do
    conformance_options = ({"episode_steps": 30},
                           {"episode_steps": 20, "team_size": 2, "opponents": "learners", "reward": "competitive",
                            "touch": False, "ball_memory": False, "credit": False},
                           {"episode_steps": 20, "team_size": 2, "opponents": "none", "encoder": "camera",
                            "shaping": False},
                           {"episode_steps": 20, "team_size": 3})
    has_camera = True

    @classmethod
    def robot_names(cls, team_size: int = 1, opponents: str = "scripted", **options: Any) -> tuple[str, ...]:
        _check_teams(team_size, opponents)
        sides = ("blue", "yellow") if opponents == "learners" else ("blue",)  # the learners' robots
        return tuple(f"{side}_{role}" for side in sides for role in ROLES[team_size])

    def __init__(self, rng: np.random.Generator, team_size: int = 1, opponents: str = "scripted",
                 reward: str = "cooperative", shaping: bool = True, episode_steps: int = 150,
                 encoder: str = "camera+ir", noise: float = 0.05, opponent_speed: float = 0.5,
                 control_hz: float = 5.0, credit: bool = True, touch: bool = True,
                 ball_memory: bool = True) -> None:
        _check_teams(team_size, opponents)
        for key, value, allowed in (("reward", reward, REWARDS),
                                    ("encoder", encoder, ENCODERS)):
            if value not in allowed:
                raise ConfigError(f"{key}={value!r} is invalid: use one of {', '.join(allowed)}")
        if not isinstance(episode_steps, int) or episode_steps < 1:
            raise ConfigError(f"episode_steps={episode_steps!r} is invalid: use an integer >= 1")
        if not 0.0 <= noise < 1.0:
            raise ConfigError(f"noise={noise} is invalid: use a fraction in [0, 1)")
        if not 1.0 <= control_hz <= 50.0:
            raise ConfigError(f"control_hz={control_hz} is invalid: use 1 to 50 decisions per second")
        if not 0.0 < opponent_speed <= 1.0:
            raise ConfigError(f"opponent_speed={opponent_speed} is invalid: use a fraction in (0, 1]")
        self.rng = rng
        self.team_size = team_size
        self.opponents = opponents
        self.competitive = reward == "competitive"
        self.shaping = bool(shaping)
        self.credit = bool(credit)
        self.touch = bool(touch)
        self.max_steps = episode_steps
        self.noise = float(noise)
        self.opponent_speed = float(opponent_speed)
        roles = ROLES[team_size]
        # the world's robots: blue first, then yellow (if any); (side, role) each
        self.players = [("blue", role) for role in roles]
        if opponents != "none":
            self.players += [("yellow", role) for role in roles]
        n_learners = len(self.players) if opponents == "learners" else team_size
        self.sim = World("pitch", len(self.players), camera=CAMERA,
                         robot_rgba=[TEAM_RGBA[side] for side, _ in self.players], mouth=True, control_hz=control_hz,
                         side_mouths=TOUCH_ANGLE if self.touch else None)
        self.control_dt = self.sim.control_dt
        self._stuck_steps = max(1, round(STUCK_SECONDS / self.control_dt))
        self.goal_lines = {}
        for goal in self.sim.goals:  # the middle of each goal line
            self.goal_lines[goal.side] = (goal.x - math.cos(goal.yaw) * goal.half_depth,
                                          goal.y - math.sin(goal.yaw) * goal.half_depth)
        objects = ["ball", "own_goal", "opp_goal"] + (["mate"] if team_size > 1 else []) + \
                  (["opp"] if opponents != "none" else [])
        ir = IrLevels(IR_NAMES, (IR_THRESHOLD,), IR_RANGE, IR_USED) if encoder == "camera+ir" else None
        front = [IR_NAMES.index("ir_front_left"), IR_NAMES.index("ir_front_right")]
        sides = ([IR_NAMES.index(n) for n in ("ir_front_left", "ir_left45")],  # the IR rays either side of 35 degrees
                 [IR_NAMES.index(n) for n in ("ir_front_right", "ir_right45")]) if self.touch else None
        self.encoders = [SoccerEncoder(ir, SoccerVision(side, objects), front, sides, memory=ball_memory)
                         for side, _ in self.players[:n_learners]]
        self.robots = tuple(Robot(f"{side}_{role}", enc.names, tuple(ACTIONS), team=side, role=role)
                            for (side, role), enc in zip(self.players, self.encoders))
        sensing = ("ball.held", "ball.touch_left", "ball.touch_right", "ball.seen")  # the bits that sense the ball
        self._ball_bits = [np.array([k for k, name in enumerate(enc.names) if name in sensing]) for enc in self.encoders]
        self._wheels = tuple(ACTIONS.values())
        self._starts = {side: self.sim.starts_of(side) for side in ("blue", "yellow")}
        self._reset_metrics()

    # -- for teachers and the scripted side ------------------------------------------

    def side(self, player: int) -> str:
        return self.players[player][0]

    def role(self, player: int) -> str:
        return self.players[player][1]

    def own_goal(self, player: int) -> tuple[float, float]:
        """The middle of the goal line the player defends."""
        return self.goal_lines[self.side(player)]

    def opp_goal(self, player: int) -> tuple[float, float]:
        """The middle of the goal line the player attacks."""
        return self.goal_lines[other(self.side(player))]

    def ball(self) -> tuple[float, float]:
        return self.sim.ball_position()

    def _scripted(self, player: int) -> int:
        """The scripted side plays the striker's and the goalkeeper's moves (tasks/_soccer_moves.py)."""
        pose, ball = self.sim.pose(player), self.ball()
        if self.role(player) == "goalkeeper":
            return goalkeeper_action(pose, ball, self.own_goal(player))
        if self.role(player) == "supporter":
            return supporter_action(pose, ball, self.opp_goal(player), self.mate_poses(player))
        return striker_action(pose, ball, self.opp_goal(player))

    def mate_poses(self, player: int) -> list[tuple[float, float, float]]:
        """The poses of the player's team-mates."""
        side = self.side(player)
        return [self.sim.pose(k) for k in range(len(self.players)) if k != player and self.side(k) == side]

    # -- episode bookkeeping ----------------------------------------------------------

    def _reset_metrics(self) -> None:
        n = len(self.players)
        self.steps = 0
        self.score = {"blue": 0, "yellow": 0}
        self._touches = [0] * n
        self._in_touch = [False] * n
        self._possession = [0] * n
        self._unsensed = [0] * n
        self._distance = [0.0] * n
        self.last_toucher: int | None = None
        self._stuck_anchor = (0.0, 0.0)
        self._stuck = 0
        self.kickoffs = 0

    def kickoff(self) -> None:
        """Every robot back to a start pose of its side, the ball at the centre spot, at rest."""
        poses = []
        for side in ("blue", "yellow"):
            members = [i for i, (s, _) in enumerate(self.players) if s == side]
            if not members:
                continue
            starts = self._starts[side]
            keeper = [i for i in members if self.role(i) == "goalkeeper"]
            rest = list(range(1, len(starts))) if keeper else list(range(len(starts)))
            drawn = self.rng.choice(len(rest), size=len(members) - len(keeper), replace=False).tolist()
            picks = iter([rest[k] for k in drawn])
            poses += [starts[0] if i in keeper else starts[next(picks)] for i in members]
        self.sim.reset(poses)  # the ball to where the model has it: the centre spot
        for encoder in self.encoders:
            encoder.reset()
        self.last_toucher = None
        self._in_touch = [False] * len(self.players)
        self._stuck_anchor = self.ball()
        self._stuck = 0

    # -- dm_env interface ------------------------------------------------------------

    def observation_spec(self) -> tuple[dict[str, specs.Array], ...]:
        width, height = CAMERA
        specs_ = []
        for i, robot in enumerate(self.robots):
            spec = {"bits": self.bits_spec(i),
                    "ir": specs.BoundedArray((len(IR_NAMES),), np.float64, 0.0, IR_RANGE, name=f"{robot.name}/ir"),
                    "mouth": specs.BoundedArray((), np.float64, 0.0, IR_RANGE, name=f"{robot.name}/mouth")}
            if self.touch:
                spec["side_mouths"] = specs.BoundedArray((2,), np.float64, 0.0, IR_RANGE,
                                                         name=f"{robot.name}/side_mouths")
            spec["camera"] = specs.Array((height, width, 3), np.uint8, name=f"{robot.name}/camera")
            specs_.append(spec)
        return tuple(specs_)

    def _observe(self) -> tuple[dict[str, np.ndarray], ...]:
        sim = self.sim
        self._ir = irs = [sim.ir(i) for i in range(self.n_robots)]
        self._image = images = [sim.render(i) for i in range(self.n_robots)]
        observations = []
        for i, (enc, ir, image) in enumerate(zip(self.encoders, irs, images)):
            mouth = sim.mouth(i)
            sides = sim.side_mouths(i) if self.touch else None
            obs = {"bits": enc.encode(ir, image, mouth, sides), "ir": ir, "mouth": np.float64(mouth)}
            if sides is not None:
                obs["side_mouths"] = sides
            obs["camera"] = image
            observations.append(obs)
        return tuple(observations)

    def _reset(self):
        self._reset_metrics()
        self.kickoff()
        return self._observe()

    def _ball_gaps(self) -> list[float]:
        bx, by = self.ball()
        reach = BODY_RADIUS + self.sim.ball_radius
        return [math.hypot(x - bx, y - by) - reach for x, y, _ in (self.sim.pose(i) for i in range(len(self.players)))]

    def _step(self, actions: tuple[int, ...]):
        sim, n = self.sim, len(self.players)
        ball_before = self.ball()
        gaps_before = self._ball_gaps()
        chosen = list(actions) + [self._scripted(i) for i in range(self.n_robots, n)]
        jitter = 1.0 + self.noise * self.rng.standard_normal(2 * n)
        wheels = []
        for i, a in enumerate(chosen):
            left, right = self._wheels[a]
            scale = 1.0 if i < self.n_robots else self.opponent_speed
            wheels.append((left * scale * jitter[2 * i], right * scale * jitter[2 * i + 1]))
        sim.step(wheels)
        self.steps += 1
        ball = self.ball()
        gaps = self._ball_gaps()
        touching = [g < TOUCH for g in gaps]
        for i in range(n):
            self._touches[i] += touching[i] and not self._in_touch[i]
            self._distance[i] += gaps[i] + BODY_RADIUS + sim.ball_radius
        self._in_touch = touching
        if any(touching):
            self.last_toucher = min((i for i in range(n) if touching[i]), key=lambda i: gaps[i])
        nearest = min(range(n), key=lambda i: gaps[i])
        if gaps[nearest] < POSSESSION:
            self._possession[nearest] += 1
        rewards = [0.0] * self.n_robots
        conceded = sim.goal()  # the side whose goal the ball is in
        if conceded is not None:
            scorer = other(conceded)
            self.score[scorer] += 1
            for i in range(self.n_robots):
                sign = 1.0 if self.side(i) == scorer else -1.0
                if not self.competitive or i == self.last_toucher:
                    rewards[i] += sign * GOAL_REWARD
        elif self.shaping:
            self._shape(rewards, ball_before, ball, gaps_before, gaps)
        moved = math.hypot(ball[0] - self._stuck_anchor[0], ball[1] - self._stuck_anchor[1])
        if moved > STUCK_DISTANCE:
            self._stuck_anchor, self._stuck = ball, 0
        else:
            self._stuck += 1
        if conceded is not None or self._stuck >= self._stuck_steps:
            self.kickoff()
            self.kickoffs += 1
        observations = self._observe()
        for i, obs in enumerate(observations):
            self._unsensed[i] += not obs["bits"][self._ball_bits[i]].any()
        return observations, rewards, LIMIT if self.steps >= self.max_steps else None

    def _shape(self, rewards: list[float], ball_before: tuple[float, float], ball: tuple[float, float],
               gaps_before: list[float], gaps: list[float]) -> None:
        for i in range(self.n_robots):
            side = self.side(i)
            gx, gy = self.goal_lines[other(side)]
            progress = math.hypot(ball_before[0] - gx, ball_before[1] - gy) - math.hypot(ball[0] - gx, ball[1] - gy)
            if self.competitive:
                approach = gaps_before[i] - gaps[i]
                mine = self.last_toucher == i
            else:
                team = [k for k in range(len(self.players)) if self.side(k) == side]
                approach = min(gaps_before[k] for k in team) - min(gaps[k] for k in team)
                mine = not self.credit or (self.last_toucher is not None and self.side(self.last_toucher) == side)
            rewards[i] += APPROACH * approach + (PROGRESS * progress if mine else 0.0)

    def reward_scale(self, gamma: float) -> float:
        """A goal's reward, 1000, at any gamma (the shaping terms are a few units a step)."""
        return GOAL_REWARD

    def world(self, robot: int = 0) -> Soccer:
        return self

    def layout(self) -> dict[str, list]:
        """The pitch's walls; the robots in their side's colour, as on their bodies (TEAM_RGBA);
        the ball in its model colour and the scripted side (things) in theirs."""
        def rgb(rgba: Sequence[float]) -> tuple[int, int, int]:
            return tuple(int(round(255 * c)) for c in rgba[:3])

        ball = self.sim.physics.named.model.geom_rgba["ball"]
        return {"segments": [(w.x0, w.y0, w.x1, w.y1) for w in self.sim.walls], "robot_radius": BODY_RADIUS,
                "ray_reach": IR_RANGE, "ray_levels": (IR_THRESHOLD,),
                "robot_colours": [rgb(TEAM_RGBA[robot.team]) for robot in self.robots],
                "things": {"ball": rgb(ball), **{self._player_name(i): rgb(TEAM_RGBA[self.side(i)])
                                                 for i in range(self.n_robots, len(self.players))}}}

    def _player_name(self, player: int) -> str:
        """A player's name, as a task robot's (``{side}_{role}``)."""
        return "_".join(self.players[player])

    def things(self) -> dict[str, tuple[float, float, float]]:
        """The ball, and the scripted side's robots (they are not task robots): (x, y, radius)."""
        x, y = self.ball()
        things = {"ball": (x, y, self.sim.ball_radius)}
        for i in range(self.n_robots, len(self.players)):
            px, py, _ = self.sim.pose(i)
            things[self._player_name(i)] = (px, py, BODY_RADIUS)
        return things

    def pose(self, robot: int = 0) -> tuple[float, float, float]:
        return self.sim.pose(robot)

    def rays(self, robot: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        return self.sim.ir_rays(robot, self._ir[robot])

    def image(self, robot: int = 0) -> np.ndarray:
        return self._image[robot]

    def alarm(self, robot: int = 0) -> str | None:
        near = float(self._ir[robot].min())
        return f"proximity alarm: an obstacle {100 * near:.1f} cm away" if near < 0.01 else None

    def problem_metrics(self, robot: int = 0) -> dict[str, float]:
        side = self.side(robot)
        goals_for, goals_against = self.score[side], self.score[other(side)]
        n = max(self.steps, 1)
        return {"goal_difference": float(goals_for - goals_against), "goals_for": float(goals_for),
                "goals_against": float(goals_against), "touches": float(self._touches[robot]),
                "possession": self._possession[robot] / n, "ball_distance": self._distance[robot] / n,
                "unsensed": self._unsensed[robot] / n}

    def close(self) -> None:
        self.sim.close()


def _check_teams(team_size: int, opponents: str) -> None:
    if team_size not in ROLES or isinstance(team_size, bool):
        raise ConfigError(f"team_size={team_size!r} is invalid: use 1 (1 vs 1), 2 (2 vs 2) or 3 (3 vs 3)")
    if opponents not in OPPONENTS:
        raise ConfigError(f"opponents={opponents!r} is invalid: use one of {', '.join(OPPONENTS)}")
