"""The run store: a folder that keeps every finished run, one file per run, written atomically.

Layout of a store folder::

    runs/<run id>.parquet   one per finished or failed run: its targets table, with the run's record
                            (status, error, metrics, scenario) as JSON in the Parquet metadata
    .lock                   held (flock) by the one campaign writing to the store

A run file is written to a temporary file beside it and moved into place with ``os.replace``, so a
run is either wholly stored or absent, whenever the process is killed. A run's id is a content hash
of its scenario (:func:`~forage.campaign.spec.run_id`), so a store can hold the runs of several
campaigns without mixing them: a campaign reads back only the ids it plans.
"""

from __future__ import annotations

import fcntl
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .. import __version__
from ..engine.jit import source_fingerprint
from ..errors import ConfigError, ResultError
from .spec import content_id

RECORD_KEY = b"forage.run"
RUN_SUFFIX = ".parquet"
TEMP_SUFFIX = ".tmp"
_UMASK = os.umask(0)  # read it (mkstemp makes files private; stored files follow the umask)
os.umask(_UMASK)


@dataclass
class RunRecord:
    """What the store keeps of one run.

    Attributes:
        run_id: the content hash of ``scenario``.
        scenario: the resolved scenario as a plain dict.
        status: "ok" or "failed".
        error: for a failed run, ``"ExceptionType: message"``; else None.
        metrics: the run's :data:`~forage.campaign.tables.RUN_METRICS` (empty if failed).
        targets: the run's targets table (``Result.targets``; empty if failed).
    """

    run_id: str
    scenario: dict[str, Any]
    status: str
    error: str | None = None
    metrics: dict[str, Any] = field(default_factory=dict)
    targets: pd.DataFrame = field(default_factory=pd.DataFrame)


def atomic_write(path: Path, write: Callable[[BinaryIO], object]) -> None:
    """Write ``path`` through a synced temporary file in its folder and ``os.replace``: the file is
    either wholly written or left as it was. Raises ResultError if the folder cannot be written."""
    try:
        handle, temporary = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.name}.", suffix=TEMP_SUFFIX
        )
    except OSError as exc:
        raise ResultError(f"cannot write to {path.parent}: {exc.strerror or exc}") from None
    try:
        os.fchmod(handle, 0o666 & ~_UMASK)
        with os.fdopen(handle, "wb") as stream:
            write(stream)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except OSError as exc:
        Path(temporary).unlink(missing_ok=True)
        raise ResultError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _read_parquet(path: Path) -> pa.Table:
    """One small Parquet file, read in this thread (a few times faster than ``pq.read_table``)."""
    with pq.ParquetFile(path) as parquet:
        return parquet.read(use_threads=False)


class RunStore:
    """A store folder (see the module docstring). Open it with :meth:`open` to write."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.runs_folder = self.folder / "runs"
        self.is_open = False

    @contextmanager
    def open(self) -> Iterator[RunStore]:
        """Create the folder if needed, take its lock and clear temporary files left by a killed
        campaign; nothing more if this store is open already. Raises ConfigError if the folder
        cannot be used or another campaign holds it."""
        if self.is_open:
            yield self
            return
        if self.folder.exists() and not self.folder.is_dir():
            raise ConfigError(f"{self.folder}: exists and is not a folder")
        try:
            self.runs_folder.mkdir(parents=True, exist_ok=True)
            lock = (self.folder / ".lock").open("a+")
        except OSError as exc:
            raise ConfigError(
                f"cannot use {self.folder} as a campaign store: {exc.strerror or exc}"
            ) from None
        with lock:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise ConfigError(f"{self.folder} is in use by another campaign") from None
            for folder in (self.folder, self.runs_folder):
                for leftover in folder.glob(f".*{TEMP_SUFFIX}"):
                    leftover.unlink(missing_ok=True)
            self.is_open = True
            try:
                yield self
            finally:
                self.is_open = False

    def stored_ids(self) -> set[str]:
        """Ids of every run in the store."""
        if not self.runs_folder.is_dir():
            return set()
        return {
            p.name[: -len(RUN_SUFFIX)]
            for p in self.runs_folder.iterdir()
            if p.name.endswith(RUN_SUFFIX)
        }

    def path(self, run_id: str) -> Path:
        return self.runs_folder / f"{run_id}{RUN_SUFFIX}"

    def write(self, record: RunRecord) -> None:
        """Store one run atomically (replacing an earlier record of the same run)."""
        table = pa.Table.from_pandas(record.targets, preserve_index=False)
        header = {
            "run_id": record.run_id,
            "status": record.status,
            "error": record.error,
            "metrics": record.metrics,
            "scenario": record.scenario,
            "engine": source_fingerprint(),
            "forage_version": __version__,
        }
        table = table.replace_schema_metadata(
            {**(table.schema.metadata or {}), RECORD_KEY: json.dumps(header).encode()}
        )
        atomic_write(self.path(record.run_id), lambda stream: pq.write_table(table, stream))

    def status(self, run_id: str) -> str:
        """The stored status of a run ("ok" or "failed"), reading only the file's metadata."""
        schema = self._load(run_id, pq.read_schema)
        return str(self._header(schema.metadata, run_id)["status"])

    def read(self, run_id: str) -> RunRecord:
        """The stored record of a run. Raises ResultError if its file is damaged."""
        table = self._load(run_id, _read_parquet)
        header = self._header(table.schema.metadata, run_id)
        return RunRecord(
            run_id=run_id,
            scenario=header["scenario"],
            status=header["status"],
            error=header["error"],
            metrics=header["metrics"],
            targets=table.to_pandas(),
        )

    def _load(self, run_id: str, reader: Callable[[Path], Any]) -> Any:
        path = self.path(run_id)
        try:
            return reader(path)
        except Exception as exc:  # pyarrow raises its own families for damaged files
            raise ResultError(
                f"{path}: damaged run file ({exc}); delete it to run it again"
            ) from None

    def _header(self, metadata: dict[bytes, bytes] | None, run_id: str) -> dict[str, Any]:
        path = self.path(run_id)
        try:
            header = json.loads((metadata or {})[RECORD_KEY])
            content = content_id(header["scenario"], header["engine"])
        except (KeyError, TypeError, ValueError):
            raise ResultError(f"{path}: not a forage run file; delete it to run it again") from None
        if header.get("run_id") != run_id or content != run_id:
            raise ResultError(
                f"{path}: its scenario does not match its name; delete it to run it again"
            )
        return header  # type: ignore[no-any-return]
