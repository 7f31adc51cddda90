"""A sweep's grid: the options a sweep may vary (``--grid NAME=V1,V2``), their values typed
and checked, and the option columns every run's rows carry in a comparison's table.

A grid dimension is a teaching option (``teaching.budget``, ...), ``covering``, an XCS
parameter (``xcs.NAME``) or a task option (``task.NAME``).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from ics_lab.errors import ConfigError, IcsLabError, UnknownNameError, did_you_mean
from ics_lab.runs.run import TEACHING_OPTIONS, RunSpec, task_options, teaching_value, xcs_overrides
from ics_lab.options import split_pair

GRID_HELP = ", ".join(TEACHING_OPTIONS) + ", xcs.NAME (an XCS parameter), task.NAME (a task option)"
COLUMNS = ("teaching.budget", "teaching.steps", "teaching.trigger", "teaching.condition", "covering")  # always


def _convert(task: str, name: str, text: str) -> Any:
    """One grid value of dimension ``name``, typed and checked."""
    if name in TEACHING_OPTIONS:
        return teaching_value(name, text, f"--grid {name}")
    try:
        if name.startswith("xcs."):
            key = name[4:]
            return xcs_overrides([f"{key}={text}"])[key]
        if name.startswith("task."):
            key = name[5:]
            return task_options(task, [f"{key}={text}"])[key]
    except IcsLabError as exc:
        raise type(exc)(f"--grid {name}={text}: {exc}") from None
    raise UnknownNameError(f"--grid {name}=...: unknown option {name!r}; "
                           f"{did_you_mean(name, list(TEACHING_OPTIONS) + ['xcs.', 'task.'])}; grid options are "
                           f"{GRID_HELP}")


def parse_grid(task: str, pairs: list[str]) -> dict[str, list]:
    """``["xcs.N=400,800", "task.arena=square,lshape"]`` -> {"xcs.N": [400, 800], ...}, typed and checked."""
    grid: dict[str, list] = {}
    for pair in pairs:
        name, values = split_pair(pair, "--grid", "xcs.N=400,800", form="NAME=V1,V2,...")
        texts = [v.strip() for v in values.split(",") if v.strip()]
        if not texts:
            raise ConfigError(f"--grid {pair!r} has no values: give NAME=V1,V2,...")
        if name in grid:
            raise ConfigError(f"--grid {name} is given twice: list all its values once (NAME=V1,V2,...)")
        converted = [_convert(task, name, t) for t in texts]
        if len(set(map(repr, converted))) < len(converted):
            raise ConfigError(f"--grid {pair!r} repeats a value")
        grid[name] = converted
    return grid


def value_text(name: str, value: Any) -> str:
    """A grid value as a setting's label writes it: as given on the command line where the
    typed value reads otherwise (``init.rules=none``: from scratch)."""
    if name == "init.rules" and value is None:
        return "none"
    return str(value)


def apply_option(spec: RunSpec, name: str, value: Any) -> RunSpec:
    """``spec`` with grid dimension ``name`` set to ``value``."""
    if name in TEACHING_OPTIONS:
        return replace(spec, **{TEACHING_OPTIONS[name].name: value})
    if name.startswith("xcs."):
        return replace(spec, xcs={**spec.xcs, name[4:]: value})
    return replace(spec, task_options={**spec.task_options, name[5:]: value})


def option_values(spec: RunSpec, grid_names: list[str]) -> dict[str, Any]:
    """The option columns of a run: the teaching options, and every XCS parameter or
    task option that the sweep sets (on the command line or in its grid)."""
    values: dict[str, Any] = {name: getattr(spec, TEACHING_OPTIONS[name].name) for name in COLUMNS}
    for name in grid_names:
        if name in TEACHING_OPTIONS:
            values[name] = getattr(spec, TEACHING_OPTIONS[name].name)
    for name in ("init.rules", "init.parameters"):  # initial rules, where a run has them
        if spec.init_rules is not None:
            values[name] = getattr(spec, TEACHING_OPTIONS[name].name)
    for key in sorted(spec.xcs):
        values[f"xcs.{key}"] = spec.xcs[key]
    for key in sorted(spec.task_options):
        values[f"task.{key}"] = spec.task_options[key]
    return values

