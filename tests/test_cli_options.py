"""Every command keeps its options: the flags, destinations, defaults, choices and arity of
every ``ics-lab`` command and subcommand, held to ``tests/data/cli_options.json`` (taken from
the command line as it was before the house was split into rooms). A change of the command
line is a deliberate one: take the file again with ``python tests/test_cli_options.py`` and
say why in the commit; a renamed flag keeps its old spelling with a message that names the new one.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ics_lab import cli

DATA = Path(__file__).parent / "data" / "cli_options.json"


def options() -> dict[str, list[dict]]:
    """Each command's options, by its words (``rules show``), as data."""
    def walk(p: argparse.ArgumentParser, words: list[str]) -> dict[str, list[dict]]:
        out, own = {}, []
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, child in action.choices.items():
                    out.update(walk(child, [*words, name]))
            elif not isinstance(action, argparse._HelpAction):
                own.append({"flags": list(action.option_strings) or [action.dest], "dest": action.dest,
                            "default": "callable" if callable(action.default) else repr(action.default),
                            "choices": sorted(map(str, action.choices)) if action.choices else None,
                            "nargs": str(action.nargs)})
        out[" ".join(words) or "ics-lab"] = own
        return out

    return walk(cli.parser(), [])


def test_every_command_keeps_its_options():
    held, now = json.loads(DATA.read_text()), options()
    assert sorted(now) == sorted(held), f"commands added or gone: {sorted(set(now) ^ set(held))}"
    for command in held:
        assert now[command] == held[command], f"ics-lab {command}: its options changed"


if __name__ == "__main__":
    if len(sys.argv) != 1:
        raise SystemExit("usage: python tests/test_cli_options.py   (takes tests/data/cli_options.json again)")
    DATA.write_text(json.dumps(options(), indent=1, sort_keys=True) + "\n")
