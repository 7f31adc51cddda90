"""Finding tasks and teachers by name: in the plug-in folders and in installed packages.

Two places are searched, once per process:

- the plug-in folders ``tasks/`` and ``teachers/`` (shipped as ``ics_lab.tasks`` and
  ``ics_lab.teachers``): each ``*.py`` file there is imported, and every ``Task`` or
  ``Teacher`` subclass it defines with a ``name`` becomes available under that name (a
  concrete subclass defined there without one is an error naming the file and the class;
  helper base classes are abstract, or their class name starts with ``_``);
- the entry-point groups ``ics_lab.tasks`` and ``ics_lab.teachers`` of installed
  packages, so that a task or teacher can live in a package of its own. An entry point
  names a module (every subclass with a ``name`` defined in it counts, as for a folder
  file) or one class; in ``pyproject.toml``::

      [project.entry-points."ics_lab.tasks"]
      maze = "my_lab.maze"                    # a module: all its tasks
      [project.entry-points."ics_lab.teachers"]
      joystick = "my_lab.pads:JoystickTeacher"  # one class

A plug-in is known by its class's ``name``, not by the entry point's. A folder file or
an entry point that fails to load is an error naming it; so are two plug-ins with one name.

Looking one plug-in up by name (``load_task``, ``load_teacher``, a teacher spec) is lazy: the
folders' files are read as source, not imported, to learn which file defines which name (a
class statement with ``name = "..."`` in its body), and only the file of the plug-in asked
for is imported. So a Woods2 run imports no MuJoCo. A name not found that way (an entry
point's, or one that is not a plain string in its class) is looked up by the full search
above, which also gives its errors; ``tasks()`` and ``teachers()`` are the full search.

Teachers are given as specs: ``name``, ``name:value`` (the first parameter) or
``name:key=value:key=value`` (``noisy:0.2``, ``noisy:rate=0.2:base=oracle``); a wrapper
and what it wraps joined by ``/`` (``noisy:0.1/sparse:share=0.3/wall_follower``).
"""

from __future__ import annotations

import ast
import importlib
import importlib.metadata
import importlib.util
import inspect
import pkgutil
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from ics_lab.errors import ConfigError, FileFormatError, IcsLabError, UnknownNameError, did_you_mean
from ics_lab.options import convert, split_pair
from ics_lab.task import Task
from ics_lab.teacher import Teacher


def _is_plugin(obj: Any, base: type) -> bool:
    return (inspect.isclass(obj) and issubclass(obj, base) and obj is not base
            and not inspect.isabstract(obj) and bool(getattr(obj, "name", None)))


def _defined_in(module: ModuleType, base: type, where: str) -> list[type]:
    """The plug-in classes a module defines itself (not those it imports, such as ``Task``).

    A concrete ``base`` subclass defined there without a ``name`` could never be found, so
    it is an error naming ``where`` (the file) and the class, unless it is a helper: abstract,
    or private (its class name starts with ``_``, as ``_Wrapper`` in teachers/noisy.py).
    """
    found = []
    for _, obj in inspect.getmembers(module, inspect.isclass):
        if obj.__module__ != module.__name__ or not issubclass(obj, base) or obj is base:
            continue
        if _is_plugin(obj, base):
            found.append(obj)
            continue
        if inspect.isabstract(obj) or obj.__name__.startswith("_"):
            continue
        name = getattr(obj, "name", None)
        what = "has no name" if name is None else f"has name {name!r}, not a non-empty string"
        raise FileFormatError(
            f"{where}: class {obj.__qualname__} (a {base.__name__} subclass) {what}, so it could never be "
            f"chosen; give it a class attribute name = \"{_suggested_name(obj.__name__)}\" (or, for a helper "
            "base class, make it abstract or start its class name with _)")
    return found


def _suggested_name(class_name: str) -> str:
    """A plug-in name for a class name, for error messages: ``MazeRunner`` -> ``maze_runner``."""
    out = []
    for i, ch in enumerate(class_name):
        if ch.isupper() and i and not class_name[i - 1].isupper():
            out.append("_")
        out.append(ch.lower())
    return "".join(out)


def _entry_point_text(ep: importlib.metadata.EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    where = f"distribution {dist.name} {dist.version}" if dist is not None else "an unknown distribution"
    return f"entry point {ep.name!r} = {ep.value!r} (group {ep.group}) of {where}"


def _from_entry_point(ep: importlib.metadata.EntryPoint, base: type) -> list[type]:
    """The plug-in classes an entry point names: a module's, or the one class."""
    what = _entry_point_text(ep)
    kind = base.__name__
    try:
        obj = ep.load()
    except Exception as exc:  # an installed package that is broken must say which one it is
        raise IcsLabError(
            f"{what} failed to load ({exc.__class__.__name__}: {exc}); fix or reinstall that package, "
            "or uninstall it"
        ) from exc
    if inspect.ismodule(obj):
        classes = _defined_in(obj, base, f"{what}, module {obj.__name__} ({getattr(obj, '__file__', None)})")
        if not classes:
            raise IcsLabError(f"{what} names module {obj.__name__}, which defines no {kind} subclass with a "
                              f"name; point the entry point at a module or class that defines one")
        return classes
    if inspect.isclass(obj) and issubclass(obj, base) and inspect.isabstract(obj):
        abstract = ", ".join(sorted(obj.__abstractmethods__))
        raise IcsLabError(f"{what} names {obj.__qualname__}, which is abstract (it lacks {abstract}); "
                          "implement those methods")
    if not _is_plugin(obj, base):
        raise IcsLabError(f"{what} names {obj!r}, which is not a {kind} subclass with a name; "
                          f"point it at a module or an ics_lab {kind} subclass that sets name")
    return [obj]


def _folder_files(package: str) -> list[pkgutil.ModuleInfo]:
    """The plug-in files of a folder package, by name (``_*.py`` are its helpers)."""
    pkg = importlib.import_module(package)
    return [info for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name)
            if not info.name.startswith("_")]


def _import_folder_file(package: str, module: str) -> ModuleType:
    try:
        return importlib.import_module(f"{package}.{module}")
    except IcsLabError:
        raise
    except Exception as exc:  # a broken plug-in file must say which file it is
        raise IcsLabError(
            f"{package.split('.')[-1]}/{module}.py failed to import ({exc.__class__.__name__}: {exc}); "
            "fix or remove that file"
        ) from exc


def _declared_names(source: str) -> dict[str, str]:
    """plug-in name -> class name, for the classes of a file's source whose body sets
    ``name = "..."`` to a plain string (read, not run)."""
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return {}  # importing the file says what is wrong with it
    out = {}
    for node in tree.body:
        if not isinstance(node, ast.ClassDef):
            continue
        for statement in node.body:
            target = statement.targets[0] if isinstance(statement, ast.Assign) and len(statement.targets) == 1 \
                else getattr(statement, "target", None) if isinstance(statement, ast.AnnAssign) else None
            value = getattr(statement, "value", None)
            if isinstance(target, ast.Name) and target.id == "name" and isinstance(value, ast.Constant) \
                    and isinstance(value.value, str) and value.value:
                out.setdefault(value.value, node.name)
    return out


@cache
def _folder_index(package: str) -> dict[str, tuple[str, str]]:
    """plug-in name -> (file's module name, class name) in a folder, from the files' source."""
    index: dict[str, tuple[str, str]] = {}
    for info in _folder_files(package):
        path = Path(getattr(info.module_finder, "path", "")) / f"{info.name}.py"
        try:
            source = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            continue  # not a plain file (a zip, a package): the full search finds it
        for name, class_name in _declared_names(source).items():
            index.setdefault(name, (info.name, class_name))
    return index


def _find(package: str, base: type, name: str) -> type | None:
    """The plug-in ``name`` of one kind, importing only its file where the folder's source
    names it; else from the full search (None: there is no such plug-in)."""
    where = _folder_index(package).get(name)
    if where is not None:
        module = _import_folder_file(package, where[0])
        cls = getattr(module, where[1], None)
        if _is_plugin(cls, base) and cls.name == name and cls.__module__ == module.__name__:
            return cls
    return _classes(package, base).get(name)


def plugin_sources() -> list[Path]:
    """The source files of the entry points' plug-ins (the folders' are the package's own),
    found without running them: what a run's code fingerprint covers besides the package."""
    out = []
    for group in ("ics_lab.tasks", "ics_lab.teachers"):
        for ep in importlib.metadata.entry_points(group=group):
            try:
                spec = importlib.util.find_spec(ep.value.split(":")[0].strip())
            except (ImportError, ValueError):
                continue  # a broken entry point: looking it up by name says so
            if spec is not None and spec.origin and Path(spec.origin).is_file():
                out.append(Path(spec.origin).resolve())
    return sorted(set(out))


@cache
def _classes(package: str, base: type) -> dict[str, type]:
    """Every plug-in of one kind: the folder ``package``'s, then those of the entry-point
    group of the same name (``ics_lab.tasks``, ``ics_lab.teachers``)."""
    folder = package.split(".")[-1]
    found: dict[str, type] = {}
    origin: dict[str, str] = {}  # name -> where it came from, for the error on two of one name

    def add(cls: type, where: str) -> None:
        if cls.name in found and found[cls.name] is not cls:
            fix = "rename one" if "entry point" not in origin[cls.name] + where else \
                "rename one, or uninstall the package of one"
            raise IcsLabError(f"two {base.__name__.lower()}s are named {cls.name!r}, one from "
                              f"{origin[cls.name]} and one from {where}: {fix}")
        found.setdefault(cls.name, cls)
        origin.setdefault(cls.name, where)

    for info in _folder_files(package):
        module = _import_folder_file(package, info.name)
        for cls in _defined_in(module, base, f"{folder}/{info.name}.py"):
            add(cls, f"{folder}/{info.name}.py")
    entry_points = importlib.metadata.entry_points(group=package)
    for ep in sorted(entry_points, key=lambda e: (e.name, e.value)):
        for cls in _from_entry_point(ep, base):
            add(cls, _entry_point_text(ep))
    return found


def tasks() -> dict[str, type[Task]]:
    return _classes("ics_lab.tasks", Task)


def teachers() -> dict[str, type[Teacher]]:
    return _classes("ics_lab.teachers", Teacher)


def load_task(name: str) -> type[Task]:
    """The task named ``name``, importing no other plug-in where it can."""
    cls = _find("ics_lab.tasks", Task, name)
    if cls is None:
        raise UnknownNameError(f"unknown task {name!r}: {did_you_mean(name, list(tasks()))} (ics-lab tasks lists them)")
    return cls


def load_teacher(name: str) -> type[Teacher]:
    """The teacher named ``name``, importing no other plug-in where it can."""
    cls = _find("ics_lab.teachers", Teacher, name)
    if cls is None:
        raise UnknownNameError(
            f"unknown teacher {name!r}: {did_you_mean(name, list(teachers()))} (ics-lab teachers lists them)")
    return cls


@dataclass(frozen=True)
class TeacherSpec:
    """A parsed teacher spec: its name and parameters, and the text it came from."""

    text: str
    name: str
    params: dict[str, Any]

    def build(self, task: Task, rng: np.random.Generator, robot: int = 0) -> Teacher:
        cls = load_teacher(self.name)
        teacher = cls(task, rng, robot=robot, **self.params)
        teacher.spec = self.text
        return teacher


def teacher_parts(text: str) -> list[str]:
    """The robots' parts of a teachers text, split at + and at commas (``a,b`` = ``a+b``)."""
    return [part.strip() for part in str(text).replace(",", "+").split("+")]


def parse_teachers(text: str, robots: list[str], option: str = "--teacher") -> list[TeacherSpec]:
    """One teacher spec per robot, from a run's ``--teacher`` text.

    ``wall_follower`` teaches every robot; ``wall_follower+none`` (or with commas) gives
    the robots their teachers in order; ``robot1=none+robot0=oracle`` names them (robots
    not named get ``none``). Errors name the ``option``, the text and the robots.
    """
    text = text.strip()
    parts = teacher_parts(text)
    if not all(parts):
        raise ConfigError(f"{option} {text!r} has an empty part: give one teacher spec per robot, "
                          f"joined by + (robots: {', '.join(robots)})")
    named = {}
    for part in parts:
        head = part.split(":", 1)[0]
        if "=" in head:
            robot, spec = split_pair(part, option, "robot1=none+robot0=oracle")
            if robot not in robots:
                raise UnknownNameError(f"{option} {text!r}: no robot named {robot!r}; "
                                       f"this task's robots are {', '.join(robots)}")
            if robot in named:
                raise ConfigError(f"{option} {text!r} names {robot} twice: give each robot one teacher")
            named[robot] = spec.strip()
    if named:
        if len(named) != len(parts):
            raise ConfigError(f"{option} {text!r} names the robots of some parts only: name the robot of every "
                              "part (robot1=none+robot0=oracle; robots not named get none), or give the teachers "
                              "in the robots' order")
        return [parse_teacher(named.get(robot, "none")) for robot in robots]
    if len(parts) == 1:
        return [parse_teacher(parts[0])] * len(robots)
    if len(parts) != len(robots):
        raise ConfigError(f"{option} {text!r} gives {len(parts)} teachers for {len(robots)} "
                          f"robot{'s' if len(robots) != 1 else ''} "
                          f"({', '.join(robots)}): give one, or one per robot")
    return [parse_teacher(part) for part in parts]


def parse_teacher(text: str) -> TeacherSpec:
    """``noisy:0.2`` -> TeacherSpec('noisy', {'rate': 0.2}); errors name the spec and the fix.

    A wrapper and the teacher it wraps may be joined by ``/``, outermost first:
    ``noisy:0.1/sparse:share=0.3/wall_follower`` is ``noisy`` with ``base`` set to the rest
    (wrappers compose so, to any depth)."""
    text = text.strip()
    head, slash, rest = text.partition("/")
    first = head.split(":", 1)[0].strip()
    if slash and "base=" not in head and load_teacher(first).wraps:  # after base=, a / is the base's own
        spec = parse_teacher(head)
        if not rest.strip():
            raise ConfigError(f"teacher {text!r} ends with /: name the teacher {head!r} wraps, "
                              "e.g. noisy:0.1/wall_follower")
        return TeacherSpec(text, spec.name, {**spec.params, "base": rest.strip()})
    if slash and ":" not in head:  # a teacher's bare name, then / and more: it must be a wrapper
        load_teacher(first)  # an unknown name says so
        wrappers = ", ".join(name for name, cls in teachers().items() if cls.wraps)
        raise ConfigError(f"teacher {text!r}: {first} wraps no teacher, so nothing may follow it after /; "
                          f"the wrappers are {wrappers} (e.g. noisy:0.1/{first})")
    name, *parts = text.split(":")
    cls = load_teacher(name)
    names = list(cls.params)
    params: dict[str, Any] = {}
    if cls.wraps:  # a wrapper's base= takes the rest of the text, colons and all: base=sparse:3
        at = next((i for i, part in enumerate(parts) if part.strip().startswith("base=")), None)
        if at is not None:
            params["base"] = ":".join(parts[at:]).strip()[len("base="):].strip()
            parts = parts[:at]
    for position, part in enumerate(parts):
        if "=" in part:
            key, value = split_pair(part, f"teacher {text!r}:", "noisy:rate=0.2")
        elif position < len(names):
            key, value = names[position], part
        else:
            raise ConfigError(
                f"teacher {text!r}: too many parameters; {name} takes {', '.join(names) or 'none'}"
            )
        if key not in cls.params:
            raise ConfigError(
                f"teacher {text!r}: {name} has no parameter {key!r}; it takes {', '.join(names) or 'none'}"
            )
        params[key] = convert(value, cls.params[key], f"teacher {text!r}: {key}")
    return TeacherSpec(text, name, params)
