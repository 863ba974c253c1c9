"""The result table: one Parquet part per finished run, merged into ``campaign.parquet``.

A part is written to a temporary name and renamed, so a crash (or Ctrl-C)
leaves only whole parts: every finished run stays readable, and
:func:`finished` tells ``--resume`` which runs to skip.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterable, Mapping

from rpo.systems.campaign.errors import CampaignError
from rpo.systems.campaign.runner import PASS, READBACK
from rpo.systems.campaign.spec import Campaign

__all__ = ["schema", "write_part", "merge", "finished", "read_table", "TABLE", "PARTS", "META_KEY"]

TABLE = "campaign.parquet"
PARTS = "parts"
META_KEY = b"rpo.campaign"


def _pa():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise CampaignError("campaigns need pyarrow: pip install 'rpo-cosim[campaign]'") from None
    return pa, pq


def schema(campaign: Campaign):
    """The table's ``pyarrow.Schema``, with the campaign's description as metadata.

    Parameters
    ----------
    campaign : Campaign
        Resolved (its dispersions know their columns and FMI types).
    """
    pa, _ = _pa()
    arrow = {"Real": pa.float64(), "Integer": pa.int64(), "Boolean": pa.bool_()}
    dispersed = [(c, arrow[d.fmi_type]) for d in campaign.dispersions for c in d.columns]
    fields = [("index", pa.int64()), ("seed", pa.int64()), *dispersed,
              *((READBACK + c, t) for c, t in dispersed),
              *((m.name, pa.float64()) for m in campaign.metrics),
              *((PASS + c.metric, pa.bool_()) for c in campaign.criteria),
              ("passed", pa.bool_()), ("status", pa.string()), ("reason", pa.string()),
              ("command", pa.string()), ("wall_time", pa.float64()), ("worker", pa.string())]
    meta = {"name": campaign.name, "system": campaign.system, "seed": campaign.seed, "runs": campaign.runs,
            "dispersed": [c for c, _ in dispersed], "readback": [READBACK + c for c, _ in dispersed],
            "metrics": [m.name for m in campaign.metrics],
            "criteria": {c.metric: {"min": c.min, "max": c.max} for c in campaign.criteria},
            "file": campaign.text}
    return pa.schema(fields, metadata={META_KEY: json.dumps(meta).encode()})


def write_part(folder: str | Path, row: Mapping[str, Any], table_schema) -> Path:
    """Write one run's row as ``parts/run-<index>.parquet`` (atomically)."""
    pa, pq = _pa()
    parts = Path(folder) / PARTS
    parts.mkdir(parents=True, exist_ok=True)
    path = parts / f"run-{int(row['index']):06d}.parquet"
    tmp = path.with_suffix(".tmp")
    clean = {f.name: row.get(f.name) for f in table_schema}
    pq.write_table(pa.Table.from_pylist([clean], schema=table_schema), tmp)
    os.replace(tmp, path)  # a reader never sees half a part
    return path


def finished(folder: str | Path) -> set[int]:
    """Indices of the runs already in the folder (parts and the merged table)."""
    folder = Path(folder)
    done = {int(p.stem.split("-")[1]) for p in (folder / PARTS).glob("run-*.parquet")}
    if (folder / TABLE).is_file():
        _, pq = _pa()
        done |= set(pq.read_table(folder / TABLE, columns=["index"]).column("index").to_pylist())
    return done


def merge(folder: str | Path, table_schema) -> Path:
    """Merge the merged table and every part into ``campaign.parquet``, sorted by index.

    A run present twice (rerun after a resume) keeps its newest row (the part).
    """
    pa, pq = _pa()
    folder = Path(folder)
    rows: dict[int, dict] = {}
    if (folder / TABLE).is_file():
        rows.update((r["index"], r) for r in pq.read_table(folder / TABLE).to_pylist())
    parts = sorted((folder / PARTS).glob("run-*.parquet"))
    for p in parts:
        rows.update((r["index"], r) for r in pq.read_table(p).to_pylist())
    table = pa.Table.from_pylist([_fit(rows[i], table_schema) for i in sorted(rows)], schema=table_schema)
    tmp = folder / (TABLE + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, folder / TABLE)
    for p in parts:  # only once the merged table holds them
        p.unlink()
    if (folder / PARTS).is_dir() and not any((folder / PARTS).iterdir()):
        (folder / PARTS).rmdir()
    return folder / TABLE


def _fit(row: Mapping[str, Any], table_schema) -> dict:
    return {f.name: row.get(f.name) for f in table_schema}


def read_table(path: str | Path) -> tuple[Any, dict]:
    """A campaign's table and its description.

    Parameters
    ----------
    path : str or Path
        ``campaign.parquet`` or the campaign's folder; unmerged parts
        (a campaign still running, or interrupted) are included.

    Returns
    -------
    table : pyarrow.Table
        One row per run, sorted by ``index``.
    meta : dict
        ``name``, ``system``, ``seed``, ``runs``, ``dispersed``, ``readback``,
        ``metrics``, ``criteria``, ``file`` (see ``docs/campaigns.md``).
    """
    pa, pq = _pa()
    path = Path(path)
    folder = path if path.is_dir() else path.parent
    pieces = ([folder / TABLE] if (folder / TABLE).is_file() else []) + sorted((folder / PARTS).glob("run-*.parquet"))
    if not pieces:
        raise CampaignError(f"{path}: no campaign table ({TABLE} or {PARTS}/) found")
    tables = [pq.read_table(p) for p in pieces]
    table = pa.concat_tables(tables, promote_options="default")
    import pyarrow.compute as pc

    table = table.take(pc.sort_indices(table, [("index", "ascending")]))
    meta = json.loads((tables[0].schema.metadata or {}).get(META_KEY, b"{}"))
    return table, meta


def rows_of(table) -> Iterable[dict]:
    """The table's rows as dicts."""
    return table.to_pylist()
