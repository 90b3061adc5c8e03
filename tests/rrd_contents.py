"""Reading ``.rrd`` replay files back in tests, with Rerun's own reader (``rerun.chunk.RrdReader``)."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rerun.chunk import RrdReader


@dataclass
class Contents:
    """What an ``.rrd`` file holds, per entity path (without the leading slash)."""

    static: dict[str, dict[str, Any]] = field(default_factory=lambda: defaultdict(dict))
    times: dict[str, np.ndarray] = field(default_factory=dict)
    temporal: dict[str, dict[str, list[Any]]] = field(default_factory=lambda: defaultdict(dict))

    @property
    def entities(self) -> set[str]:
        return set(self.static) | set(self.times)

    def under(self, prefix: str) -> set[str]:
        return {e for e in self.entities if e == prefix or e.startswith(prefix + "/")}

    def series(self, entity: str, component: str) -> tuple[np.ndarray, list[Any]]:
        """Times [s] (sorted) and values of a temporal component."""
        order = np.argsort(self.times[entity], kind="stable")
        values = self.temporal[entity][component]
        return self.times[entity][order], [values[i] for i in order]


def read_rrd(path: Path) -> Contents:
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1
    store = reader.stream().collect()
    out = Contents()
    for chunk in store.stream():
        entity = chunk.entity_path.lstrip("/")
        if entity.startswith("__properties"):
            continue
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if ":" in n]
        if chunk.is_static:
            for n in names:
                out.static[entity][n] = batch.column(n).to_pylist()[-1]
            continue
        assert "time" in chunk.timeline_names, f"{entity} is logged on {chunk.timeline_names}, not 'time'"
        t = np.asarray(batch.column("time").cast("int64").to_pylist(), dtype=float) * 1e-9
        out.times[entity] = np.concatenate([out.times.get(entity, np.zeros(0)), t])
        for n in names:
            out.temporal[entity].setdefault(n, []).extend(batch.column(n).to_pylist())
    return out
