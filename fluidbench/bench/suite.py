"""The suite: problems x presets x queries x runs, into a result folder.

:func:`run_suite` hands the suite's jobs to an executor (:mod:`fluidbench.bench.executor`: by default each run in a fresh
forked worker process, sequentially; ``--jobs N`` local workers or a Dask cluster) and appends every finished row to
a :class:`fluidbench.bench.store.RunStore` (DIR/runs.jsonl, so a killed suite resumes). :class:`SuiteRun` is what
``fluidbench run`` does; :func:`session` records a session of work in a folder's meta.json (also used by the
dynamic episodes).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from fluidbench.bench.executor import Executor, ProcessExecutor
from fluidbench.bench.jobs import Job, Row, SuiteConfig, jobs, row_key
from fluidbench.bench.provenance import load_average, now, provenance
from fluidbench.bench.store import RunStore, merged_files
from fluidbench.planning.registry import Preset
from fluidbench.world.problem import Problem


def run_suite(
    problems: Sequence[Problem],
    presets: Sequence[Preset],
    config: SuiteConfig = SuiteConfig(),
    on_row: Callable[[Row], None] | None = None,
    *,
    executor: Executor | None = None,
    store: RunStore | None = None,
    on_start: Callable[[Job], None] | None = None,
) -> list[Row]:
    """Run the suite's jobs (those not already in ``store``) and return their rows (with paths) in job order.

    executor: how runs execute (default: :class:`fluidbench.bench.executor.ProcessExecutor` with one worker: runs in
    forked processes, ``config.process_per``, sequentially). store: each finished row is appended (flushed, fsynced) before on_row sees
    it; jobs whose key the store already holds are skipped.
    """
    todo = list(jobs(problems, presets, config))
    if store is not None:
        done = store.keys()
        todo = [job for job in todo if job.key(config.suite) not in done]
    own = executor is None
    executor = ProcessExecutor() if own else executor
    order = {job.key(config.suite): i for i, job in enumerate(todo)}
    rows: list[Row] = []
    try:
        for row in executor.run(todo, config, on_start=on_start):
            if store is not None:
                store.append(row)
            rows.append(row)
            if on_row is not None:
                on_row(row)
    finally:
        if own:
            executor.close()
    rows.sort(key=lambda r: order.get(row_key(r), len(order)))
    return rows


# ------------------------------------------------------------------------------------------------ into a folder
class SuiteRun:
    """A suite run into a result folder (what ``fluidbench run`` does), in two steps so that bad input is found
    before anything is written:

    ``prepare(out, problems, presets, config, resume=..., force=..., command=...)`` checks the folder (RunStore.open:
    resume compatibility, unfinished suites) and raises InputError; nothing is created. ``execute(executor)`` then
    writes meta.json, runs the missing jobs (each row appended to runs.jsonl), and writes the final tables.
    """

    def __init__(self, out: Any, problems: Sequence[Problem], presets: Sequence[Preset], config: SuiteConfig,
                 store: RunStore, meta: dict[str, Any]) -> None:
        self.out, self.problems, self.presets, self.config = out, list(problems), list(presets), config
        self.store, self.meta = store, meta
        self.keys = [job.key(config.suite) for job in jobs(self.problems, self.presets, config)]
        done = store.keys()
        self.stored = sum(1 for key in self.keys if key in done)

    @classmethod
    def prepare(cls, out: Any, problems: Sequence[Problem], presets: Sequence[Preset], config: SuiteConfig, *,
                resume: bool = False, force: bool = False, command: Sequence[str] | str | None = None) -> SuiteRun:
        """Check inputs and the folder; InputError (nothing written) if they do not fit together."""
        meta = folder_meta(problems, presets, {**dataclasses.asdict(config), "grace_s": config.grace}, command)
        store = RunStore.open(out, meta, resume=resume, force=force)
        return cls(out, problems, presets, config, store, meta)

    @property
    def total(self) -> int:
        """Runs in this suite."""
        return len(self.keys)

    def execute(self, executor: Executor | None = None, on_row: Callable[[Row], None] | None = None,
                on_start: Callable[[Job], None] | None = None) -> Any:
        """Run the missing jobs into the folder; returns the final runs DataFrame (every stored run once)."""
        with session(self.meta, self.store, executor, count_column="status") as meta:
            run_suite(self.problems, self.presets, self.config, on_row, executor=executor, store=self.store,
                      on_start=on_start)
        runs, _ = self.store.finish(meta, order=self.keys)
        return runs


def folder_meta(problems: Sequence[Problem], presets: Sequence[Preset], settings: dict[str, Any],
                command: Sequence[str] | str | None) -> dict[str, Any]:
    """The provenance of a result folder: versions, host, file hashes, ``settings``, and the file of every problem
    and preset by name (what RunStore.open checks on resume)."""
    files = [p.source for p in problems if p.source] + [p.path for p in presets]
    meta = provenance(files, command=command)
    meta["settings"] = settings
    hashes = meta["files"]

    def entry(path: Any) -> dict[str, Any]:
        path = str(Path(path).resolve()) if path else None
        return {"file": path, "sha256": hashes.get(path)}

    meta["problems"] = {p.name: entry(p.source) for p in problems}
    meta["presets"] = {p.name: entry(p.path) for p in presets}
    return meta


@contextlib.contextmanager
def session(meta: dict[str, Any], store: RunStore, executor: Any = None,
            count_column: str = "status") -> Iterator[dict[str, Any]]:
    """One session of work into a result folder: merges the stored provenance (resume), records the session
    (start, executor, load), starts the store, and on exit records its end (meta.json keeps ``finished`` null while
    the work may be incomplete). After a normal exit ``meta`` holds ``finished``, ``runs_stored`` and the counts of
    ``count_column``: pass it to ``store.finish``."""
    old = store.old_meta if store.resume else None
    record = {k: meta.get(k) for k in ("started", "command", "git_sha", "git_dirty", "host", "cpu", "load_average")}
    if executor is not None and hasattr(executor, "describe"):
        meta["executor"] = record["executor"] = executor.describe()
    if old is not None:
        meta["files"] = merged_files(old, meta)
        for kind in ("problems", "presets"):
            meta[kind] = {**old.get(kind, {}), **meta.get(kind, {})}
        meta["sessions"] = list(old.get("sessions", [])) + [record]
    else:
        meta["sessions"] = [record]
    store.start(meta)
    try:
        yield meta
    finally:
        record["finished"] = now()
        record["load_average_after"] = load_average()
        record["runs_stored"] = len(store)
        store.write_meta(meta)  # "finished" stays null: the suite may be incomplete
    meta["finished"] = record["finished"]
    counts: dict[str, int] = {}
    for row in store.rows():
        counts[str(row.get(count_column))] = counts.get(str(row.get(count_column)), 0) + 1
    meta["runs_stored"], meta[f"{count_column}_counts"] = len(store), dict(sorted(counts.items()))
