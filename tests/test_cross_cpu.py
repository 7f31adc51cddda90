"""The golden runs on other CPUs, simulated on this one.

numpy chooses its vector loops by the instructions a CPU has (on x86-64: the groups X86_V3,
X86_V4, AVX512_ICL, AVX512_SPR above its baseline), and a loop of another group may round the
last place otherwise (its power, exp and log do). ``NPY_DISABLE_CPU_FEATURES`` makes numpy take
the loops of a CPU without some groups, so one machine can play the CPUs below it: this test
runs every golden run (tests/test_golden.py) again in a child process at each level, from
this CPU's own down to numpy's baseline, and checks

- at every level, that the runs and evaluations agree with the data, as test_golden.py
  compares them (the data was taken on another CPU than this one, maybe);
- that every level of numpy's alone gives the very bits of this CPU's own level: whatever
  vector loops numpy takes, the learner and the tasks give the same runs, bit for bit.

A last level plays a CPU without X86_V3 whole: the C library's maths functions also take
their code without FMA and AVX2 there (glibc's ``glibc.cpu.hwcaps``), and so does OpenCV
(``OPENCV_CPU_DISABLE``). glibc's ``pow``, which the learner calls, and its ``sin``, ``cos``...,
which MuJoCo calls, round some hard cases otherwise without FMA, so at that level the runs are
checked against the data only (within its tolerance), not bit for bit.

A compiled kernel added to the learner is covered as long as it is built without fast-math:
it runs in the same child processes. ``python tests/test_cross_cpu.py`` is the child.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

HERE = Path(__file__).parent
# What a CPU without X86_V3 lacks besides numpy's loops: glibc's and OpenCV's names for it.
GLIBC_WITHOUT_V3 = "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F"
OPENCV_WITHOUT_V3 = "AVX512-SKX,AVX512-CLX,AVX512F,AVX2,FMA3,FP16,AVX"


def levels(dispatched: list[str], has: dict[str, bool]) -> list[tuple[str, dict[str, str]]]:
    """The CPU levels this machine can play, from its own down to numpy's baseline: for each
    of numpy's ``dispatched`` groups that the CPU ``has``, from the highest down, a level
    without it and every group above it. Each is (name, environment variables)."""
    out = [("this CPU", {})]
    for k in range(len(dispatched) - 1, -1, -1):
        if not has.get(dispatched[k]):
            continue
        off = " ".join(dispatched[k:])
        out.append((f"numpy without {off}", {"NPY_DISABLE_CPU_FEATURES": off}))
        if k == 0:  # nothing above numpy's baseline left: then a CPU without X86_V3 (or its kind) whole
            out.append((f"numpy without {off}, C library and OpenCV without FMA and AVX2",
                        {"NPY_DISABLE_CPU_FEATURES": off, "GLIBC_TUNABLES": GLIBC_WITHOUT_V3,
                         "OPENCV_CPU_DISABLE": OPENCV_WITHOUT_V3}))
    return out


def _this_machine() -> list[tuple[str, dict[str, str]]]:
    from numpy._core import _multiarray_umath as umath

    return levels(list(umath.__cpu_dispatch__), dict(umath.__cpu_features__))


def check_this_level() -> dict[str, str]:
    """In the child: every golden run and evaluation checked against the data; the runs' bits."""
    sys.path.insert(0, str(HERE))
    import test_golden as golden

    out = {name: golden.bits(golden.check_run(name)) for name in golden.RUNS}
    with tempfile.TemporaryDirectory() as tmp:
        golden.test_evaluations_and_sampled_states_are_the_old_ones(Path(tmp))
    return out


def test_the_levels_go_from_this_cpu_down_to_the_baseline():
    dispatched = ["X86_V3", "X86_V4", "AVX512_ICL", "AVX512_SPR"]
    every = levels(dispatched, {"X86_V3": True, "X86_V4": True, "AVX512_ICL": True, "AVX512_SPR": False})
    assert [env.get("NPY_DISABLE_CPU_FEATURES") for _, env in every] == [
        None, "AVX512_ICL AVX512_SPR", "X86_V4 AVX512_ICL AVX512_SPR", "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
        "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"]
    assert "GLIBC_TUNABLES" in every[-1][1] and not any("GLIBC_TUNABLES" in env for _, env in every[:-1])
    assert [env.get("NPY_DISABLE_CPU_FEATURES") for _, env in levels(dispatched, {"X86_V3": True})] == [
        None, "X86_V3 X86_V4 AVX512_ICL AVX512_SPR", "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"]
    assert levels(dispatched, {}) == [("this CPU", {})]  # a baseline CPU plays itself only


@pytest.mark.slow  # every golden run again at each CPU level, in child processes
@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="the levels are x86-64's")
def test_the_golden_runs_hold_at_every_cpu_level():
    plays = _this_machine()
    assert len(plays) >= 3, f"this CPU has none of numpy's dispatched groups: {plays}"
    children = {}
    for name, env in plays:  # all at once: the machine's cores share them
        environment = {k: v for k, v in os.environ.items()
                       if k not in ("NPY_DISABLE_CPU_FEATURES", "GLIBC_TUNABLES", "OPENCV_CPU_DISABLE")}
        children[name] = subprocess.Popen([sys.executable, str(Path(__file__))], env=environment | env,
                                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=HERE.parent)
    found = {}
    for name, child in children.items():
        out, err = child.communicate(timeout=600)
        assert child.returncode == 0, f"at the level '{name}' the golden runs fail:\n{err[-3000:]}"
        found[name] = json.loads(out.splitlines()[-1])
    own = found["this CPU"]
    for name, (_, env) in zip(found, plays):
        if "GLIBC_TUNABLES" in env:  # the C library's own maths differs there: the data's tolerance only
            continue
        assert found[name] == own, (f"at the level '{name}' these runs differ from this CPU's in their last "
                                    f"bits: {[run for run in own if found[name][run] != own[run]]}")


if __name__ == "__main__":
    print(json.dumps(check_this_level()))
