"""The documentation's promises: the XCS example of docs/xcs.md runs as printed, and CI calls the
README's test command."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


XCS_PAGE = ROOT / "docs" / "xcs.md"


def _example() -> str:
    text = XCS_PAGE.read_text()
    marker = text.index("<!-- example: xcs -->")
    block = re.search(r"```python\n(.*?)```", text[marker:], re.S)
    assert block, "docs/xcs.md lost its XCS example"
    return block.group(1)


def test_the_xcs_example_of_the_docs_runs_as_printed(tmp_path):
    proc = subprocess.run([sys.executable, "-c", _example()], cwd=tmp_path, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr
    accuracy = float(re.search(r"greedy accuracy over the last 1000 tests: ([0-9.]+)", proc.stdout).group(1))
    assert accuracy > 0.95  # the 6-multiplexer is solved
    assert "macroclassifiers" in proc.stdout and (tmp_path / "mux.npz").is_file()
    # as printed: the page's own words on what it prints
    claimed = re.search(r"It prints an accuracy of ([0-9.]+)", XCS_PAGE.read_text()).group(1)
    assert re.search(r"greedy accuracy over the last 1000 tests: ([0-9.]+)", proc.stdout).group(1) == claimed
    # the rules printed are the saved population's, and they are the multiplexer's: a rule that
    # predicts the full payoff without error advocates the right action on every input it
    # matches, one that predicts 0 the wrong one (checked here on all 64 inputs)
    from ics_lab.xcs import XCS

    printed = proc.stdout[proc.stdout.index("population:"):]
    assert printed.rstrip("\n") == XCS.load(tmp_path / "mux.npz").population.format(limit=8).rstrip("\n")
    rows = re.findall(r"^\s*\d+ ([01#]{6})\s+(\d)\s+([0-9.]+)\s+([0-9.]+)\s", printed, re.M)
    assert len(rows) == 8
    for condition, action, prediction, error in rows:
        matched = [bits for bits in np.ndindex(*(2,) * 6) if all(c == "#" or int(c) == b for c, b in zip(condition, bits))]
        right = {int(bits[2 + 2 * bits[0] + bits[1]]) == int(action) for bits in matched}
        assert float(error) == 0.0 and right == {float(prediction) == 1000.0}, (condition, action, prediction)


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    assert "./scripts/test" in readme and "./scripts/test" in ci
    commands = [line.strip() for line in ci.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    assert "./scripts/test --ci" in commands  # run as a command, not only named in a comment
    block = re.search(r"```sh\n(.*?)```", readme, re.S).group(1)  # the README's first commands
    line = next(line for line in block.splitlines() if line.split("#")[0].strip() == "./scripts/test")
    assert "--ci" in line.split("#", 1)[1]  # the README says what CI adds
    assert "./scripts/main" in readme
