"""Fleets: the same diagnosis over many axes, its results keyed by content, and the drift of their physics.

- :mod:`.manifest` — the manifest (CSV, one item per line) and its items;
- :mod:`.store` — the items' content keys and the result store (one file per
  item, written atomically);
- :mod:`.table` — the row of one item and the Parquet/CSV tables;
- :mod:`.drift` — drift against an axis's own history and against the fleet,
  and the flags with their causes;
- :mod:`.simulate` — the truth of a simulated fleet (spread, degradations).

The job that runs a fleet on Dask is :func:`drivefreq.jobs.fleet_run`
(``drivefreq fleet``); Dask and pyarrow are the optional extra
``drivefreq[fleet]`` and are imported only by the functions that need them.
"""

from .drift import CAUSES, DEFAULT_MARGIN, DRIFT_PARAMETERS, AxisDrift, FleetDrift, FleetPoint, Move, fleet_drift
from .manifest import FleetItem, Manifest, read_manifest
from .store import ResultStore, item_key
from .table import ID_COLUMNS, result_columns, table_columns, write_tables

__all__ = [
    "FleetItem",
    "Manifest",
    "read_manifest",
    "ResultStore",
    "item_key",
    "ID_COLUMNS",
    "result_columns",
    "table_columns",
    "write_tables",
    "fleet_drift",
    "FleetDrift",
    "AxisDrift",
    "FleetPoint",
    "Move",
    "DRIFT_PARAMETERS",
    "DEFAULT_MARGIN",
    "CAUSES",
]
