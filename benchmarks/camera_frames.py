"""The cost of one robot's camera frame against the robots in the arena.

Every camera frame draws the whole scene, every robot in it: so N robots with cameras
render N frames a step, each dearer the more robots there are. For each robot count, a
``World`` of the square arena with a 64x48 camera renders its robots' cameras in turn
(after a first frame each, which sets up the context), and prints the microseconds a frame
and the frames a second, the scene's geoms, and the cost of one control step's frames (one
a robot).

    python benchmarks/camera_frames.py [--robots 1,2,4,6] [--frames 600] [--size 64x48]
"""

from __future__ import annotations

import _one_thread  # noqa: F401, I001  (one thread per process: before numpy, MuJoCo and OpenCV)

import argparse
import time

import ics_lab.sim  # noqa: F401  (sets the rendering backend before mujoco is imported)
from ics_lab.sim.world import World


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", default="1,2,4,6", help="robot counts (default 1,2,4,6; the square arena has 6 "
                        "start poses)")
    parser.add_argument("--frames", type=int, default=600, help="frames timed for each count (default 600)")
    parser.add_argument("--size", default="64x48", help="camera width x height (default 64x48, the tasks')")
    args = parser.parse_args(argv)
    try:
        counts = [int(n) for n in args.robots.split(",")]
        width, height = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        parser.error(f"--robots {args.robots} / --size {args.size}: give counts like 1,2,4 and a size like 64x48")
    if args.frames < 1 or any(n < 1 for n in counts):
        parser.error("--frames and every robot count must be at least 1")
    print(f"{'robots':>6s} {'geoms':>6s} {'us/frame':>9s} {'frames/s':>9s} {'us/step':>9s}")
    for n in counts:
        world = World("square", n, camera=(width, height))
        try:
            for robot in range(n):
                world.render(robot)
            start = time.perf_counter()
            for i in range(args.frames):
                world.render(i % n)
            frame = (time.perf_counter() - start) / args.frames
            geoms = world._camera._scene.ngeom
        finally:
            world.close()
        print(f"{n:6d} {geoms:6d} {1e6 * frame:9.0f} {1 / frame:9.0f} {1e6 * frame * n:9.0f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
