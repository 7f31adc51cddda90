"""Soccer vision: a robot's camera frame -> named bits about the ball, the goals and the robots.

Each object is found by its colour (OpenCV, HSV thresholds on the image of the pitch in
models/arenas/pitch.xml, rendered without shadows): the orange ball, the blue and the yellow
goal's walls, and the two teams' body colours (``TEAM_RGBA``: magenta for the blue side,
cyan for the yellow side, chosen to be far in hue from the ball, both goals and the green
floor). For every object the encoder gives five bits, named ``<object>.<bit>``:

- ``seen``: at least ``MIN_PIXELS`` pixels of its colour in the image;
- ``left``, ``centre``, ``right``: the third of the image that holds the centroid of those
  pixels (all 0 when not seen);
- ``near``: the lowest of those pixels lies in the bottom part of the image (below
  ``NEAR_ROW`` of its height). Everything here stands on the floor and the camera looks
  level, so a lower bottom edge is a nearer object: about 0.2 m from the camera for the
  ball and the robots (row 0.7), about 0.35 m for a goal (row 0.62), with the 56-degree
  camera of models/diffdrive/diffdrive.xml.

The objects are named from the robot's side: ``ball``, ``own_goal``, ``opp_goal``,
``mate`` (a team-mate: the own team's colour) and ``opp`` (an opponent). Which colour is
which depends on the robot's side ("blue" defends the blue goal and wears magenta).
``SoccerEncoder`` adds the IR levels of the wall_follow encoder (walls and robots close)
and ``ball.held`` from the mouth sensor (a ball touching the robot's front); with side mouth
sensors, ``ball.touch_left`` and ``ball.touch_right`` (a ball touching the body off its axis,
where the camera does not see it); and with ``memory``, ``ball.was_left`` (where the ball was
last sensed).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ics_lab.errors import ConfigError
from ics_lab.sensing.encoders import Encoder, IrLevels

# Body colours (r, g, b, a) of each side's robots.
TEAM_RGBA = {"blue": (0.85, 0.1, 0.85, 1.0), "yellow": (0.1, 0.85, 0.85, 1.0)}
SIDES = ("blue", "yellow")
# OpenCV HSV ranges (H in 0-179): the colours of pitch.xml and TEAM_RGBA as rendered, shading included.
COLOURS = {
    "ball": ((6, 150, 60), (19, 255, 255)),     # orange, H 13
    "yellow": ((21, 120, 60), (34, 255, 255)),  # the yellow goal, H 25
    "blue": ((104, 120, 40), (126, 255, 255)),  # the blue goal, H 114
    "magenta": ((138, 120, 40), (170, 255, 255)),  # the blue side's robots, H 150
    "cyan": ((80, 120, 40), (100, 255, 255)),   # the yellow side's robots, H 90 (the floor is H 60, S 114)
}
TEAM_COLOUR = {"blue": "magenta", "yellow": "cyan"}
MIN_PIXELS = {"ball": 2, "own_goal": 3, "opp_goal": 3, "mate": 3, "opp": 3}
NEAR_ROW = {"ball": 0.7, "own_goal": 0.62, "opp_goal": 0.62, "mate": 0.7, "opp": 0.7}
BITS = ("seen", "left", "centre", "right", "near")
OBJECTS = ("ball", "own_goal", "opp_goal", "mate", "opp")


def other(side: str) -> str:
    return SIDES[1 - SIDES.index(side)]


class SoccerVision(Encoder):
    """The camera bits of one robot of ``side``; ``objects`` picks which objects it looks for
    (a robot without team-mates has no ``mate`` bits, one without opponents no ``opp`` bits)."""

    needs_camera = True

    def __init__(self, side: str, objects: Sequence[str] = OBJECTS) -> None:
        if side not in SIDES:
            raise ConfigError(f"side {side!r} is unknown: use blue or yellow")
        unknown = [o for o in objects if o not in OBJECTS]
        if unknown or not objects:
            raise ConfigError(f"soccer vision object {unknown[0] if unknown else None!r} is unknown: "
                              f"choose from {', '.join(OBJECTS)}")
        self.side = side
        self.objects = tuple(objects)
        colour = {"ball": "ball", "own_goal": side, "opp_goal": other(side), "mate": TEAM_COLOUR[side],
                  "opp": TEAM_COLOUR[other(side)]}
        self._ranges = [tuple(np.array(v, dtype=np.uint8) for v in COLOURS[colour[o]]) for o in self.objects]
        self._min = [MIN_PIXELS[o] for o in self.objects]
        self._near = [NEAR_ROW[o] for o in self.objects]
        self.names = tuple(f"{o}.{b}" for o in self.objects for b in BITS)

    def encode(self, ir: np.ndarray | None = None, image: np.ndarray | None = None) -> np.ndarray:
        import cv2

        if image is None:
            raise ConfigError("soccer vision needs the camera image: make the world with a camera")
        height, width = image.shape[:2]
        hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
        out = np.zeros(len(self.names), dtype=np.uint8)
        for k, ((low, high), least, near) in enumerate(zip(self._ranges, self._min, self._near)):
            mask = cv2.inRange(hsv, low, high)
            moments = cv2.moments(mask, binaryImage=True)
            if moments["m00"] < least:
                continue
            column = moments["m10"] / moments["m00"]
            rows = np.flatnonzero(mask.any(axis=1))
            base = 5 * k
            out[base] = 1
            out[base + 1 + min(2, int(3 * column / width))] = 1  # left, centre, right third
            out[base + 4] = rows[-1] + 1 >= near * height
        return out


class SoccerEncoder(Encoder):
    """The IR levels (``IrLevels``, or none), then ``ball.held``, the side touches and the
    memory bit (when asked for), then the soccer vision bits.

    ``ball.held``: the ball is in the robot's mouth, touching its front, which neither the
    camera (the body hides it) nor the IR ring (it looks over a golf ball) can see. It reads
    the mouth sensor (``World(mouth=True)``, low at the front): nearer than ``HELD``, while
    the front IR sensors (``front``: their indices in the IR readings) see nothing within
    ``HELD_CLEAR``, for a wall or a robot there trips them too.

    ``sides`` (for the two side mouth sensors of ``World(side_mouths=A)``, left then right, the
    indices of the IR sensors whose rays pass above theirs: those on either side of that angle):
    ``ball.touch_left`` / ``ball.touch_right``, the low sensor on that side nearer than
    ``TOUCH_NEAR`` while those IR sensors see nothing within ``HELD_CLEAR``: something low, the
    ball, touching the body there (a wall or a robot trips the IR sensors too).

    ``memory``: ``ball.was_left``, 1 while the last sighting of the ball (the camera's left
    third, or a touch on the left) was on the left, 0 after one in the centre or on the right,
    or a held ball; ``reset`` forgets it (0), as at a kick-off. It is the one bit of state an
    encoder keeps: a ball lost from view can be looked for on the side it went."""

    needs_camera = True
    HELD = 0.01  # m from the rim to the ball
    HELD_CLEAR = 0.03  # m: nothing this near the upper front sensors
    TOUCH_NEAR = 0.03  # m from the rim to the ball, for a side touch

    def __init__(self, ir: IrLevels | None, vision: SoccerVision, front: Sequence[int],
                 sides: Sequence[Sequence[int]] | None = None, memory: bool = False) -> None:
        self.ir, self.vision = ir, vision
        self._front = np.asarray(front, dtype=int)
        self._sides = None if sides is None else [np.asarray(side, dtype=int) for side in sides]
        self.memory = bool(memory)
        self._was_left = 0
        own = ("ball.held",) + (("ball.touch_left", "ball.touch_right") if sides is not None else ()) + \
              (("ball.was_left",) if memory else ())
        self.names = (ir.names if ir is not None else ()) + own + vision.names
        ball = vision.objects.index("ball") if "ball" in vision.objects else None
        self._ball = None if ball is None else 5 * ball  # the ball's seen bit among the vision bits

    def reset(self) -> None:
        """Forget where the ball was (``ball.was_left`` 0)."""
        self._was_left = 0

    def encode(self, ir: np.ndarray, image: np.ndarray | None = None, mouth: float | None = None,
               side_mouths: np.ndarray | None = None) -> np.ndarray:
        if mouth is None:
            raise ConfigError("the soccer encoder needs the mouth sensor's range: make the world with mouth=True")
        own = [mouth < self.HELD and bool((ir[self._front] >= self.HELD_CLEAR).all())]
        if self._sides is not None:
            if side_mouths is None:
                raise ConfigError("this soccer encoder needs the side mouth sensors' ranges: make the world with "
                                  "side_mouths=ANGLE")
            own += [side_mouths[k] < self.TOUCH_NEAR and bool((ir[self._sides[k]] >= self.HELD_CLEAR).all())
                    for k in (0, 1)]
        seen = self.vision.encode(None, image)
        if self.memory:
            left = right = False
            if self._ball is not None and seen[self._ball]:
                left, right = bool(seen[self._ball + 1]), not seen[self._ball + 1]
            if self._sides is not None:
                left, right = left or own[1], right or own[2]
            if own[0] or right:
                self._was_left = 0
            elif left:
                self._was_left = 1
            own.append(self._was_left)
        own = np.array(own, dtype=np.uint8)
        return np.concatenate([own, seen] if self.ir is None else [self.ir.encode(ir), own, seen])
