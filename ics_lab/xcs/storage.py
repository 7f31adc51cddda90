"""Saving and loading a learner: a versioned .npz of plain arrays and one JSON header.

The file is data only (loaded with ``allow_pickle=False``), so opening a
population someone sent you cannot run their code. It holds the parameters, the
live classifiers, the time step and the random generator's state, so a loaded
learner continues exactly where the saved one stopped.
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ics_lab.errors import ConfigError, FileFormatError
from ics_lab.files import atomic_path
from ics_lab.xcs.config import XCSConfig
from ics_lab.xcs.population import COLUMNS, ORIGINS, Population, n_words

if TYPE_CHECKING:
    from ics_lab.xcs.xcs import XCS, Coverer

# What a damaged or foreign archive can raise while numpy reads it: a broken zip, a broken
# deflate stream, a zip feature Python lacks (NotImplementedError) or an encrypted member
# (RuntimeError), a short read.
_UNREADABLE = (zipfile.BadZipFile, zlib.error, NotImplementedError, RuntimeError, OSError, ValueError, EOFError)
MAX_ACTIONS = 2**16  # far more than any task has; a larger count in a header is damage, not a learner

FORMAT = "ics-lab-xcs-population"
VERSION = 1
_STORED = tuple(c for c in COLUMNS if c != "alive")


def save(xcs: XCS, path: str | os.PathLike) -> None:
    """Write the learner to ``path`` (conventionally ``*.npz``) atomically."""
    pop = xcs.pop
    slots = pop.slots() if pop is not None else np.zeros(0, dtype=np.int64)
    header = {
        "format": FORMAT,
        "version": VERSION,
        "config": xcs.config.to_dict(),
        "n_actions": xcs.n_actions,
        "n_bits": xcs.n_bits,
        "time": xcs.time,
        "next_id": pop.next_id if pop is not None else 0,
        "rng": xcs.rng.bit_generator.state,
        "coverer": getattr(xcs.coverer, "name", type(xcs.coverer).__name__),
        "origins": list(ORIGINS),
        "capacity": pop.capacity if pop is not None else 0,
    }
    arrays = {"header": np.array(json.dumps(header))}
    if pop is not None:
        for name in _STORED:
            arrays[name] = getattr(pop, name)[slots]
        # Where each classifier sits and the order free slots are reused in: the GA and
        # deletion walk the slots in order, so a loaded learner continues identically.
        arrays["slot"] = slots.astype(np.int64)
        arrays["free"] = np.array(pop._free, dtype=np.int64)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)


def _fail(path: Path, why: str) -> FileFormatError:
    return FileFormatError(
        f"{path}: {why}. Expected a population saved by ics-lab (XCS.save); re-save it or pass the right file."
    )


def _read(path: Path) -> tuple[dict, dict]:
    """The checked header and the arrays of a population file."""
    if not path.is_file():
        raise FileFormatError(f"{path}: no such file. Check the path of the saved population.")
    try:
        data = np.load(path, allow_pickle=False)
    except _UNREADABLE as exc:
        raise _fail(path, f"not a readable population file ({exc.__class__.__name__})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise _fail(path, "a single array, not a population archive")
    try:
        with data:
            arrays = {k: data[k] for k in data.files}
    except _UNREADABLE as exc:
        raise _fail(path, f"not a readable population file ({exc.__class__.__name__})") from None
    if "header" not in arrays:
        raise _fail(path, "no header")
    try:
        header = json.loads(str(arrays["header"]))
    except (json.JSONDecodeError, TypeError):
        raise _fail(path, "the header is not valid JSON") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise _fail(path, "this is not an ics-lab population file")
    if header.get("version") != VERSION:
        raise FileFormatError(
            f"{path}: population format version {header.get('version')!r}, this ics-lab reads version {VERSION}. "
            "Load it with the ics-lab version that wrote it, or re-run the training."
        )
    return header, arrays


def read_header(path: str | os.PathLike) -> dict:
    """The header of a population file (parameters, sizes, the covering it used), checked."""
    return _read(Path(path))[0]


def load(path: str | os.PathLike, seed: int | np.random.Generator | None = None,
         coverer: Coverer | None = None) -> XCS:
    """Read a learner saved by ``save``; ``seed=None`` restores the saved random state.

    A learner saved with a covering other than Wilson's needs that coverer passed
    in (``ics_lab.store.populations.load_population`` does it for ICS runs).
    """

    path = Path(path)
    header, arrays = _read(path)
    saved = header.get("coverer", "random")
    given = getattr(coverer, "name", "random") if coverer is not None else "random"
    if saved != given:
        raise ConfigError(
            f"{path}: this learner was trained with covering {saved!r}; pass that coverer to load it "
            f"(got {given!r})"
        )
    try:
        return _build(path, header, arrays, seed, coverer)
    except FileFormatError:
        raise
    except (TypeError, ValueError, IndexError, KeyError, AssertionError, OverflowError) as exc:
        raise _fail(path, f"inconsistent contents ({exc.__class__.__name__}: {exc})") from None


def _build(path: Path, header: dict, arrays: dict, seed: int | np.random.Generator | None,
           coverer: Coverer | None) -> XCS:
    from ics_lab.xcs.xcs import XCS

    # Sizes the learner allocates by, checked against the file before anything is allocated.
    n_bits, n_actions = header.get("n_bits"), header.get("n_actions")
    if type(n_actions) is not int or not 1 <= n_actions <= MAX_ACTIONS:
        raise _fail(path, f"bad header (n_actions={n_actions!r}, not an integer in 1..{MAX_ACTIONS})")
    if n_bits is not None:
        care = arrays.get("care")
        if type(n_bits) is not int or n_bits < 1:
            raise _fail(path, f"bad header (n_bits={n_bits!r}, not an integer >= 1)")
        if care is None or care.ndim != 2 or care.shape[1] != n_words(n_bits):
            raise _fail(path, f"the header's n_bits={n_bits} does not fit the care column "
                        f"(shape {None if care is None else care.shape}, expected {n_words(n_bits)} words a rule)")
    for name in ("time", "next_id"):
        if name in header and (type(header[name]) is not int or header[name] < 0):
            raise _fail(path, f"bad header ({name}={header[name]!r}, not an integer >= 0)")
    try:
        config = XCSConfig.from_dict(header["config"])
        xcs = XCS(config, n_actions=int(header["n_actions"]), seed=seed, coverer=coverer,
                  n_bits=header["n_bits"])
        xcs.time = int(header["time"])
    except (ConfigError, KeyError, TypeError, ValueError) as exc:
        raise _fail(path, f"bad header ({exc.__class__.__name__}: {exc})") from None
    if seed is None and "rng" in header:
        try:
            xcs.rng.bit_generator.state = header["rng"]
        except (TypeError, ValueError, KeyError):
            raise _fail(path, "bad random generator state") from None
    if xcs.n_bits is None:
        return xcs
    missing = [c for c in _STORED if c not in arrays]
    if missing:
        raise _fail(path, f"column {missing[0]!r} is missing")
    n = len(arrays["action"])
    pop = xcs.pop
    words = pop.n_words
    for name in _STORED:
        column = arrays[name]
        expected = (n, words) if name in ("care", "value") else (n,)
        if column.shape != expected:
            raise _fail(path, f"column {name!r} has shape {column.shape}, expected {expected}")
        kinds = "fiu" if name in ("prediction", "error", "fitness", "action_set_size") else "iu"
        if column.dtype.kind not in kinds:
            raise _fail(path, f"column {name!r} holds {column.dtype}, not numbers of the right kind")
    if n and not (arrays["numerosity"] >= 1).all():
        raise _fail(path, "a classifier has numerosity < 1")
    if n and not ((arrays["action"] >= 0) & (arrays["action"] < xcs.n_actions)).all():
        raise _fail(path, "an action is out of range")
    if int(arrays["numerosity"].sum()) > config.N:
        raise _fail(path, f"{int(arrays['numerosity'].sum())} microclassifiers exceed N={config.N}")
    learned = ("prediction", "error", "fitness", "action_set_size")
    if n and not np.isfinite(np.concatenate([arrays[c] for c in learned])).all():
        raise _fail(path, "a classifier parameter is not finite")
    if n and not ((arrays["origin"] >= 0) & (arrays["origin"] < len(ORIGINS))).all():
        raise _fail(path, "an origin code is out of range")
    slots = arrays.get("slot", np.arange(n))
    if slots.shape != (n,) or slots.dtype.kind not in "iu" or (n and slots.min() < 0) \
            or len(np.unique(slots)) != n or int(slots.max(initial=-1)) >= 2 * n + 4096:
        raise _fail(path, "the slot column is not a set of distinct, plausible slots, one per classifier")
    capacity = int(header.get("capacity", 0))
    if capacity > 2 * n + 8192:
        raise _fail(path, f"capacity {capacity} is implausible for {n} classifiers")
    capacity = max(capacity, n + 8, int(slots.max(initial=-1)) + 1)
    fresh = Population(xcs.n_bits, capacity)
    for name in _STORED:
        getattr(fresh, name)[slots] = arrays[name].astype(getattr(fresh, name).dtype)
    fresh.value[slots] &= fresh.care[slots]
    fresh.alive[slots] = True
    fresh.rebuild_index()
    if len(fresh._slot_of) != n:
        raise _fail(path, "two classifiers have the same condition and action")
    if "free" in arrays:
        free = arrays["free"]
        if free.ndim != 1 or free.dtype.kind not in "iu" \
                or sorted(free.tolist()) != sorted(np.flatnonzero(~fresh.alive).tolist()):
            raise _fail(path, "the free-slot list does not match the classifiers")
        fresh._free = [int(f) for f in free]
    fresh.micro_size = int(fresh.numerosity.sum())
    fresh.macro_size = n
    fresh.next_id = max(int(header.get("next_id", 0)), int(fresh.id.max(initial=-1)) + 1)
    try:
        fresh.check()
    except AssertionError as exc:
        raise _fail(path, str(exc)) from None
    xcs.pop = fresh
    return xcs
