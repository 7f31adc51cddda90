"""Real-time factor of the full wall-following loop: physics, sensing, XCS and teacher.

Runs explore+exploit episode pairs of ``wall_follow`` through the run's driver, one
ICS session per robot (teacher: wall_follower, with a budget), and prints simulated
seconds per wall-clock second, without the camera (IR encoder) and with a 64x48
camera image and its colour feature in the encoder (ir+camera), for one robot and
for two robots in one arena (each with its own learner and teacher).

Beside each, in the same call, its ceiling: the same actions replayed on a fresh task of
the same options, through the physics alone (the IR rangefinders are MuJoCo sensors, which
every physics step computes) and, with the camera, each robot's frame rendered at every
step as its encoder needs it: no encoding, learning, teaching or driver. The loop's share
of its ceiling is what the loop costs beyond physics and rendering (target: 0.85 with IR,
0.8 with the camera).

``--baseline REV`` measures git revision REV of this repository in turns with this
tree (benchmarks/_side_by_side.py) and prints both and their ratio.

    python benchmarks/wall_follow_speed.py [--pairs 12] [--arena square] [--robots 1,2]
    python benchmarks/wall_follow_speed.py --baseline 12033b2 [--turns 5]
"""

from __future__ import annotations

import _one_thread  # noqa: F401, I001  (one thread per process: before numpy, MuJoCo and OpenCV)

import argparse
import time

from _side_by_side import Figure, add_options, forwarded, side_by_side

ENCODERS = (("ir", 100), ("ir+camera", 20))  # encoder, target real-time factor for one robot
LABELS = ("ir", "ir+camera", "ir:2-robots", "ir+camera:2-robots")
FIGURES = tuple(Figure(f"{label} real-time factor", rf"^{label.replace('+', r'[+]')}\s.*real-time factor\s+([0-9.]+)x",
                       "higher") for label in LABELS) + \
    tuple(Figure(f"{label} share of ceiling", rf"^{label.replace('+', r'[+]')}\s.*of its ceiling\s+([0-9.]+)", "higher")
          for label in LABELS)


def _spec(encoder: str, pairs: int, arena: str, robots: int):
    from ics_lab.runs.run import RunSpec

    return RunSpec("wall_follow", "wall_follower", seed=0, problems=pairs, teachings=100, steps_per_teaching=10,
                   task_options={"encoder": encoder, "arena": arena, "robots": robots})


def measure(encoder: str, pairs: int, arena: str, robots: int = 1) -> tuple[float, float, list[list[int]]]:
    """Simulated and wall seconds of the loop, and the actions it took, step by step."""
    from ics_lab.runs.driver import Driver
    from ics_lab.runs.run import build

    task, sessions, _ = build(_spec(encoder, pairs, arena, robots))
    taken: list[list[int]] = []
    driver = Driver(task, sessions, on_step=lambda views, actions, ts: taken.append(list(actions)))
    start = time.perf_counter()
    for _ in range(pairs):
        for explore in (True, False):
            driver.run_problem(explore)
    wall = time.perf_counter() - start
    simulated = 2 * pairs * task.max_steps * task.control_dt
    task.close()
    return simulated, wall, taken


def ceiling(encoder: str, pairs: int, arena: str, robots: int, taken: list[list[int]]) -> float:
    """Wall seconds of the physics (and the encoder's camera frames) alone for the actions
    ``taken``, a fresh task's episodes begun where the loop's were (see the docstring)."""
    from ics_lab.runs.run import build

    task, _, _ = build(_spec(encoder, pairs, arena, robots))
    sim, wheels, render = task.sim, task._wheels, task.encoder.needs_camera  # the task's own wheel speeds
    steps = task.max_steps
    start = time.perf_counter()
    for k, actions in enumerate(taken):
        if k % steps == 0:
            task.reset()  # the start poses, as each of the loop's episodes began
        sim.step([wheels[a] for a in actions])
        if render:
            for i in range(robots):
                sim.render(i)
    wall = time.perf_counter() - start
    task.close()
    return wall


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", type=int, default=12, help="explore+exploit episode pairs (default 12)")
    parser.add_argument("--arena", default="square")
    parser.add_argument("--robots", default="1,2", help="robot counts to measure (default 1,2)")
    add_options(parser)
    parser.add_argument("--repeats", dest="turns", type=int, default=argparse.SUPPRESS,
                        help=argparse.SUPPRESS)  # the old name of --turns
    args = parser.parse_args(argv)
    if args.baseline:
        return side_by_side("wall_follow_speed.py", args.baseline, args.turns,
                            forwarded(argv, ("--baseline", "--turns", "--repeats")), FIGURES)
    for robots in (int(n) for n in args.robots.split(",")):
        for encoder, target in ENCODERS:
            simulated, wall, taken = measure(encoder, args.pairs, args.arena, robots)
            bare = ceiling(encoder, args.pairs, args.arena, robots, taken)
            goal = f"(target >= {target}x)" if robots == 1 else f"({robots} robots, each learning)"
            label = encoder if robots == 1 else f"{encoder}:{robots}-robots"
            share = f"target {0.85 if encoder == 'ir' else 0.8}"
            print(f"{label:20s} {simulated:7.1f} s simulated in {wall:6.2f} s: real-time factor "
                  f"{simulated / wall:6.1f}x {goal}; ceiling {simulated / bare:6.1f}x "
                  f"({'physics' if encoder == 'ir' else 'physics and camera frames'}): of its ceiling "
                  f"{bare / wall:.3f} ({share})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
