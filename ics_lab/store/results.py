"""The tidy results table: one row per problem per run, written as Parquet and CSV."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from ics_lab.errors import FileFormatError
from ics_lab.files import atomic_path

SCHEMA_VERSION = 2  # 2: a row per problem per robot (robot, robot_teacher columns)


def to_arrow(columns: dict[str, list]) -> pa.Table:
    table = pa.table(columns)
    return table.replace_schema_metadata({"ics_lab_schema": str(SCHEMA_VERSION)})


def write_table(columns: dict[str, list] | pa.Table, stem: Path, durable: bool = True) -> None:
    """Write ``stem``.parquet and ``stem``.csv, each atomically (and durably: fsync'd, unless
    ``durable`` is False)."""
    table = columns if isinstance(columns, pa.Table) else to_arrow(columns)
    stem = Path(stem)
    with atomic_path(stem.with_suffix(".parquet"), durable) as tmp:
        pq.write_table(table, tmp)
    with atomic_path(stem.with_suffix(".csv"), durable) as tmp:
        with open(tmp, "wb") as fh:  # a plain header line (pyarrow would quote every name)
            fh.write((",".join(table.column_names) + "\n").encode())
            pacsv.write_csv(table, fh, pacsv.WriteOptions(include_header=False, quoting_style="needed"))


def read_table(path: Path) -> pa.Table:
    """A results table written by ``write_table``; a file that is not one is a FileFormatError."""
    try:
        return pq.read_table(path)
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several kinds for a damaged file
        raise FileFormatError(f"{path}: not a results table ({type(exc).__name__}: {exc}); write it again "
                              "(ics-lab run or compare)") from None
