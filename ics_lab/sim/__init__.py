"""MuJoCo through dm_control.mjcf: robots, arenas, stepping at the control rate, rendering.

Headless by default: MUJOCO_GL=egl is set before mujoco is first imported, unless
the user set it. LP_NUM_THREADS=0 (unless set) makes Mesa's software renderer draw
in the calling thread: for the small onboard camera images that is about 3 times
faster than handing each frame to its worker threads (0.5 ms against 1.45 ms per
64x48 frame during a run on 2 cores). Set it to a positive number for large images.

May import: mujoco, dm_control, the assets helper and errors (never the learner).
"""

import os
import sys

# mujoco picks its OpenGL backend when it is imported: imported before this module without
# MUJOCO_GL, it chose a windowed one (GLFW), and rendering fails on a machine without a display.
MUJOCO_CAME_FIRST = "mujoco" in sys.modules and "MUJOCO_GL" not in os.environ
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("LP_NUM_THREADS", "0")
