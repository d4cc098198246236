"""The job behind ``drivefreq fleet``: the same diagnosis over every item of a manifest, on Dask distributed.

Each item (one line of the manifest, :mod:`drivefreq.fleet.manifest`) is the
job a user runs by hand (:func:`analyse_item`): the FRF of each recording
(:func:`drivefreq.jobs.frf_to_file`) — or the FRF files as given — then the
comparison with the axis's model (:func:`drivefreq.jobs.compare_model`),
one step (``refine=False``): the row holds the axis's own model fitted and
the top suggestion, so that every item of a fleet and every date of an
axis are the same model's parameters, and a new effect shows as a
suggestion that earns its place (the drift's "new effect").
:func:`fleet_run` runs the items on a Dask cluster — an embedded local one
on this machine's cores, or an existing one at ``scheduler`` — and then
assembles the table (Parquet and CSV), finds the drift
(:func:`drivefreq.fleet.fleet_drift`) and writes the fleet report.

Faults:

- every finished item is written at once, atomically, under ``out``, keyed by
  its content (:mod:`drivefreq.fleet.store`), by the worker that analysed
  it: a rerun skips what is done, and nothing finished is lost if the
  client stops;
- a worker that dies loses only the item it was analysing: the scheduler
  runs it again elsewhere; an item whose worker dies on every attempt
  (1 + Dask's ``distributed.scheduler.allowed-failures``, 3 on the embedded
  cluster, :data:`EMBEDDED_CLUSTER_CONFIG`) becomes an error row;
- a bad file, a bad manifest line or a failed fit is an error row with its
  one-line message and never stops the batch.

The client holds at most ``window`` items in flight (submitted, not yet
collected) and reads the manifest line by line, so its memory does not grow
with the number of items.
"""

from __future__ import annotations

import contextlib
import csv
import logging
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import _validate as v
from .._files import check_output_path
from .._version import __version__
from ..errors import DrivefreqError, ParameterError
from ..fleet import (
    DEFAULT_MARGIN,
    FleetDrift,
    FleetItem,
    ResultStore,
    fleet_drift,
    item_key,
    read_manifest,
    result_columns,
    write_tables,
)
from .axes import axis_model, resolve_axis
from .comparison import compare_model, read_frf_files
from .frf import frf_to_file

__all__ = [
    "analyse_item",
    "fleet_item",
    "fleet_run",
    "FleetJob",
    "INSTALL_HINT",
    "DEFAULT_MARGIN",
    "EMBEDDED_CLUSTER_CONFIG",
]

#: What installs the fleet's optional dependencies.
INSTALL_HINT = "pip install 'drivefreq[fleet]'"
_INDEX_COLUMNS = ("line", "robot", "axis", "date", "file", "kind", "key")
#: How long to try to reach a scheduler given by its address.
_CONNECT_TIMEOUT = "20s"
#: The Dask settings of the embedded local cluster, whatever the user's Dask configuration says (a cluster
#: given by ``scheduler`` keeps its own): an item whose worker dies while analysing it is run again, up to
#: ``allowed-failures`` more times (Dask's default, 3, written out) before it becomes an error row — an item
#: that kills every worker it runs on (out of memory, a crash in a library) costs 4 worker restarts and never
#: stops the batch; a worker is sent its next item only when it has finished the last
#: (``worker-saturation`` 1.0, the number of its threads), so a worker that dies takes only the item it was
#: analysing with it; no statistical profiler in the workers (it samples the running item's stack every 10 ms
#: for the dashboard, which the embedded cluster does not start).
EMBEDDED_CLUSTER_CONFIG = {
    "distributed.scheduler.allowed-failures": 3,
    "distributed.scheduler.worker-saturation": 1.0,
    "distributed.worker.profile.enabled": False,
}


def _require_fleet_extra() -> Any:
    """The ``distributed`` module; a ParameterError saying what installs it when it (or pyarrow) is missing."""
    try:
        import distributed
        import pyarrow  # noqa: F401  (the table)
    except ImportError as exc:
        raise ParameterError(
            f"drivefreq fleet needs Dask distributed and pyarrow ({exc.name} is not installed); "
            f"install them with: {INSTALL_HINT}"
        ) from None
    return distributed


def analyse_item(item: FleetItem, *, key: str, store: ResultStore, workers: int | None = None) -> dict[str, Any]:
    """The analysis of one good item, as a user runs it by hand: FRF(s), then the comparison with the axis's model.

    A recording's FRF is written to the store (:meth:`ResultStore.frf_path`).
    *workers*: threads refitting the diagnosis's candidates at once (default
    one per core, :func:`drivefreq.analysis.diagnose_fit`). Returns the
    result to store: ``status``, ``error``, ``results`` (the table's result
    columns, :func:`drivefreq.fleet.result_columns`) and ``units``.

    Raises
    ------
    DrivefreqError
        Whatever the jobs raise for a bad file, a bad option or a failed fit.
    """
    axis = resolve_axis(item.axis, axes_file=item.axes_file)
    if item.kind == "frf":
        frfs = read_frf_files(item.files)
    else:
        frfs = [
            frf_to_file(
                path, out=store.frf_path(key, i), input=item.input, output=item.output, **item.options
            ).result.frf
            for i, path in enumerate(item.files)
        ]
    # one step: the fit and its top suggestion
    comparison = compare_model(frfs, axis_model(axis), refine=False, workers=workers)
    columns, units = result_columns(comparison.fit, comparison.diagnosis)
    return {"status": "ok", "error": "", "results": columns, "units": units}


def _error(message: str) -> dict[str, Any]:
    return {"status": "error", "error": message, "results": {}, "units": {}}


def fleet_item(item: FleetItem, key: str, root: str, redo: bool = False, workers: int | None = None) -> dict[str, Any]:
    """The work of one item on a worker: analyse it unless its result is stored, store the result atomically.

    Never raises for a bad item: a :class:`~drivefreq.errors.DrivefreqError`
    (bad file, bad option, failed fit) or an unexpected error becomes an
    error result with a one-line message. With *redo*, a stored error
    result is analysed again. *workers* as for :func:`analyse_item`:
    :func:`fleet_run` gives 1, since its cluster already runs one item per
    core. Returns ``{"key", "status", "computed", "seconds"}``.
    """
    store = ResultStore(root)
    done = store.get(key)
    if done is not None and not (redo and done.get("status") == "error"):
        return {"key": key, "status": done["status"], "computed": False, "seconds": 0.0}
    store.log("start", key, line=item.line)
    t0 = time.perf_counter()
    try:
        result = analyse_item(item, key=key, store=store, workers=workers)
    except DrivefreqError as exc:
        result = _error(str(exc))
    except Exception as exc:  # a bug in the analysis: in the row, in one line; the batch goes on
        result = _error(f"internal error: {type(exc).__name__}: {exc}")
    seconds = time.perf_counter() - t0
    result["results"] = {**result["results"], "seconds": seconds, "drivefreq_version": __version__}
    store.put(key, result)
    store.log("end", key, status=result["status"], seconds=f"{seconds:.3f}")
    return {"key": key, "status": result["status"], "computed": True, "seconds": seconds}


@dataclass(frozen=True, kw_only=True, eq=False)
class FleetJob:
    """What :func:`fleet_run` did.

    Attributes
    ----------
    out : Path
        The results folder.
    parquet, csv : Path
        The tables.
    report : Path or None
        The fleet report, if written.
    n_items : int
        Lines of the manifest (items).
    n_computed, n_skipped : int
        Items analysed in this run; items whose result was stored already.
    n_errors : int
        Error rows of the table.
    workers : int
        Worker threads of the cluster (0: every item was done, no cluster was started).
    seconds : float
        Wall time of the run (analysis, table, drift, report).
    compute_seconds : float
        Time the workers spent in the analyses of this run.
    drift : FleetDrift
    """

    out: Path
    parquet: Path
    csv: Path
    report: Path | None
    n_items: int
    n_computed: int
    n_skipped: int
    n_errors: int
    workers: int
    seconds: float
    compute_seconds: float
    drift: FleetDrift

    def lines(self) -> list[str]:
        """What ``drivefreq fleet`` prints: the counts, the files, one line per flagged axis."""
        where = f"on {self.workers} workers" if self.workers else "no cluster needed"
        out = [
            f"fleet: {self.n_items} items — {self.n_computed} analysed, {self.n_skipped} done before; "
            f"{self.n_errors} error rows; {where}, {self.seconds:.1f} s",
            f"wrote {self.parquet} and {self.csv} ({self.n_items} rows)",
        ]
        d = self.drift
        out.append(f"drift (margin {d.margin:g}σ): {len(d.flagged)} of {d.n_axes} axes flagged")
        out += [f"  {line}" for line in d.lines()]
        if self.report is not None:
            out.append(f"wrote {self.report}")
        return out


@contextlib.contextmanager
def _client(distributed: Any, scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """A client of the cluster at *scheduler*, or of an embedded local cluster (loopback only) of *workers*."""
    if scheduler:
        try:
            client = distributed.Client(scheduler, timeout=_CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ParameterError(
                f"scheduler={scheduler!r}: cannot connect to a Dask scheduler there ({exc})", parameter="scheduler"
            ) from None
        with client:
            yield client
        return
    import dask

    n = (
        workers
        if workers is not None
        else len(os.sched_getaffinity(0))
        if hasattr(os, "sched_getaffinity")
        else (os.cpu_count() or 1)
    )
    with (
        dask.config.set(EMBEDDED_CLUSTER_CONFIG),
        distributed.LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.ERROR,
            # no dashboard; the scheduler's HTTP server (health checks) on a free
            # loopback port, not on 8787, which another cluster here may hold
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        yield client


def _analyse_all(
    connect: Callable[[], Any],
    distributed: Any,
    items: Any,
    store: ResultStore,
    index: Any,
    *,
    window: int | None,
    redo: bool,
    progress: Callable[[int, int], None] | None,
    total: int,
) -> dict[str, float]:
    """Submit the items in a bounded window, collect them as they complete; returns the counts.

    The cluster is reached (*connect*) at the first item to analyse: a rerun
    with every item done starts none.
    """
    counts = {"computed": 0, "skipped": 0, "compute_seconds": 0.0, "workers": 0}
    client = pending = None
    in_flight: dict[Any, FleetItem] = {}
    keys_in_flight: set[str] = set()
    done = 0

    def collect(future: Any) -> None:
        nonlocal done
        in_flight.pop(future)
        key = future.key.removeprefix("drivefreq-fleet-")
        keys_in_flight.discard(key)
        try:
            summary = future.result()
        except distributed.KilledWorker as exc:  # the item killed every worker it ran on: an error row
            store.put(
                key,
                _error(
                    f"the worker analysing this item died on each of its {exc.allowed_failures + 1} "
                    "attempts (the cluster's distributed.scheduler.allowed-failures is "
                    f"{exc.allowed_failures}): the analysis kills its process (out of memory, a "
                    "crash in a library); the workers' logs say more"
                ),
            )
        except Exception as exc:  # the cluster gave up on the item otherwise: an error row
            store.put(key, _error(f"the analysis did not finish on the cluster: {type(exc).__name__}: {exc}"))
        else:  # analysed in this run (if a retry found the result stored, an earlier attempt of this run wrote it)
            counts["compute_seconds"] += summary["seconds"]
        counts["computed"] += 1
        future.release()
        done += 1
        if progress is not None:
            progress(done, total)

    for item in items:
        key, problem = item_key(item, version=__version__)
        index.writerow([item.line, item.robot, item.axis, item.date, item.file_text, item.kind, key])
        if key in keys_in_flight:
            continue  # the same content twice in the manifest: one analysis, two rows
        stored = store.get(key)
        if stored is not None and not (redo and stored.get("status") == "error"):
            counts["skipped"] += 1
            done += 1
            continue
        if problem:
            store.put(key, _error(problem))
            counts["computed"] += 1
            done += 1
            continue
        if client is None or pending is None or window is None:  # the first item to analyse: all three set here
            client = connect()
            counts["workers"] = sum(client.nthreads().values()) or 1
            window = window or 4 * int(counts["workers"])
            pending = distributed.as_completed(with_results=False)
        # the last argument is fleet_item's workers (positional: Client.submit has a keyword of that name):
        # one item per worker thread already, so its candidates are refitted one after another
        future = client.submit(
            fleet_item, item, key, str(store.root), redo, 1, key=f"drivefreq-fleet-{key}", pure=False, retries=1
        )
        in_flight[future] = item
        keys_in_flight.add(key)
        pending.add(future)
        while len(in_flight) >= window:
            collect(next(pending))
    while in_flight and pending is not None:  # (pending is set whenever an item was submitted)
        collect(next(pending))
    return counts


def _table_rows(index_path: Path, store: ResultStore) -> Iterator[dict[str, Any]]:
    """The table's rows: the ids of each manifest line (the index) with its stored result."""
    with index_path.open(newline="", encoding="utf-8") as fh:
        for rec in csv.DictReader(fh):
            result = store.get(rec["key"]) or _error("no result: the run was interrupted before this item")
            yield {
                **rec,
                "line": int(rec["line"]),
                "status": result["status"],
                "error": result["error"],
                **result["results"],
                "units": result.get("units", {}),
            }


def fleet_run(
    manifest: str | Path,
    *,
    out: str | Path,
    scheduler: str | None = None,
    workers: int | None = None,
    margin: float = DEFAULT_MARGIN,
    redo_errors: bool = False,
    window: int | None = None,
    report: bool = True,
    command: str = "",
    progress: Callable[[int, int], None] | None = None,
) -> FleetJob:
    """Analyse every item of *manifest* on Dask, assemble the table, find the drift, write the fleet report.

    Parameters
    ----------
    manifest : path
        The manifest (:mod:`drivefreq.fleet.manifest`).
    out : path
        The results folder (created if missing; its parent must exist):
        the store, ``fleet.parquet``, ``fleet.csv``, ``fleet.html``.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``); its
        workers must import this drivefreq and read the manifest's files and
        *out* at the same paths. Default: an embedded local cluster.
    workers : int, optional
        Worker processes of the embedded cluster (one thread each); default
        this machine's cores.
    margin : float
        Drift margin (:func:`drivefreq.fleet.fleet_drift`).
    redo_errors : bool
        Analyse the items whose stored result is an error again.
    window : int, optional
        Items in flight at most (default 4 per worker thread).
    report : bool
        Write ``fleet.html``.
    command : str
        The command line, for the report's provenance.
    progress : callable, optional
        ``progress(done, total)`` over the items.

    Raises
    ------
    ParameterError
        Dask or pyarrow missing (the message says what installs them), a
        bad *out*, *workers* or *margin*, an unreachable *scheduler*.
    DataError
        An unreadable manifest or a bad header (bad lines are error rows).
    """
    t0 = time.perf_counter()
    margin = v.positive("margin", margin)
    if workers is not None:
        v.positive_int("workers", workers, minimum=1)
    if window is not None:
        v.positive_int("window", window, minimum=1)
    distributed = _require_fleet_extra()
    items = read_manifest(manifest)
    store = ResultStore(out)
    root = store.root
    paths = {
        name: check_output_path(root / name, inputs=[manifest]) for name in ("fleet.parquet", "fleet.csv", "fleet.html")
    }
    total = sum(1 for _ in items) if progress is not None else 0
    index_path = root / "log" / "index.csv"
    partial = index_path.with_suffix(".csv.partial")
    with contextlib.ExitStack() as stack, partial.open("w", newline="", encoding="utf-8") as fh:
        index = csv.writer(fh)
        index.writerow(_INDEX_COLUMNS)
        counts = _analyse_all(
            lambda: stack.enter_context(_client(distributed, scheduler, workers)),
            distributed,
            items,
            store,
            index,
            window=window,
            redo=redo_errors,
            progress=progress,
            total=total,
        )
    os.replace(partial, index_path)
    n_items = write_tables(
        lambda: _table_rows(index_path, store), parquet=paths["fleet.parquet"], csv_path=paths["fleet.csv"]
    )
    rows, units = _read_table(paths["fleet.parquet"])
    drift = fleet_drift(rows, margin=margin, units=units)
    written = None
    if report:
        from ..report import write_fleet_report

        written = write_fleet_report(
            paths["fleet.html"],
            drift,
            _shown_rows(rows, drift),
            n_rows=len(rows),
            units=units,
            command=command,
            manifest=manifest,
        )
    return FleetJob(
        out=root,
        parquet=paths["fleet.parquet"],
        csv=paths["fleet.csv"],
        report=written,
        n_items=n_items,
        n_computed=int(counts["computed"]),
        n_skipped=int(counts["skipped"]),
        n_errors=drift.n_errors,
        workers=int(counts["workers"]),
        seconds=time.perf_counter() - t0,
        compute_seconds=float(counts["compute_seconds"]),
        drift=drift,
    )


def _read_table(path: Path) -> tuple[list[dict[str, Any]], dict[str, str]]:
    """The rows of a fleet table (Parquet) and its parameters' units."""
    import json

    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = table.schema.metadata or {}
    return table.to_pylist(), json.loads(meta.get(b"drivefreq.units", b"{}"))


def _shown_rows(rows: Sequence[dict[str, Any]], drift: FleetDrift) -> list[dict[str, Any]]:
    """The rows the report's table shows first: the flagged axes', then the error rows, then the others."""
    flagged = {(a.robot, a.axis) for a in drift.flagged}

    def rank(row: dict[str, Any]) -> tuple[int, str, str, str]:
        first = 0 if (row["robot"], row["axis"]) in flagged else 1 if row["status"] != "ok" else 2
        return (first, str(row["robot"]), str(row["axis"]), str(row["date"]))

    return sorted(rows, key=rank)
