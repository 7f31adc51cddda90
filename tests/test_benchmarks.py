"""The learner's profile (benchmarks/learner_profile.py) accounts for the learner's time: every
step encodes once, each phase is timed once and exclusively, so the phases add up to the
learner's time, and the instrumented run takes the same steps as the plain one."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_learner_profile_accounts_for_the_learners_time():
    out = subprocess.run([sys.executable, "learner_profile.py", "--pairs", "20"], cwd=ROOT / "benchmarks",
                         capture_output=True, text=True, timeout=120, check=True).stdout
    rows = {m[1].strip(): (float(m[2]), float(m[4]), float(m[5])) for m in
            re.finditer(r"^([a-zA-Z ,]+?)\s+([0-9.]+)\s+([0-9.]+)\s+([0-9.]+)\s+([0-9.]+)%$", out, re.M)}
    assert {"encode", "match", "update", "GA", "deletion", "other"} <= set(rows), out
    assert rows["encode"][0] == 1.0, out  # one encoding per step, explore or exploit
    assert rows["update"][0] > 0 and rows["GA"][0] > 0, out  # explore steps learn
    assert abs(sum(share for *_, share in rows.values()) - 100.0) < 1.0, out
    total = float(re.search(r"^learner ([0-9.]+) us per step", out, re.M).group(1))
    phases = float(re.search(r"the phases sum to ([0-9.]+)\)", out).group(1))
    assert 0.8 * total <= phases <= total, out  # the phases hold the learner's time, the timers' own cost aside
    assert re.search(r"^uninstrumented [0-9.]+ us per step", out, re.M), out


def test_the_learner_profile_tables_the_cost_against_the_population_size():
    out = subprocess.run([sys.executable, "learner_profile.py", "--pairs", "10", "--N", "40,80"], cwd=ROOT / "benchmarks",
                         capture_output=True, text=True, timeout=120, check=True).stdout
    rows = re.findall(r"^\s+(\d+)\s+(\d+)\s+([0-9.]+)\s+([0-9.]+)%\s+([0-9.]+)%\s+([0-9.]+)%\s+([0-9.]+)%$", out, re.M)
    assert [int(r[0]) for r in rows] == [40, 80], out
    assert all(0 < int(macro) <= n for n, macro, *_ in ((int(r[0]), r[1]) for r in rows)), out  # at most N rules
    assert all(float(r[2]) > 0 and sum(map(float, r[3:])) <= 100.0 for r in rows), out
