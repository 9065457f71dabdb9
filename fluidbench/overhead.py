"""``python -m fluidbench.overhead``: what the harness costs per run beyond the planner's own solve.

Prints the medians of :func:`fluidbench.executor.measure_overhead` (bookkeeping, metrics, strict re-check screened and
FCL-only, simplification, worker process cost, round trip, server start) for one preset on one problem's first query.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from fluidbench.executor import measure_overhead

ROWS = (
    ("bookkeeping_s", "bookkeeping: timing + row + JSON-lines append with fsync"),
    ("timing_s", "  timing wrapper (perf_counter, process_time, check counter)"),
    ("row_s", "  row assembly (incl. the path as a list)"),
    ("append_s", "  append to runs.jsonl (encode, write, fsync)"),
    ("encode_s", "    of which encoding the row as JSON"),
    ("metrics_s", "path metrics (metrics.path_metrics)"),
    ("clearance_min_s", "  of which clearance_min (FCL distance on the resampled path)"),
    ("recheck_s", "strict re-check, screened (recheck_s)"),
    ("recheck_fcl_s", "strict re-check with FCL on every state (for comparison)"),
    ("simplify_s", "shared simplification stage (simplify_s)"),
    ("process_s", "fresh process per run: fork + reap (process_s)"),
    ("process_spawn_s", "  fork() to the run's first statement"),
    ("process_exit_s", "  the run's last statement to waitpid() returning"),
    ("round_trip_s", "caller <-> worker round trip beyond process_s"),
    ("server_start_s", "worker server start, once per worker (imports, kernels)"),
    ("in_process_time_s", "planner time_s in a warm long-lived process"),
    ("fresh_process_time_s", "planner time_s in a fresh forked process"),
)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fluidbench.overhead", description=__doc__.splitlines()[0])
    parser.add_argument("--problem", help="problem file (default problems/paper_walls.toml)")
    parser.add_argument("--planner", default="rrtconnect", help="preset (default rrtconnect)")
    parser.add_argument("--runs", type=int, default=20, help="runs measured (default 20)")
    parser.add_argument("--store-dir", help="folder for the append measurement (its file system matters; "
                        "default: the system's temporary folder)")
    args = parser.parse_args(argv)
    m = measure_overhead(args.problem, args.planner, args.runs, args.store_dir)
    print(f"harness overhead per run: {m['preset']} on {m['problem']} / {m['query']}, median of {m['runs']} runs "
          f"({m['states']:.0f} strict re-check states per path)")
    for key, label in ROWS:
        print(f"  {label:62s} {m[key] * 1e3:9.3f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
