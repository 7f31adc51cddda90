"""Reading a recording back with rerun's own reader (for tests, and for analysis in Python)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from ics_lab.display.rerun import import_rerun
from ics_lab.display.viewer import check_rrd
from ics_lab.errors import FileFormatError

ROW_ID = "rerun.controls.RowId"


class Recording:
    """The entities of an .rrd file: row counts, and the values of any component column.

    ``Recording(path).rows["/robot0/rules/match_set"]`` counts rows;
    ``.values("/robot0/decision", "TextLog:text")`` lists the logged values in order.
    """

    def __init__(self, path: str | Path) -> None:
        rr = import_rerun()
        path = Path(path)
        if not path.is_file():
            raise FileFormatError(f"{path}: no such recording; record one with ics-lab run ... --record")
        check_rrd(path)
        try:
            reader = rr.chunk.RrdReader(str(path))
            chunks = list(reader.store().stream().to_chunks())
            self.blueprints = reader.blueprints()
        except Exception as exc:
            raise FileFormatError(f"{path}: not a readable rerun recording ({exc})") from None
        self.rows: dict[str, int] = defaultdict(int)
        self._batches = defaultdict(list)
        # per entity: the components logged there with rows on each timeline ("" for static rows)
        self.components: dict[str, dict[str, set[str]]] = defaultdict(lambda: defaultdict(set))
        for chunk in chunks:
            self.rows[chunk.entity_path] += chunk.num_rows
            batch = chunk.to_record_batch()
            self._batches[chunk.entity_path].append(batch)
            kinds = {f.name: (f.metadata or {}).get(b"rerun:kind") for f in batch.schema}
            timelines = [name for name, kind in kinds.items() if kind == b"index"] or [""]
            for name, kind in kinds.items():
                if kind == b"data" and batch.num_rows:
                    for timeline in timelines:
                        self.components[chunk.entity_path][name].add(timeline)
        try:
            self._views = _views(rr, reader, self.blueprints)
        except Exception as exc:  # noqa: BLE001 - a blueprint this reader cannot follow
            raise FileFormatError(f"{path}: its blueprint cannot be read ({exc})") from None

    def views(self) -> list[dict]:
        """The views of the blueprint a viewer shows (the last one sent), in layout order: each
        a dict of ``name``, ``kind`` (rerun's class: 3D, 2D, TimeSeries, TextLog, TextDocument,
        Dataframe, ...), ``origin`` and ``contents`` (its entity queries)."""
        return self._views

    def shown_by(self, view: dict) -> list[str]:
        """The recording's entities that ``view`` shows (its contents' queries, ``$origin``
        replaced by its origin: ``path/**`` is the path and all below it, ``- query`` takes
        entities out)."""
        origin = "/" + view["origin"].strip("/")
        included, excluded = [], []
        for query in view["contents"]:
            query = query.strip()
            target = excluded if query.startswith("-") else included
            query = query.lstrip("+-").strip().replace("$origin", origin)
            target.append("/" + query.strip("/"))

        def matches(entity: str, query: str) -> bool:
            if query.endswith("/**"):
                base = query[:-3] or "/"
                return entity == base or entity.startswith(base.rstrip("/") + "/")
            return entity == query

        return sorted(entity for entity in self.components
                      if any(matches(entity, q) for q in included) and not any(matches(entity, q) for q in excluded))

    def values(self, entity: str, column: str, order_by: str = "step") -> list:
        """A component's values at an entity, in timeline order."""
        rows = []
        for batch in self._batches.get(entity, []):
            names = batch.schema.names
            match = [n for n in names if n.endswith(column)]
            if not match:
                continue
            times = batch.column(names.index(order_by)).to_pylist() if order_by in names else [0] * batch.num_rows
            ids = [bytes(i) for i in batch.column(ROW_ID).to_pylist()] if ROW_ID in names else [b""] * batch.num_rows
            rows += zip(times, ids, batch.column(names.index(match[0])).to_pylist())
        # rows of one time in the order they were logged (a row id begins with its time): the
        # chunks of a recording come in no fixed order, and one step's rows may be in two
        rows.sort(key=lambda row: (row[0] is None, row[0] if row[0] is not None else 0, row[1]))
        return [value for _, _, value in rows]


def _views(rr, reader, blueprints: list) -> list[dict]:  # noqa: ANN001 - rerun's reader, imported lazily
    """The views of the last blueprint sent (the one whose rows are the newest), walking its
    containers from the viewport in order."""
    found = []
    for blueprint in blueprints:
        entities: dict[str, dict] = defaultdict(dict)
        newest = None
        for chunk in reader.store(store=blueprint).stream().to_chunks():
            batch = chunk.to_record_batch()
            row_ids = [f.name for f in batch.schema if (f.metadata or {}).get(b"rerun:kind") == b"control"]
            for name in batch.schema.names:
                if ":" in name and batch.num_rows:
                    entities[chunk.entity_path][name.split(":")[-1]] = batch.column(name).to_pylist()[-1]
            if row_ids and batch.num_rows:  # a row id is 16 bytes, its time first (big-endian): bytes order by time
                last = max(bytes(row) for row in batch.column(row_ids[0]).to_pylist())
                newest = last if newest is None or last > newest else newest
        found.append((newest or b"", entities))
    if not found:
        return []
    _, entities = max(found, key=lambda item: item[0])
    root = entities.get("/viewport", {}).get("root_container")
    if root is None:
        return []

    def uuid(raw: object) -> str:
        import uuid as uuids

        return str(uuids.UUID(bytes=bytes(raw))) if not isinstance(raw, str) else raw

    views: list[dict] = []

    def walk(path: str) -> None:
        entry = entities.get(f"/{path}", {})
        if path.startswith("view/"):
            contents = entities.get(f"/{path}/ViewContents", {}).get("query") or ["$origin/**"]
            views.append({"name": (entry.get("display_name") or [""])[0], "kind": (entry.get("class_identifier") or
                          [""])[0], "origin": (entry.get("space_origin") or ["/"])[0], "contents": list(contents)})
            return
        for child in entry.get("contents") or []:
            walk(child)

    walk(f"container/{uuid(root[0] if isinstance(root, list) else root)}")
    return views
