"""The house: each room imports only the rooms below it, so the imports point one way.

``ALLOWED`` is the table of what each room may import (the same as each package's
``__init__`` says); every ``import`` of the package and of the plug-in folders, at the top
of a module, inside a function or for type hints alone, is checked against it, and the
table itself has no circle.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GROUND = {"errors", "files", "options", "provenance", "assets", "__version__"}
ALLOWED = {
    "errors": set(), "files": {"errors"}, "options": {"errors"}, "provenance": {"__version__"},
    "assets": {"errors", "models"},
    "task": {"errors", "options"}, "teacher": {"errors", "options", "task"},
    "plugins": {"errors", "options", "task", "teacher"},
    "checks": {"errors", "plugins", "task", "teacher"},
    "xcs": {"errors", "files"},
    "ics": {"errors", "teacher", "xcs"},
    "mining": {"errors", "files", "xcs", "analysis"},
    "sensing": {"errors"},
    "sim": {"errors", "assets"},
    "display": {"errors", "task", "xcs"},
    "store": GROUND | {"xcs", "ics", "mining", "plugins"},
    "analysis": GROUND,
    "runs": GROUND | {"task", "teacher", "plugins", "xcs", "ics", "mining", "display", "store"},
    # populations: teacher for the View that the controllers of its greedy episodes are shown
    "populations": GROUND | {"task", "teacher", "plugins", "xcs", "ics", "mining", "runs", "store", "analysis"},
    "sweeps": GROUND | {"plugins", "runs", "analysis", "store", "display"},
    "tasks": GROUND | {"task", "sim", "sensing"},
    "teachers": GROUND | {"teacher", "task", "plugins", "sim", "sensing", "store", "tasks"},
    "models": set(),
}
ALLOWED["cli"] = set(ALLOWED) - {"cli"}
ALLOWED["__main__"] = {"cli"}
ALLOWED["__version__"] = set()  # ics_lab/__init__.py


def _room(module: str) -> str | None:
    """The room of a module of the package: its first part below ics_lab (a package or a file)."""
    parts = module.split(".")
    if parts[0] != "ics_lab":
        return None
    return parts[1] if len(parts) > 1 else "__version__"


def _modules() -> dict[str, Path]:
    out = {}
    for folder, package in (("ics_lab", "ics_lab"), ("tasks", "ics_lab.tasks"), ("teachers", "ics_lab.teachers")):
        for path in (ROOT / folder).rglob("*.py"):
            parts = [p for p in path.relative_to(ROOT / folder).with_suffix("").parts if p != "__init__"]
            out[".".join([package, *parts])] = path
    return out


def _imports(path: Path) -> list[tuple[str, int]]:
    """The ics_lab modules a file imports, with their lines (``from ics_lab import x``: ics_lab.x)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and not node.level:
            if node.module == "ics_lab":
                found += [(f"ics_lab.{alias.name}", node.lineno) for alias in node.names]
            else:
                found.append((node.module, node.lineno))
        elif isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
    return [(name, line) for name, line in found if name.split(".")[0] == "ics_lab"]


def test_every_import_goes_to_a_room_below():
    wrong = []
    for module, path in sorted(_modules().items()):
        here = _room(module)
        assert here in ALLOWED, f"{path.relative_to(ROOT)}: room {here!r} is not in the table; add it"
        for name, line in _imports(path):
            there = _room(name)
            if there != here and there not in ALLOWED[here]:
                wrong.append(f"{path.relative_to(ROOT)}:{line} ({here}) imports {name} ({there})")
    assert not wrong, "imports that the table does not allow:\n" + "\n".join(wrong)


def test_the_table_has_no_circle():
    done, path = set(), []

    def visit(room: str) -> None:
        assert room not in path, f"a circle: {' -> '.join([*path[path.index(room):], room])}"
        if room in done:
            return
        path.append(room)
        for below in sorted(ALLOWED.get(room, ())):
            visit(below)
        path.pop()
        done.add(room)

    for room in sorted(ALLOWED):
        visit(room)


def test_each_package_says_what_it_is_and_what_it_may_import():
    for init in sorted((ROOT / "ics_lab").glob("*/__init__.py")):
        text = ast.get_docstring(ast.parse(init.read_text())) or ""
        assert text, f"{init.relative_to(ROOT)} has no docstring"
        assert "May import:" in text or "numpy only" in text or "imports nothing" in text.lower(), (
            f"{init.relative_to(ROOT)} does not say what it may import")
