"""The append-only run store of a result folder: DIR/runs.jsonl (one JSON row per finished run) and resume.

Every finished run is appended as one line (the full row; the path packed as base64 float64, exact), written to the
file (unbuffered: in the kernel) before the next run starts, so a suite killed at any moment (even ``kill -9`` of
its process group) loses at most the runs in progress. The file is fsynced at most every FSYNC_INTERVAL_S and when
the store closes (group commit: a per-row fsync cost ~3 ms a run on this machine's disk, more than the rest of the
harness), so a crash of the machine itself loses at most the last second of runs. A torn last line (the kill came mid-write) is ignored and cut off on resume, and that run is done again.

Layout of DIR: runs.jsonl (the store), meta.json (provenance, written when the suite starts and again when it ends;
``finished`` is null while it runs), and at the end runs.parquet / runs.csv (one row per run, no paths),
paths.parquet (the paths) and summary.md. The final table holds every run in the store exactly once (key: suite,
problem, query, preset, run; the first stored row of a key wins).

Resume (:meth:`RunStore.open` with resume=True) refuses, unless forced, when a problem or preset file that both the
stored results and the new command use has changed (SHA-256 differs), or when a setting that changes results
(budget, seed, strict re-check factor, simplification time, metric step) differs. Without resume, a folder that holds
an unfinished suite is refused (so a forgotten ``--resume`` cannot discard results) unless forced; a finished one is
replaced only by the same suite (same settings, problems, presets and files: a repeat) unless forced. When a suite
replaces an old one, the old tables and every file derived from them (DERIVED: figures, summaries, claims, exported
logs and databases) are deleted first, so nothing in the folder describes runs it no longer holds.
An --out that cannot be written (a read-only file system, /proc) is refused before anything runs.
"""

from __future__ import annotations

import base64
import json
import math
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fluidbench.bench.jobs import KEY_COLUMNS, Key, Row, row_key
from fluidbench.world.errors import InputError

RUNS = "runs.jsonl"
META = "meta.json"
OUTPUTS = ("runs.parquet", "runs.csv", "paths.parquet", "summary.md")
DERIVED = ("figures", "summary*.md", "claims.*", "*.log", "*.db")
"""Files (globs) in a result folder derived from its run table by report, plot, claims and export."""
FSYNC_INTERVAL_S = 1.0
"""runs.jsonl is fsynced when this long has passed since its last fsync (and on close), s."""
RESULT_SETTINGS = ("budget_s", "seed", "strict_factor", "simplify_time_s", "metric_step_rad", "recheck_band_m")
"""SuiteConfig fields a resumed suite must share with the stored one (they change the numbers)."""


def _json_default(value: Any) -> Any:
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _pack_path(path: Any) -> Any:
    """A path as {"f8": base64 of its little-endian float64 bytes, "shape": [n, dof]}: exact and ~15x faster to
    encode than JSON numbers (a 360-waypoint path: 0.08 ms instead of 1.1 ms)."""
    if path is None:
        return None
    try:
        array = np.asarray(path, dtype="<f8")
    except (TypeError, ValueError):
        return path  # not a rectangular array of numbers: stored as it is
    if array.ndim != 2:
        return path
    return {"f8": base64.b64encode(array.tobytes()).decode("ascii"), "shape": list(array.shape)}


def _unpack_path(value: Any) -> Any:
    if isinstance(value, dict) and "f8" in value:
        array = np.frombuffer(base64.b64decode(value["f8"]), dtype="<f8").reshape(value["shape"])
        return array.tolist()
    return value


def encode_row(row: Row) -> str:
    """One row as one JSON line (NaN and infinities as JSON's NaN / Infinity, which json reads back exactly; the path
    packed by _pack_path)."""
    if "path" in row:
        row = {**row, "path": _pack_path(row["path"])}
    return json.dumps(row, default=_json_default, separators=(",", ":")) + "\n"


def decode_row(line: bytes | str, key: Callable[[Row], Any] = row_key) -> Row:
    """The row of one runs.jsonl line (ValueError if it is not one; ``key`` must find its key columns)."""
    row = json.loads(line)
    if not isinstance(row, dict):
        raise ValueError("not a JSON object")
    key(row)
    if "path" in row:
        row["path"] = _unpack_path(row["path"])
    return row


def read_rows(path: Path, key: Callable[[Row], Any] = row_key) -> tuple[list[Row], int]:
    """The rows of a runs.jsonl and the byte length of its good prefix (a torn or garbled tail line is left out)."""
    rows: list[Row] = []
    good = 0
    with open(path, "rb") as handle:
        data = handle.read()
    offset = 0
    for line in data.splitlines(keepends=True):
        end = offset + len(line)
        if line.endswith(b"\n"):
            try:
                row = decode_row(line, key)
            except (ValueError, KeyError, TypeError):
                row = None
            if row is not None:
                rows.append(row)
                good = end
            elif end == len(data):
                pass  # a garbled last line: dropped like a torn one
            else:
                good = end  # a garbled line inside the file: skipped (its run will be done again)
        offset = end
    return rows, good


class RunStore:
    """A result folder's run store. Create with :meth:`open` (checks only), then :meth:`start`, :meth:`append`
    each row, and :meth:`finish`.

    Subclasses store other row kinds (episodes: :class:`fluidbench.bench.episodes.EpisodeStore`) by overriding the class
    attributes (store file, final outputs, settings a resume must share), :meth:`key` and :meth:`write_tables`.
    """

    RUNS_FILE = RUNS
    OUTPUTS: tuple[str, ...] = OUTPUTS
    RESULT_SETTINGS: tuple[str, ...] = RESULT_SETTINGS

    @staticmethod
    def key(row: Row) -> Any:
        """A row's identity (the first stored row of a key wins)."""
        return row_key(row)

    def __init__(self, directory: Path, rows: list[Row], good_bytes: int, old_meta: dict[str, Any] | None,
                 resume: bool) -> None:
        self.directory = Path(directory)
        self.path = self.directory / self.RUNS_FILE
        self.resume = resume
        self.old_meta = old_meta
        self._rows: list[Row] = []
        self._keys: set[Any] = set()
        for row in rows if resume else []:
            if self.key(row) not in self._keys:  # the first stored row of a key wins
                self._keys.add(self.key(row))
                self._rows.append(row)
        self._good = good_bytes
        self._handle = None
        self._synced = 0.0  # time.monotonic() of the last fsync

    # ------------------------------------------------------------------------------------------- opening
    @classmethod
    def open(cls, directory: str | Path, meta: dict[str, Any], *, resume: bool = False, force: bool = False) -> RunStore:
        """Check a result folder for a new suite (``meta``: its provenance, with ``files`` and ``settings``).

        Raises InputError (exit status 2) before anything is written when resuming would mix results from changed
        inputs or settings, or when a fresh start would discard an unfinished suite (unless ``force``).
        """
        directory = Path(directory)
        runs, meta_path = directory / cls.RUNS_FILE, directory / META
        if directory.exists() and not directory.is_dir():
            raise InputError(directory, "--out", "exists and is not a folder")
        check_writable(directory)
        old_meta = None
        if meta_path.is_file():
            try:
                old_meta = json.loads(meta_path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as error:
                if not force:
                    raise InputError(meta_path, "meta", f"unreadable ({error}); use --force to ignore it") from None
        rows, good = read_rows(runs, cls.key) if runs.is_file() else ([], 0)
        if resume and rows and not force:
            if old_meta is None:
                raise InputError(meta_path, "files", "no provenance for the stored runs, so their inputs cannot be "
                                 "checked; use --force to resume anyway")
            _check_compatible(meta_path, old_meta, meta, cls.RESULT_SETTINGS)
        if not resume and rows and not force and old_meta is not None and not old_meta.get("finished"):
            raise InputError(directory, "--out", f"holds an unfinished suite ({len(rows)} runs stored): pass "
                             "--resume to complete it, or --force to discard it")
        if not resume and rows and not force and old_meta is None:
            raise InputError(directory, "--out", f"holds {len(rows)} stored runs without meta.json: pass --resume "
                             "--force to keep them, or --force to discard them")
        if not resume and not force and old_meta is not None and old_meta.get("finished"):
            change = _suite_change(old_meta, meta)
            if change:
                raise InputError(directory, "--out", f"holds a finished suite with other settings ({change}): use "
                                 "another --out, or --force to replace it (its figures, summaries and exports are "
                                 "deleted)")
        return cls(directory, rows, good, old_meta, resume)

    def keys(self) -> set[Key]:
        """Keys of the runs already stored."""
        return set(self._keys)

    def __len__(self) -> int:
        return len(self._keys)

    # ------------------------------------------------------------------------------------------- writing
    def start(self, meta: dict[str, Any]) -> None:
        """Create the folder, cut off a torn tail (resume) or start an empty store, and write meta.json."""
        self.directory.mkdir(parents=True, exist_ok=True)
        if self.resume and self.path.exists():
            with open(self.path, "r+b") as handle:
                handle.truncate(self._good)
                handle.flush()
                os.fsync(handle.fileno())
        else:
            for name in self.OUTPUTS:
                (self.directory / name).unlink(missing_ok=True)
            if self.old_meta is not None:  # a suite is replaced: what was derived from it goes too
                remove_derived(self.directory)
            with open(self.path, "wb") as handle:
                os.fsync(handle.fileno())
        self._handle = open(self.path, "ab", buffering=0)
        _fsync_dir(self.directory)  # the file's directory entry is durable too
        self.write_meta(meta)

    def append(self, row: Row) -> None:
        """Append one finished row: in the file before returning (fsynced every FSYNC_INTERVAL_S)."""
        if self._handle is None:
            raise RuntimeError("RunStore.start() first")
        self._handle.write(encode_row(row).encode("utf-8"))
        if time.monotonic() - self._synced >= FSYNC_INTERVAL_S:
            os.fsync(self._handle.fileno())
            self._synced = time.monotonic()
        key = self.key(row)
        if key not in self._keys:
            self._keys.add(key)
            self._rows.append(row)

    def rows(self) -> list[Row]:
        """Every stored run once (first row of a key), in store order."""
        return list(self._rows)

    def write_meta(self, meta: dict[str, Any]) -> None:
        """meta.json, written atomically (temp file, fsync, rename)."""
        self.directory.mkdir(parents=True, exist_ok=True)
        tmp = self.directory / (META + ".tmp")
        with open(tmp, "w", encoding="utf-8") as handle:
            handle.write(json.dumps(_clean(meta), indent=2, default=_json_default) + "\n")
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, self.directory / META)
        _fsync_dir(self.directory)

    def close(self) -> None:
        """fsync and close runs.jsonl."""
        if self._handle is not None:
            os.fsync(self._handle.fileno())
            self._handle.close()
            self._handle = None

    def finish(self, meta: dict[str, Any], order: Sequence[Any] = ()) -> tuple[Any, Any]:
        """Write the final tables and meta.json from the store (:meth:`write_tables`); returns its frames.

        Rows are in ``order`` (the suite's job order) first, any other stored runs after them in store order.
        """
        self.close()
        rank = {key: i for i, key in enumerate(order)}
        rows = sorted(self._rows, key=lambda r: rank.get(self.key(r), len(rank)))
        return self.write_tables(rows, _clean(meta))

    def write_tables(self, rows: list[Row], meta: dict[str, Any]) -> tuple[Any, Any]:
        """runs.parquet, runs.csv, paths.parquet and meta.json; returns the (runs, paths) frames."""
        from fluidbench.bench.results import paths_frame, to_frame, write_results

        runs, paths = to_frame(rows), paths_frame(rows)
        write_results(runs, self.directory, meta, paths)
        return runs, paths


def check_writable(directory: Path) -> None:
    """InputError unless ``directory`` exists as a writable folder or can be created (probed in its nearest existing
    ancestor with a temporary folder that is removed at once: nothing is left behind)."""
    ancestor = directory
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    try:
        probe = tempfile.mkdtemp(prefix=".fluidbench-probe-", dir=ancestor)
    except OSError as error:
        raise InputError(directory, "--out", f"cannot write in {ancestor}: {error.strerror or error}") from None
    os.rmdir(probe)


def remove_derived(directory: Path) -> list[Path]:
    """Delete the DERIVED files of a result folder; returns what was deleted."""
    gone = sorted({path for pattern in DERIVED for path in Path(directory).glob(pattern)})
    for path in gone:
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink()
    return gone


def _suite_change(old: dict[str, Any], new: dict[str, Any]) -> str:
    """What makes the new suite another one than the stored one ('' when it repeats it): a setting, the problem or
    preset set, or a file's hash."""
    old_set, new_set = old.get("settings", {}), new.get("settings", {})
    for name in sorted(set(old_set) | set(new_set)):
        if old_set.get(name) != new_set.get(name):
            return f"{name} {old_set.get(name)!r} -> {new_set.get(name)!r}"
    for kind in ("problems", "presets"):
        was, now = sorted(old.get(kind, {})), sorted(new.get(kind, {}))
        if was != now:
            return f"{kind} {', '.join(was) or 'none'} -> {', '.join(now) or 'none'}"
        for name in was:
            if old[kind][name].get("sha256") != new[kind][name].get("sha256"):
                return f"{kind[:-1]} {name!r} changed"
    return ""


def resume_hint(directory: Path, fallback: str) -> str:
    """How to complete an interrupted folder: its recorded command (meta.json) plus ``--resume`` when it is a
    fluidbench command, else ``fallback``; markdown code."""
    command = None
    try:
        command = json.loads((directory / META).read_text(encoding="utf-8")).get("command")
    except (OSError, ValueError, AttributeError):
        pass
    return f"`{command} --resume`" if isinstance(command, str) and command.startswith("fluidbench ") else fallback


def finished_result_dir(directory: str | Path) -> Path:
    """A result folder whose suite has finished (it has runs.parquet); InputError (exit 2) otherwise.

    An interrupted folder (runs.jsonl but no runs.parquet) is named as such, with the command that completes it.
    """
    directory = Path(directory)
    if (directory / "runs.parquet").is_file():
        return directory
    if (directory / RUNS).is_file():
        rows, _ = read_rows(directory / RUNS)
        how = resume_hint(directory, f"`fluidbench run ... --out {directory} --resume` (Python: resume=True)")
        raise InputError(directory, "DIR", f"interrupted: {len(rows)} runs stored, no final table; run {how} to "
                                           "complete it")
    raise InputError(directory, "DIR", "not a result folder (no runs.parquet; run `fluidbench run --out DIR` first)")


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def merged_files(old_meta: dict[str, Any] | None, meta: dict[str, Any]) -> dict[str, str]:
    """File hashes of the stored results and of the new command together (the new hash wins if forced)."""
    files = dict((old_meta or {}).get("files", {}))
    files.update(meta.get("files", {}))
    return files


def _check_compatible(meta_path: Path, old: dict[str, Any], new: dict[str, Any],
                      settings: Sequence[str] = RESULT_SETTINGS) -> None:
    old_files, new_files = old.get("files", {}), new.get("files", {})
    for name in sorted(set(old_files) & set(new_files)):
        if old_files[name] != new_files[name]:
            raise InputError(meta_path, f"files[{name}]", f"changed since the stored runs (sha256 {old_files[name][:12]} "
                             f"-> {new_files[name][:12]}): use another --out, or --force to mix the results")
    for kind in ("problems", "presets"):  # the same name from another (or a moved) file
        old_named, new_named = old.get(kind, {}), new.get(kind, {})
        for name in sorted(set(old_named) & set(new_named)):
            was, now = old_named[name].get("sha256"), new_named[name].get("sha256")
            if was and now and was != now:
                raise InputError(meta_path, f"{kind}[{name}]", f"{kind[:-1]} {name!r} changed since the stored runs "
                                 f"(sha256 {was[:12]} -> {now[:12]}, now from {new_named[name].get('file')}): use "
                                 "another --out, or --force to mix the results")
    old_set, new_set = old.get("settings", {}), new.get("settings", {})
    for name in settings:
        if name in old_set and name in new_set and old_set[name] != new_set[name]:
            raise InputError(meta_path, f"settings.{name}", f"the stored runs used {old_set[name]!r}, this command "
                             f"{new_set[name]!r}: use another --out, or --force to mix the results")


def _clean(value: Any) -> Any:
    """meta with NaN/inf replaced by None (strict JSON)."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


__all__ = ["RunStore", "RUNS", "META", "KEY_COLUMNS", "encode_row", "decode_row", "read_rows", "merged_files",
           "finished_result_dir", "check_writable", "remove_derived", "DERIVED"]
