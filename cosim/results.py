"""Writing and reading run results: Parquet (or CSV) tables and ``summary.json``.

Per run, ``<out>/<case>.parquet`` holds columns ``time`` and ``<comp>.<var>``;
the run's metadata (scenario, case, FMU paths and GUIDs, fmpy version, wall time,
status) is stored as JSON under the key ``cosim`` of the Parquet schema metadata,
or, for CSV, in the sidecar ``<case>.meta.json``. ``<out>/summary.json`` lists every
run with its metrics. Every file is written atomically: into a temporary file in
the same directory, fsync'ed, then ``os.replace``'d over the target, so a reader
never sees half a file.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_path", "atomic_write", "write_run", "write_summary", "read_results", "run_metadata",
           "FORMATS", "META_KEY"]

FORMATS = ("parquet", "csv")
META_KEY = b"cosim"


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path`` to write; on success fsync it and rename it
    over ``path`` (readers see the old file or the new one, never half of one).

    For writers that take a file name (pyarrow, matplotlib); :func:`atomic_write`
    gives a file object instead.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; results are for sharing
    try:
        yield Path(tmp)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    with contextlib.suppress(OSError):  # make the rename itself durable
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb"):
    """Open a temporary file beside ``path``; on success fsync and rename it over ``path``.

    Parameters
    ----------
    path : path-like
        Final file name.
    mode : {"wb", "w"}
    """
    with atomic_path(path) as tmp, open(tmp, mode) as f:
        yield f


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def run_metadata(result) -> dict:
    """JSON-serialisable metadata of a RunResult."""
    return dict(result.info, name=result.name, status=result.status, error=result.error,
                steps=result.steps, wall_s=result.wall_s)


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name) or "run"


def write_run(result, out_dir, fmt: str = "parquet") -> Path:
    """Write one run's table (and metadata) to ``out_dir``; returns the table's path."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {FORMATS}, got {fmt!r}")
    out_dir = Path(out_dir)
    meta = run_metadata(result)
    stem = _safe(result.name)
    if fmt == "parquet":
        path = out_dir / f"{stem}.parquet"
        table = pa.Table.from_pandas(result.data, preserve_index=False)
        table = table.replace_schema_metadata(
            {**(table.schema.metadata or {}), META_KEY: json.dumps(meta).encode()})
        with atomic_write(path) as f:
            pq.write_table(table, f)
    else:
        path = out_dir / f"{stem}.csv"
        with atomic_write(path, "w") as f:
            result.data.to_csv(f, index=False, float_format="%.17g")
        with atomic_write(out_dir / f"{stem}.meta.json", "w") as f:
            json.dump(meta, f, indent=2)
    return path


def write_summary(results, out_dir, scenario: str, files=None) -> Path:
    """Write ``summary.json``: ``{"scenario", "runs": [entry, ...]}``.

    Each entry holds the run's name, status, steps, wall_s, error, file and, at the
    same level, its metrics (``{"name": ..., "t_acquire_s": ...}``), so that a run is
    one flat record. A metric named like one of those fields is kept as
    ``"metric.<name>"``.
    """
    runs = []
    for i, r in enumerate(results):
        entry = {"name": r.name, "status": r.status, "steps": r.steps,
                 "wall_s": r.wall_s, "error": r.error}
        if files:
            entry["file"] = Path(files[i]).name
        for k, v in r.metrics.items():
            entry[f"metric.{k}" if k in entry else k] = v
        runs.append(entry)
    path = Path(out_dir) / "summary.json"
    with atomic_write(path, "w") as f:
        json.dump({"scenario": scenario, "runs": runs}, f, indent=2, default=float)
    return path


def read_results(path):
    """Read a result table written by :func:`write_run`.

    Returns
    -------
    (pandas.DataFrame, dict)
        The table and its metadata ({} when there is none).
    """
    import pandas as pd
    import pyarrow.parquet as pq
    path = Path(path)
    if path.suffix == ".parquet":
        table = pq.read_table(path)
        raw = (table.schema.metadata or {}).get(META_KEY)
        return table.to_pandas(), (json.loads(raw) if raw else {})
    df = pd.read_csv(path)
    side = path.with_suffix(".meta.json")
    return df, (json.loads(side.read_text()) if side.is_file() else {})
