"""``--baseline REV`` for every benchmark: this tree and an older git revision, measured in one call.

Figures from another day or another machine hide regressions: the load of a shared
machine moves a timing by 10% and more. So a benchmark given ``--baseline REV`` unpacks
the tree of git revision REV into a temporary folder and runs that tree's own copy of
the benchmark and this tree's, as fresh processes, in turns (each going first every
other time), ``--turns`` times each, with the same arguments. It reads the figures both
print and shows, for each, the median and range of each version and the ratio of the
medians (this tree / REV).
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tarfile
import tempfile
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Figure:
    """One figure a benchmark prints: its name, the pattern whose first group is its value, and which way is better."""

    name: str
    pattern: str
    better: str  # "higher" or "lower"

    def read(self, output: str) -> float | None:
        found = re.search(self.pattern, output, re.M)
        return float(found.group(1)) if found else None


def add_options(parser: argparse.ArgumentParser, turns: int = 5) -> None:
    parser.add_argument("--baseline", default=None, metavar="REV",
                        help="also measure git revision REV of this repository, in turns with this tree, and print "
                             "both and their ratio")
    parser.add_argument("--turns", type=int, default=turns,
                        help=f"with --baseline: runs of each version (default {turns})")


def forwarded(argv: list[str] | None, drop: tuple[str, ...] = ("--baseline", "--turns")) -> list[str]:
    """The benchmark's own arguments, without the options that ask for the side-by-side run."""
    args = list(sys.argv[1:] if argv is None else argv)
    kept: list[str] = []
    skip = False
    for arg in args:
        if skip:
            skip = False
        elif arg in drop:
            skip = True
        elif not any(arg.startswith(option + "=") for option in drop):
            kept.append(arg)
    return kept


def unpack(revision: str, into: Path) -> Path:
    """The tree of a git revision in ``into``, importable as ics_lab (its plug-in folders linked in if it has them)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", revision], capture_output=True)
    if archive.returncode:
        raise SystemExit(f"--baseline {revision}: {archive.stderr.decode().strip()} (give a commit of this repository)")
    with tarfile.open(fileobj=BytesIO(archive.stdout)) as tar:
        tar.extractall(into, filter="data")
    for folder in ("tasks", "teachers", "models"):
        link = into / "ics_lab" / folder
        if (into / folder).is_dir() and not link.exists():
            link.symlink_to(into / folder)
    return into


def side_by_side(script: str, revision: str, turns: int, args: list[str], figures: tuple[Figure, ...]) -> int:
    """Run ``benchmarks/<script>`` of REV and of this tree in turns; print each figure's medians and ratio."""
    if turns < 1:
        raise SystemExit("--turns: give at least 1")
    runs: dict[str, list[str]] = {"old": [], "new": []}
    with tempfile.TemporaryDirectory() as tmp:
        old = unpack(revision, Path(tmp))
        if not (old / "benchmarks" / script).is_file():
            raise SystemExit(f"--baseline {revision}: that revision has no benchmarks/{script}; give a later one")
        order = (("old", old), ("new", ROOT))
        for turn in range(turns):
            for which, root in order if turn % 2 == 0 else order[::-1]:  # neither always goes first
                env = {**os.environ, "PYTHONPATH": str(root)}
                proc = subprocess.run([sys.executable, str(root / "benchmarks" / script), *args],
                                      capture_output=True, text=True, env=env, cwd=root)
                if proc.returncode:
                    label = revision if which == "old" else "this tree"
                    raise SystemExit(f"benchmarks/{script} of {label} failed:\n{proc.stdout}{proc.stderr}")
                runs[which].append(proc.stdout)
    print(f"benchmarks/{script} {' '.join(args)}".rstrip() + f": {turns} runs of each version in turns "
          f"(median [range])")
    width = max(len(figure.name) for figure in figures) + 2
    print(f"{'figure':<{width}}{revision:>24}{'this tree':>24}{'this tree / REV':>17}")
    shown = 0
    for figure in figures:
        old_values = [figure.read(out) for out in runs["old"]]
        new_values = [figure.read(out) for out in runs["new"]]
        if None in old_values or None in new_values:
            continue  # a figure one of the versions does not print
        shown += 1
        ratio = statistics.median(new_values) / statistics.median(old_values)
        print(f"{figure.name:<{width}}{_cell(old_values):>24}{_cell(new_values):>24}{ratio:>16.3f}  "
              f"({figure.better} is better)")
    if not shown:
        raise SystemExit(f"the two versions of benchmarks/{script} print no figure in common")
    return 0


def _cell(values: list[float]) -> str:
    return f"{statistics.median(values):.3g} [{min(values):.3g}, {max(values):.3g}]"
