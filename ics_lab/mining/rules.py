"""Rule tables: learned rules as named data a person reads and another run reuses.

A checkpoint (``XCS.save``) is for continuing one learner exactly (slots, free list,
random state); a rule table is for reading and recycling rules. One rule a row:

- ``condition``: the ternary string, character i for bit i of ``bits`` (0, 1 or #);
- ``tests``: the bits it specifies by name, e.g. ``ir_front<0.03=1 ir_left<0.06=0``
  ("any input" where it specifies none);
- ``action``: the action by name; ``prediction``, ``error``, ``fitness``,
  ``numerosity``, ``experience``, ``action_set_size``, ``time_stamp`` (Butz & Wilson);
- ``origin``: how the rule came to be (``covering``, ``ga``, ``taught``, ``loaded``,
  ``inserted``).

And once per table, the header: the format and its version, the ``task`` and its
``task_options``, the ``encoder`` (the task's encoder option, "" for a task without
one), ``bits`` and ``actions`` (every input bit's and action's name, in order), the
learner's ``covering`` and the ``source`` it was taken from.

Three formats, each written atomically and read back to the same table:

- Parquet: the rows as columns, the header as JSON in the schema's metadata
  (``ics_lab_rules``);
- CSV: a first line ``# ics-lab-rules {header as JSON}``, then a header line and one
  rule a row (``pandas.read_csv(path, skiprows=1)`` reads it);
- text: the same first line, then one rule a line, its condition by bit name, e.g.
  ``ir_front<0.03 and not ir_right<0.09 -> turn_left  p=812.4 e=3.1 F=0.91 n=12 exp=40
  as=14.2 t=5310 origin=ga`` (a 1-bit by its name, a 0-bit as ``not NAME``; numbers
  written exactly, so the file reads back to the same floats).

A file that is none of these, damaged, of another version, or whose rows do not fit its
header is a ``FileFormatError`` naming the file, the row and the fix.
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ics_lab.errors import FileFormatError
from ics_lab.files import atomic_path
from ics_lab.xcs import XCS
from ics_lab.xcs.population import ORIGINS, text_to_condition

FORMAT = "ics-lab-rules"
VERSION = 1
METADATA_KEY = b"ics_lab_rules"
COLUMNS = ("condition", "tests", "action", "prediction", "error", "fitness", "numerosity", "experience",
           "action_set_size", "time_stamp", "origin")
FLOATS = ("prediction", "error", "fitness", "action_set_size")
INTS = ("numerosity", "experience", "time_stamp")
FORMATS = ("parquet", "csv", "text")
_SUFFIXES = {".parquet": "parquet", ".csv": "csv", ".txt": "text", ".rules": "text"}
_TEXT_KEYS = {"p": "prediction", "e": "error", "F": "fitness", "n": "numerosity", "exp": "experience",
              "as": "action_set_size", "t": "time_stamp", "origin": "origin"}
MAX_BYTES = 256 * 2**20  # far more than any population's table; keeps /dev/zero and the like out


@dataclass(frozen=True)
class NamedRule:
    """One rule of a table: its condition over the table's bits, its action's index in the
    table's actions, and its parameters."""

    condition: str
    action: int
    prediction: float
    error: float
    fitness: float
    numerosity: int
    experience: int
    action_set_size: float = 1.0
    time_stamp: int = 0
    origin: str = "inserted"

    @property
    def specificity(self) -> int:
        return len(self.condition) - self.condition.count("#")

    def care_value(self) -> tuple[int, int]:
        return text_to_condition(self.condition)


@dataclass(frozen=True)
class RuleTable:
    """Named rules and what they were learned under (module docstring)."""

    task: str
    bits: tuple[str, ...]
    actions: tuple[str, ...]
    rules: tuple[NamedRule, ...]
    encoder: str = ""
    task_options: dict[str, Any] = field(default_factory=dict)
    covering: str = "random"
    source: str = ""

    def __len__(self) -> int:
        return len(self.rules)

    @property
    def micro_size(self) -> int:
        return sum(r.numerosity for r in self.rules)

    def header(self) -> dict[str, Any]:
        return {"format": FORMAT, "version": VERSION, "task": self.task, "encoder": self.encoder,
                "task_options": self.task_options, "bits": list(self.bits), "actions": list(self.actions),
                "covering": self.covering, "source": self.source}

    def with_rules(self, rules: Sequence[NamedRule], source: str | None = None) -> RuleTable:
        return replace(self, rules=tuple(rules), source=self.source if source is None else source)

    def tests(self, rule: NamedRule) -> str:
        """The bits the rule's condition specifies, by name: "N.b1=1 E.b0=0" ("any input": none)."""
        parts = [f"{name}={ch}" for name, ch in zip(self.bits, rule.condition) if ch != "#"]
        return " ".join(parts) if parts else "any input"

    def columns(self) -> dict[str, list]:
        """The rows as columns (COLUMNS), the action by name."""
        out: dict[str, list] = {name: [] for name in COLUMNS}
        for r in self.rules:
            row = {**{k: getattr(r, k) for k in COLUMNS if hasattr(r, k)}, "tests": self.tests(r),
                   "action": self.actions[r.action]}
            for name in COLUMNS:
                out[name].append(row[name])
        return out

    def learner(self, config: Any | None = None, seed: int | None = 0, coverer: Any | None = None) -> XCS:
        """A learner holding exactly these rules (parameters and time stamps as the table has
        them), for greedy use; ``config`` defaults to the learner's defaults with N large
        enough for the table."""
        from ics_lab.xcs import ClassifierRecord, XCSConfig

        config = config if config is not None else XCSConfig(N=max(self.micro_size, 8))
        xcs = XCS(config, n_actions=len(self.actions), n_bits=len(self.bits), seed=seed, coverer=coverer)
        xcs.insert_records([ClassifierRecord(r.condition, r.action, r.prediction, r.error, r.fitness, r.numerosity,
                                             r.experience, r.action_set_size, r.time_stamp, r.origin)
                            for r in self.rules], keep_time_stamps=True)
        return xcs


def from_learner(xcs: XCS, bits: Sequence[str], actions: Sequence[str], task: str, encoder: str = "",
                 task_options: dict[str, Any] | None = None, source: str = "") -> RuleTable:
    """A learner's live rules as a table, strongest first (numerosity, then fitness, as the
    population prints)."""
    if xcs.n_bits is not None and xcs.n_bits != len(bits):
        raise FileFormatError(f"{source or 'the learner'}: a population of {xcs.n_bits} bits, but {len(bits)} bit "
                              "names are given; give the names of the task it was trained on")
    if xcs.n_actions != len(actions):
        raise FileFormatError(f"{source or 'the learner'}: a population of {xcs.n_actions} actions, but "
                              f"{len(actions)} action names are given")
    cols = xcs.population.columns()
    rules = []
    for i in range(len(cols["id"])):
        rules.append(NamedRule(str(cols["condition"][i]), int(cols["action"][i]), float(cols["prediction"][i]),
                               float(cols["error"][i]), float(cols["fitness"][i]), int(cols["numerosity"][i]),
                               int(cols["experience"][i]), float(cols["action_set_size"][i]),
                               int(cols["time_stamp"][i]), str(cols["origin"][i])))
    return RuleTable(task, tuple(bits), tuple(actions), tuple(rules), encoder, dict(task_options or {}),
                     getattr(xcs.coverer, "name", "random"), source)


# -- writing ---------------------------------------------------------------------------------

def format_for(path: str | os.PathLike, given: str | None = None) -> str:
    """The format a path is written in: ``given``, else by its suffix (.parquet, .csv, .txt or .rules)."""
    if given is not None:
        if given not in FORMATS:
            raise FileFormatError(f"format {given!r}: use one of {', '.join(FORMATS)}")
        return given
    suffix = Path(path).suffix.lower()
    if suffix not in _SUFFIXES:
        raise FileFormatError(f"{path}: say the format by the file's suffix (.parquet, .csv, .txt or .rules) or "
                              "give --format parquet|csv|text")
    return _SUFFIXES[suffix]


def _number(x: float) -> str:
    """A float written short and exactly (it reads back to the same float)."""
    return repr(float(x)) if not float(x).is_integer() or abs(x) >= 1e16 else str(int(x))


def _check_names_for_text(table: RuleTable) -> None:
    for kind, names in (("bit", table.bits), ("action", table.actions)):
        for name in names:
            if not name or any(c.isspace() for c in name) or "->" in name or "=" in name or name == "not":
                raise FileFormatError(f"{kind} name {name!r} cannot be written in the text form (it needs names "
                                      "without spaces, '=' or '->'); export as Parquet or CSV")


def rule_line(table: RuleTable, rule: NamedRule) -> str:
    """The text form of one rule (module docstring), exact."""
    terms = [name if ch == "1" else f"not {name}" for name, ch in zip(table.bits, rule.condition) if ch != "#"]
    condition = " and ".join(terms) if terms else "any input"
    return (f"{condition} -> {table.actions[rule.action]}  p={_number(rule.prediction)} e={_number(rule.error)} "
            f"F={_number(rule.fitness)} n={rule.numerosity} exp={rule.experience} "
            f"as={_number(rule.action_set_size)} t={rule.time_stamp} origin={rule.origin}")


def _header_line(table: RuleTable) -> str:
    return f"# {FORMAT} {json.dumps(table.header())}\n"


def to_text(table: RuleTable) -> str:
    _check_names_for_text(table)
    return _header_line(table) + "".join(rule_line(table, r) + "\n" for r in table.rules)


def _arrow(table: RuleTable):
    import pyarrow as pa

    cols = table.columns()
    types = {**{n: pa.string() for n in ("condition", "tests", "action", "origin")},
             **{n: pa.float64() for n in FLOATS}, **{n: pa.int64() for n in INTS}}
    arrow = pa.table({n: pa.array(cols[n], types[n]) for n in COLUMNS})
    return arrow.replace_schema_metadata({METADATA_KEY: json.dumps(table.header()).encode()})


def write(table: RuleTable, path: str | os.PathLike, fmt: str | None = None) -> str:
    """Write the table to ``path`` atomically, in ``fmt`` (default: by the suffix); returns the format."""
    fmt = format_for(path, fmt)
    if fmt == "text":
        text = to_text(table)
        with atomic_path(path) as tmp:
            tmp.write_text(text)
        return fmt
    arrow = _arrow(table)
    with atomic_path(path) as tmp:
        if fmt == "parquet":
            import pyarrow.parquet as pq

            pq.write_table(arrow, tmp)
        else:
            import pyarrow.csv as pacsv

            with open(tmp, "wb") as fh:  # the header, then a plain line of column names (as the results tables)
                fh.write(_header_line(table).encode())
                fh.write((",".join(COLUMNS) + "\n").encode())
                pacsv.write_csv(arrow, fh, pacsv.WriteOptions(include_header=False, quoting_style="needed"))
    return fmt


# -- reading ---------------------------------------------------------------------------------

class _Bad(Exception):
    """A problem with the file's contents, turned into a FileFormatError naming the file."""


def _fail(path: Path, why: str) -> FileFormatError:
    return FileFormatError(f"{path}: {why}")


def _header(data: Any) -> dict[str, Any]:
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise _Bad("not an ics-lab rule table (its header has no format ics-lab-rules); write it with ics-lab "
                   "rules export")
    if data.get("version") != VERSION:
        raise _Bad(f"rule table format version {data.get('version')!r}, this ics-lab reads version {VERSION}; "
                   "export it again with this ics-lab")
    for key in ("bits", "actions"):
        names = data.get(key)
        if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
            raise _Bad(f"the header's {key} is not a list of names")
        if len(set(names)) != len(names):
            twice = next(n for n in names if names.count(n) > 1)
            raise _Bad(f"the header names {key[:-1]} {twice!r} twice; every {key[:-1]} needs its own name")
    if not isinstance(data.get("task"), str) or not isinstance(data.get("task_options", {}), dict):
        raise _Bad("the header's task is not a name, or its task_options not a mapping")
    return data


def _row(header: dict[str, Any], values: dict[str, Any], where: str) -> NamedRule:
    """One rule from its fields (strings or numbers), checked against the header."""
    bits, actions = header["bits"], header["actions"]
    condition = values.get("condition")
    if not isinstance(condition, str) or len(condition) != len(bits) or set(condition) - set("01#"):
        raise _Bad(f"{where}: condition {condition!r} is not {len(bits)} characters of 0, 1 and # (one per bit "
                   "of the header)")
    action = values.get("action")
    if action not in actions:
        raise _Bad(f"{where}: action {action!r} is not one of the header's actions ({', '.join(actions)})")
    out: dict[str, Any] = {}
    for name in FLOATS + INTS:
        v = values.get(name)
        try:
            number = float(v)
        except (TypeError, ValueError):
            raise _Bad(f"{where}: {name} {v!r} is not a number") from None
        if not math.isfinite(number):
            raise _Bad(f"{where}: {name} {v!r} is not a finite number")
        if name in INTS:
            if not number.is_integer():
                raise _Bad(f"{where}: {name} {v!r} is not an integer")
            number = int(number)
        out[name] = number
    if out["numerosity"] < 1 or out["experience"] < 0 or out["error"] < 0 or not out["fitness"] > 0 \
            or not out["action_set_size"] > 0:
        raise _Bad(f"{where}: a parameter is out of range (numerosity >= 1, experience >= 0, error >= 0, fitness > 0, "
                   "action_set_size > 0)")
    origin = values.get("origin")
    if origin not in ORIGINS:
        raise _Bad(f"{where}: origin {origin!r} is not one of {', '.join(ORIGINS)}")
    tests = values.get("tests")
    if tests is not None:
        expected = " ".join(f"{n}={c}" for n, c in zip(bits, condition) if c != "#") or "any input"
        if tests != expected:
            raise _Bad(f"{where}: its tests {tests!r} disagree with its condition {condition!r} (which tests "
                       f"{expected!r}); correct one of them")
    return NamedRule(condition, actions.index(action), out["prediction"], out["error"], out["fitness"],
                     out["numerosity"], out["experience"], out["action_set_size"], out["time_stamp"], origin)


def _table(header: dict[str, Any], rules: list[NamedRule]) -> RuleTable:
    seen: dict[tuple[str, int], int] = {}
    for k, r in enumerate(rules):
        if (r.condition, r.action) in seen:
            raise _Bad(f"rules {seen[(r.condition, r.action)] + 1} and {k + 1} have the same condition and action; "
                       "give it once with the numerosities added")
        seen[(r.condition, r.action)] = k
    return RuleTable(header["task"], tuple(header["bits"]), tuple(header["actions"]), tuple(rules),
                     str(header.get("encoder", "")), dict(header.get("task_options", {})),
                     str(header.get("covering", "random")), str(header.get("source", "")))


def _first_line(text: str) -> dict[str, Any]:
    line = text.split("\n", 1)[0]
    prefix = f"# {FORMAT} "
    if not line.startswith(prefix):
        raise _Bad(f"not an ics-lab rule table (its first line does not start with '{prefix.strip()}')")
    try:
        return _header(json.loads(line[len(prefix):]))
    except json.JSONDecodeError:
        raise _Bad("the header line is not valid JSON") from None


def _from_csv(data: bytes) -> RuleTable:
    import pyarrow as pa
    import pyarrow.csv as pacsv

    text = data.decode("utf-8")
    header = _first_line(text)
    body = text.split("\n", 1)[1] if "\n" in text else ""
    if not body.strip():
        raise _Bad("no column names after the header line")
    names = body.split("\n", 1)[0].strip().split(",")
    missing = [c for c in COLUMNS if c != "tests" and c not in names]
    if missing:
        raise _Bad(f"no column {missing[0]!r} (a rule table has {', '.join(COLUMNS)})")
    try:
        arrow = pacsv.read_csv(io.BytesIO(body.encode()), convert_options=pacsv.ConvertOptions(
            column_types={n: pa.string() for n in names}, strings_can_be_null=False))
    except (pa.ArrowInvalid, pa.ArrowException) as exc:
        raise _Bad(f"not a readable CSV ({str(exc).splitlines()[0]})") from None
    rows = arrow.to_pylist()
    return _table(header, [_row(header, r, f"row {k + 1}") for k, r in enumerate(rows)])


def _from_text(data: bytes) -> RuleTable:
    text = data.decode("utf-8")
    header = _first_line(text)
    bits, actions = header["bits"], header["actions"]
    index = {name: i for i, name in enumerate(bits)}
    rules = []
    for n, line in enumerate(text.split("\n")[1:], start=2):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        where = f"line {n}"
        if " -> " not in line:
            raise _Bad(f"{where}: {line[:60]!r} is not a rule (CONDITION -> ACTION  p=... e=... F=... n=...)")
        condition_text, _, rest = line.rpartition(" -> ")
        cells = ["#"] * len(bits)
        if condition_text.strip() != "any input":
            for term in condition_text.split(" and "):
                term = term.strip()
                bit, one = (term[4:].strip(), "0") if term.startswith("not ") else (term, "1")
                if bit not in index:
                    raise _Bad(f"{where}: {bit!r} is not one of the header's bits")
                if cells[index[bit]] != "#":
                    raise _Bad(f"{where}: bit {bit!r} appears twice in the condition")
                cells[index[bit]] = one
        tokens = rest.split()
        if not tokens:
            raise _Bad(f"{where}: no action after '->'")
        values: dict[str, Any] = {"condition": "".join(cells), "action": tokens[0], "action_set_size": 1.0,
                                  "time_stamp": 0, "experience": 0, "origin": "inserted"}
        for token in tokens[1:]:
            key, eq, value = token.partition("=")
            if not eq or key not in _TEXT_KEYS:
                raise _Bad(f"{where}: {token!r} is not one of {', '.join(k + '=' for k in _TEXT_KEYS)}")
            values[_TEXT_KEYS[key]] = value
        for key in ("prediction", "error", "fitness", "numerosity"):
            if key not in values:
                short = next(k for k, v in _TEXT_KEYS.items() if v == key)
                raise _Bad(f"{where}: no {short}= ({key}); a rule line gives p=, e=, F= and n=")
        if values["action"] not in actions:
            raise _Bad(f"{where}: action {values['action']!r} is not one of the header's actions "
                       f"({', '.join(actions)})")
        rules.append(_row(header, values, where))
    return _table(header, rules)


def _from_parquet(path: Path):
    import pyarrow.parquet as pq

    try:
        arrow = pq.read_table(path)
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several kinds for a damaged file
        raise _Bad(f"not a readable Parquet file ({type(exc).__name__})") from None
    meta = (arrow.schema.metadata or {}).get(METADATA_KEY)
    if meta is None:
        raise _Bad("a Parquet file without a rule table's header (is it a results table?); write rule tables "
                   "with ics-lab rules export")
    try:
        header = _header(json.loads(meta))
    except json.JSONDecodeError:
        raise _Bad("the header is not valid JSON") from None
    missing = [c for c in COLUMNS if c not in arrow.column_names]
    if missing:
        raise _Bad(f"no column {missing[0]!r} (a rule table has {', '.join(COLUMNS)})")
    rows = arrow.select(list(COLUMNS)).to_pylist()
    return _table(header, [_row(header, r, f"row {k + 1}") for k, r in enumerate(rows)])


def sniff(path: Path) -> str:
    """What a file is by its first bytes: parquet, csv, text, population (an .npz archive) or unknown."""
    try:
        with open(path, "rb") as fh:
            start = fh.read(4096)
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read it ({exc.strerror or exc}); check the path") from None
    if start.startswith(b"PAR1"):
        return "parquet"
    if start.startswith(b"PK"):
        return "population"
    if start.startswith(f"# {FORMAT} ".encode()):
        second = start.split(b"\n", 2)[1] if start.count(b"\n") >= 1 else b""
        return "csv" if second.startswith(b"condition,") else "text"
    return "unknown"


def read(path: str | os.PathLike) -> RuleTable:
    """A rule table from a Parquet, CSV or text file written by ``write`` (any suffix: the
    contents say which)."""
    path = Path(path)
    if not path.is_file():
        raise FileFormatError(f"{path}: no such file; give a rule table (.parquet, .csv or .txt written by ics-lab "
                              "rules export)")
    kind = sniff(path)
    if kind in ("population", "unknown"):
        what = "a population archive" if kind == "population" else "not a rule table"
        raise FileFormatError(f"{path}: {what}; a rule table is a Parquet, CSV or text file written by ics-lab rules "
                              "export")
    try:
        if kind == "parquet":
            return _from_parquet(path)
        if path.stat().st_size > MAX_BYTES:
            raise _Bad(f"larger than {MAX_BYTES // 2**20} MiB, not a rule table")
        data = path.read_bytes()
        return _from_csv(data) if kind == "csv" else _from_text(data)
    except _Bad as exc:
        raise _fail(path, str(exc)) from None
    except UnicodeDecodeError as exc:
        raise _fail(path, f"not a text file (byte {exc.start} is not UTF-8); a rule table in CSV or text form is "
                    "UTF-8") from None
