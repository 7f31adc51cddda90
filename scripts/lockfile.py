"""requirements-lock.txt, for scripts/setup and scripts/lock (standard library only).

    python scripts/lockfile.py check LOCK           the running environment against the lock
    python scripts/lockfile.py write LOCK FREEZE    a lock from ``pip freeze`` output
    python scripts/lockfile.py diff OLD NEW         what changed between two locks
    python scripts/lockfile.py without LOCK NAME..  the lock less some packages (to stdout)
"""

from __future__ import annotations

import datetime
import platform
import re
import subprocess
import sys
from pathlib import Path

PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;#]+)\s*$")
HEADER = """\
# The versions the whole test suite (./scripts/test) last passed with. scripts/setup installs
# them, as pip constraints: pip install --constraint requirements-lock.txt -e '.[dev]'.
# Made by scripts/lock, which runs the suite first; refresh it with that command, not by hand.
"""


def normal(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def pins(text: str) -> dict[str, tuple[str, str]]:
    """normalised name -> (name as written, version), for every ``name==version`` line."""
    out = {}
    for line in text.splitlines():
        match = PIN.match(line.strip())
        if match:
            out[normal(match[1])] = (match[1], match[2])
    return out


def freeze() -> str:
    return subprocess.run([sys.executable, "-m", "pip", "freeze", "--exclude-editable"], check=True,
                          capture_output=True, text=True).stdout


def pip_version() -> str:
    out = subprocess.run([sys.executable, "-m", "pip", "--version"], check=True, capture_output=True, text=True).stdout
    return out.split()[1]


def changes(old: dict, new: dict) -> list[str]:
    lines = []
    for key in sorted(old.keys() | new.keys()):
        if key not in new:
            lines.append(f"  removed  {old[key][0]} {old[key][1]}")
        elif key not in old:
            lines.append(f"  added    {new[key][0]} {new[key][1]}")
        elif old[key][1] != new[key][1]:
            lines.append(f"  changed  {new[key][0]} {old[key][1]} -> {new[key][1]}")
    return lines


def main(argv: list[str]) -> int:
    command, *args = argv or ["help"]
    if command == "check" and len(args) == 1:
        lines = changes(pins(Path(args[0]).read_text()), pins(freeze()))
        if lines:
            print("; ".join(" ".join(line.split()) for line in lines))
            return 1
        return 0
    if command == "write" and len(args) == 2:
        lock, frozen = Path(args[0]), pins(Path(args[1]).read_text())
        body = "".join(f"{name}=={version}\n" for name, version in frozen.values())  # in pip freeze's order
        facts = (f"# python: {platform.python_version()}\n# platform: {platform.system()} {platform.machine()}\n"
                 f"# pip: {pip_version()}\n# made: {datetime.date.today().isoformat()}\n")
        temporary = lock.with_name(lock.name + ".tmp")
        temporary.write_text(HEADER + facts + body)
        temporary.replace(lock)
        return 0
    if command == "diff" and len(args) == 2:
        lines = changes(pins(Path(args[0]).read_text()), pins(Path(args[1]).read_text()))
        print("\n".join(lines) if lines else "  no version changed")
        return 0
    if command == "without" and len(args) >= 1:
        drop = {normal(name) for name in args[1:]}
        text = Path(args[0]).read_text()
        print("".join(line + "\n" for line in text.splitlines()
                      if not (PIN.match(line.strip()) and normal(PIN.match(line.strip())[1]) in drop)), end="")
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
