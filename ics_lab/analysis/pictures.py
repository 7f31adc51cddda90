"""Pictures of what robots did: the arena from above, each robot's path, the moving things.

``draw`` takes plain data (the task's layout, the robots' traces, the things' paths) and
writes a PNG with matplotlib's Agg backend. The file holds no date and no software version
(the PNG's metadata is left out), so the same traces give the same bytes with the same
versions of matplotlib and its libraries.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REWARDED = "#2a9d3a"  # a step the task rewarded (wall following: in the band, moving along the wall)
UNREWARDED = "#e07b39"
WALL = "#8c5a2b"
ROCK, FOOD = "#786048", "#3cb44b"
JUMP = 0.1  # a step longer than this share of the arena is a jump (a kick-off), not driven: not drawn
LINE_STYLES = ("solid", (0, (6, 2)), (0, (1, 1.5)))  # the first, second, third robot of one colour


@dataclass
class Trace:
    """One robot's episode: its poses (x, y, heading) at every step and after the last, and
    the reward of every step."""

    name: str
    colour: tuple[int, int, int]
    poses: np.ndarray  # (steps + 1, 3)
    rewards: np.ndarray  # (steps,)
    figures: dict[str, float] = field(default_factory=dict)  # the episode's metrics


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*(int(c) for c in rgb[:3]))


def draw(path: str | Path, layout: dict, traces: list[Trace], things: dict[str, tuple[tuple[int, int, int], np.ndarray]],
         title: str, rewarded: str | None = None, size: float = 6.0) -> Path:
    """Write the picture to ``path`` (PNG). ``things``: name -> (colour, (steps, 2) positions).
    ``rewarded``: what a rewarded step means, to colour each path by its steps' rewards
    (None: each path in its robot's colour)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Rectangle

    plt.rcParams["svg.hashsalt"] = "ics-lab"
    fig, ax = plt.subplots(figsize=(size, size), dpi=100)
    try:
        for x0, y0, x1, y1 in layout.get("segments") or ():
            ax.plot([x0, x1], [y0, y1], color=WALL, linewidth=2.5, solid_capstyle="round", zorder=2)
        for x, y, r in layout.get("circles") or ():
            ax.add_patch(Circle((x, y), r, facecolor="#d9b38c", edgecolor=WALL, linewidth=1.5, zorder=2))
        for x, y, kind in layout.get("cells") or ():
            ax.add_patch(Rectangle((x - 0.45, y - 0.45), 0.9, 0.9, facecolor=FOOD if kind == "food" else ROCK,
                                   edgecolor="none", zorder=1))
        span = _span(layout, np.concatenate([t.poses for t in traces]) if traces else np.zeros((1, 3)))
        handles = []
        for name, (colour, positions) in things.items():
            if len(positions):
                broken = _broken(positions, span)
                ax.plot(broken[:, 0], broken[:, 1], color=_hex(colour), linewidth=1.0, linestyle=(0, (2, 2)),
                        zorder=3)
                ax.plot(*positions[-1], marker="o", markersize=5, color=_hex(colour), zorder=5)
                handles.append(Line2D([], [], color=_hex(colour), linestyle=(0, (2, 2)), label=name))
        seen_colours: dict[tuple, int] = {}
        for trace in traces:
            points = trace.poses[:, :2]
            segments = np.stack([points[:-1], points[1:]], axis=1)
            if rewarded is not None:
                colours = [REWARDED if r > 0 else UNREWARDED for r in trace.rewards.tolist()]
            else:
                colours = [_hex(trace.colour)] * len(segments)
            kept = np.hypot(*(segments[:, 1] - segments[:, 0]).T) < JUMP * span  # a kick-off moves robots at once
            # robots of one colour (a side) told apart by their line
            same = seen_colours.get(tuple(trace.colour), 0)
            seen_colours[tuple(trace.colour)] = same + 1
            style = LINE_STYLES[same % len(LINE_STYLES)] if rewarded is None else "solid"
            ax.add_collection(LineCollection(segments[kept], colors=[c for c, k in zip(colours, kept) if k],
                                             linewidths=2.0, linestyles=style, zorder=4))
            x, y, yaw = trace.poses[0]
            ax.plot(x, y, marker="o", markersize=6, markerfacecolor="white", markeredgecolor=_hex(trace.colour),
                    zorder=6)
            x, y, yaw = trace.poses[-1]
            ax.annotate("", xy=(x + 0.04 * span * math.cos(yaw), y + 0.04 * span * math.sin(yaw)), xytext=(x, y),
                        arrowprops={"arrowstyle": "-|>", "color": _hex(trace.colour), "linewidth": 1.5}, zorder=7)
            if rewarded is None:
                handles.append(Line2D([], [], color=_hex(trace.colour), linewidth=2, linestyle=style, label=trace.name))
        if rewarded is not None:
            handles = [Line2D([], [], color=REWARDED, linewidth=2, label=rewarded),
                       Line2D([], [], color=UNREWARDED, linewidth=2, label="not")] + handles
        handles.append(Line2D([], [], marker="o", markerfacecolor="white", markeredgecolor="black", linestyle="none",
                              label="start"))
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=min(len(handles), 3),
                  fontsize=8, frameon=False)
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_xticks([])
        ax.set_yticks([])
        for spine in ax.spines.values():
            spine.set_visible(False)
        ax.set_title("\n".join(textwrap.wrap(title, 80)), fontsize=9)
        fig.tight_layout()
        path = Path(path)
        fig.savefig(path, format="png", metadata={"Software": None})
    finally:
        plt.close(fig)
    return path


def _broken(positions: np.ndarray, span: float) -> np.ndarray:
    """``positions`` with a NaN row between two that are a jump apart (a kick-off), so a line
    drawn through them breaks there."""
    jumps = np.flatnonzero(np.hypot(*np.diff(positions, axis=0).T) >= JUMP * span) + 1
    return np.insert(positions.astype(float), jumps, np.nan, axis=0)


def _span(layout: dict, poses: np.ndarray) -> float:
    """The size of the arena (its walls, pillars and cells; without any, of the poses)."""
    points = [(x, y) for x0, y0, x1, y1 in layout.get("segments") or () for x, y in ((x0, y0), (x1, y1))]
    points += [(x + dx, y + dy) for x, y, r in layout.get("circles") or () for dx, dy in ((-r, -r), (r, r))]
    points += [(x, y) for x, y, _ in layout.get("cells") or ()]
    xy = np.array(points, dtype=float) if points else poses[:, :2]
    return float(max(np.ptp(xy[:, 0]), np.ptp(xy[:, 1]), 1e-3))
