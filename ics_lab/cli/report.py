"""Text made from data for the terminal: tables of figures, and the greedy evaluations a
command prints."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ics_lab.runs.run import RunSpec


def table(rows: list[list[str]], headers: list[str]) -> str:
    """A text table: the first column to the left, the figures to the right (tabulate)."""
    from tabulate import tabulate

    return tabulate(rows, headers, tablefmt="plain", disable_numparse=True,
                    colalign=("left",) + ("right",) * (len(headers) - 1))


def print_evaluation(spec: RunSpec, policies: list[str], episodes: int, seed: int, title: str = "") -> None:
    from ics_lab.populations.evaluate import evaluate

    results = {policy: evaluate(spec, policy, episodes=episodes, seed=seed) for policy in policies}
    several = len(next(iter(results.values()))) > 1
    rows = {f"{policy} {robot}" if several else policy: figures
            for policy, per_robot in results.items() for robot, figures in per_robot.items()}
    names = list(next(iter(rows.values())))
    if title:
        print(f"{title} ({episodes} episodes each)")
    print(table([[label] + [f"{figures[k]:.3f}" for k in names] for label, figures in rows.items()],
                 ["policy", *names]))
