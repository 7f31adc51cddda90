"""Real-time factor of the full soccer loop, beside dm_control's own soccer on the same machine.

Runs explore+exploit episode pairs of ``soccer`` 2 vs 2 (``--team-size`` 1 or 3: 1 vs 1, 3 vs
3) with learners on both sides (``opponents=learners``; 2 vs 2 is four robots, each
with its own learner, its own 64x48 camera rendered every step and its OpenCV sensing)
through the run's driver (``build`` and ``Driver``, as ``ics-lab run`` does), and prints
simulated seconds per wall-clock second: once without teachers, and once taught (the
striker teaching each side's striker or player, the supporter each supporter and the
goalkeeper each goalkeeper, with the task's teaching defaults).

Then it steps dm_control's soccer (``dm_control.locomotion.soccer.load``, as many a side, its
default walkers and pitch) for as many simulated seconds, with random actions drawn
uniformly from each player's action spec by a seeded numpy generator, resetting when an
episode ends (a goal or its time limit; the resets are timed too: that is its normal
cost). Its simulated time is steps times the environment's own control timestep. If its
observations include camera images by default, the output says so; they are measured
as they come.

    python benchmarks/soccer_speed.py [--pairs 3] [--seed 0] [--team-size 2] [--control-hz HZ] [--skip-dm-control]
    python benchmarks/soccer_speed.py --baseline REV [--turns 5]   (this tree and git revision REV in turns)

Each tree runs the soccer task of its own defaults: against a tree before the soccer study
(which made the touch sensors, two more rangefinders a robot, and the memory bit the
default), the two loops differ by that work too.
"""

from __future__ import annotations

import _one_thread  # noqa: F401, I001  (one thread per process: before numpy, MuJoCo and OpenCV)

import argparse
import math
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported; ics_lab.sim does the same

import ics_lab.sim  # noqa: E402, F401  (sets the rendering backend before mujoco or dm_control are imported)
import numpy as np  # noqa: E402
from _side_by_side import Figure, add_options, forwarded, side_by_side

FIGURES = tuple(Figure(f"{label} real-time factor", rf"^{label}\s.*real-time factor\s+([0-9.]+)x", "higher")
                for label in ("soccer:untaught", "soccer:taught", "dm_control:soccer"))

TARGET = 20  # real-time factor we aim at for the soccer loop
ROLES = {1: ("player",), 2: ("striker", "goalkeeper"), 3: ("striker", "supporter", "goalkeeper")}
TEACHES = {"player": "striker", "striker": "striker", "supporter": "supporter", "goalkeeper": "goalkeeper"}


def teachers(team_size: int) -> dict[str, str]:
    """Untaught, and taught: each learner by its role's teacher (both sides learn)."""
    taught = "+".join(f"{side}_{role}={TEACHES[role]}" for side in ("blue", "yellow") for role in ROLES[team_size])
    return {"untaught": "none", "taught": taught}


def measure(teacher: str, pairs: int, seed: int, control_hz: float | None = None,
            team_size: int = 2) -> tuple[float, float, int, float]:
    """Simulated seconds, wall seconds, teachings given and decisions per second of ``pairs``
    explore+exploit pairs (at the task's default decision rate, or ``control_hz`` with
    episodes of the same 30 s)."""
    from ics_lab.runs.driver import Driver
    from ics_lab.runs.run import RunSpec, build

    options = {"team_size": team_size, "opponents": "learners"}
    if control_hz is not None:
        options.update(control_hz=control_hz, episode_steps=round(30 * control_hz))
    spec = RunSpec("soccer", teacher, seed=seed, problems=pairs, task_options=options)
    task, sessions, _ = build(spec)
    try:
        with Driver(task, sessions) as driver:
            steps = 0
            start = time.perf_counter()
            for problem in range(1, pairs + 1):
                for explore in (True, False):
                    steps += driver.run_problem(explore, problem).steps
            wall = time.perf_counter() - start
        return steps * task.control_dt, wall, sum(s.teachings for s in sessions), 1.0 / task.control_dt
    finally:
        task.close()


def _cameras(observation_spec: object) -> list[str]:
    """The image observations (height x width x channels) of a dm_control environment's spec."""
    per_player = observation_spec if isinstance(observation_spec, (list, tuple)) else [observation_spec]
    found = []
    for i, spec in enumerate(per_player):
        for name, array in (spec.items() if hasattr(spec, "items") else []):
            shape = tuple(getattr(array, "shape", ()))
            if len(shape) == 3 and shape[-1] in (1, 3, 4):
                found.append(f"player {i} {name} {shape[1]}x{shape[0]}")
    return found


def measure_dm_control(simulated: float, seed: int, team_size: int = 2
                       ) -> tuple[float, float, int, float, str, list[str]]:
    """dm_control soccer ``team_size`` a side with random actions for at least ``simulated`` seconds: simulated seconds,
    wall seconds, episodes begun, its control timestep, its walkers' class and its camera observations."""
    from dm_control.locomotion import soccer

    env = soccer.load(team_size=team_size, random_state=seed)
    try:
        dt = float(env.control_timestep())
        if not dt > 0:
            raise SystemExit(f"dm_control soccer reports a control timestep of {dt}: cannot convert steps to seconds")
        action_specs = env.action_spec()
        if not isinstance(action_specs, (list, tuple)):
            action_specs = [action_specs]
        cameras = _cameras(env.observation_spec())
        players = getattr(env.task, "players", [])
        walker = type(players[0].walker).__name__ if players else "?"
        rng = np.random.default_rng(seed)
        n_steps = math.ceil(simulated / dt - 1e-9)
        start = time.perf_counter()
        ts = env.reset()
        episodes = 1
        for _ in range(n_steps):
            if ts.last():
                ts = env.reset()
                episodes += 1
            ts = env.step([rng.uniform(s.minimum, s.maximum, s.shape) for s in action_specs])
        wall = time.perf_counter() - start
        return n_steps * dt, wall, episodes, dt, walker, cameras
    finally:
        env.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", type=int, default=3, help="explore+exploit episode pairs (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the runs and of dm_control's actions (default 0)")
    parser.add_argument("--skip-dm-control", action="store_true", help="measure only the soccer task")
    parser.add_argument("--control-hz", type=float, default=None,
                        help="the robots' decisions per second (default: the task's, 5), episodes of 30 s")
    parser.add_argument("--team-size", type=int, choices=(1, 2, 3), default=2,
                        help="robots per side, both sides learning (default 2: 2 vs 2)")
    add_options(parser)
    args = parser.parse_args(argv)
    if args.baseline:
        return side_by_side("soccer_speed.py", args.baseline, args.turns, forwarded(argv), FIGURES)
    if args.pairs < 1:
        parser.error("--pairs: give at least 1")
    factors = {}
    simulated = 0.0
    n = 2 * args.team_size
    for label, teacher in teachers(args.team_size).items():
        simulated, wall, teachings, hz = measure(teacher, args.pairs, args.seed, args.control_hz, args.team_size)
        factors[label] = simulated / wall
        what = f"{n} learners, {n} cameras, {hz:g} Hz" + (f", {teachings} teachings" if teacher != "none" else
                                                         ", no teachers")
        print(f"{'soccer:' + label:20s} {simulated:7.1f} s simulated in {wall:6.2f} s: real-time factor "
              f"{factors[label]:6.1f}x (target >= {TARGET}x; {args.team_size} vs {args.team_size}, {what})",
              flush=True)
    if args.skip_dm_control:
        return 0
    try:
        import dm_control.locomotion.soccer  # noqa: F401
    except ImportError as exc:
        print(f"dm_control soccer: not measured ({exc}); install dm_control, or pass --skip-dm-control")
        return 1
    sim, wall, episodes, dt, walker, cameras = measure_dm_control(simulated, args.seed, args.team_size)
    factor = sim / wall
    seen = (f"renders camera observations by default, measured as they come: {', '.join(cameras)}" if cameras
            else "no camera observations by default")
    ours = ", ".join(f"{label} {factors[label] / factor:.2f}" for label in factors)
    print(f"{'dm_control:soccer':20s} {sim:7.1f} s simulated in {wall:6.2f} s: real-time factor {factor:6.1f}x "
          f"({args.team_size} vs {args.team_size} {walker}, random actions, {round(sim / dt)} steps of {dt:g} s, "
          f"{episodes} episodes; {seen}; "
          f"ours / dm_control: {ours})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
