"""Benchmark `cell sweep` (issue 7): throughput in runs per minute with 1 and 2 local Dask workers.

Run: ``python tools/bench_sweep.py [--job tasks/sort_three.yaml] [--samples 24] [--seed 0]`` (~2–3 min on 2 cores).

The peer is the same samples run one after another in this process (no Dask):
each row prints its runs/min and its ratio to that serial loop. The job is
compiled once (timed apart: a sweep pays it once, whatever its size), and the
cluster's start-up is timed apart from the map, so the throughput is the
steady state a long sweep sees (start-up includes the workers' imports). With
two workers on two cores the ideal ratio is 2; what is lost is the client's
share of a core (scheduling, results) and the machine's other load. Every
sample runs on one BLAS thread in both (cell.blas), so the peers are alike
and their verdicts and errors agree bit for bit.
"""

from __future__ import annotations

import argparse
import io
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _warm() -> None:
    import cell.run.orchestrate  # noqa: F401  (pulls in cell.sim, pybullet, cell.plan, cvxpy, clarabel)
    import cell.sweep.sample  # noqa: F401


def main() -> int:
    from cell.plan import reset_caches
    from cell.sweep import DEFAULT_RANGES, draw
    from cell.sweep.campaign import _client, _map
    from cell.sweep.sample import run_sample
    from cell.task.compile.compiler import compile_job
    from cell.task.compile.job import load_job

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--job", default=str(ROOT / "tasks" / "sort_three.yaml"))
    ap.add_argument("--samples", type=int, default=24)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    job = load_job(args.job)
    t = time.perf_counter()
    reset_caches()
    compiled = compile_job(job)
    print(f"{job.name}: compiled once in {time.perf_counter() - t:.1f} s; {args.samples} samples per row")
    params = draw(DEFAULT_RANGES, args.samples, args.seed)

    t = time.perf_counter()
    serial = [run_sample(i, p, args.seed, job, compiled) for i, p in enumerate(params)]
    serial_s = time.perf_counter() - t
    rate0 = len(serial) / serial_s * 60
    print(f"{'how':<24} {'start [s]':>9} {'map [s]':>8} {'runs/min':>9} {'× serial':>9} {'passed':>7}")
    print(f"{'serial, this process':<24} {0.0:9.1f} {serial_s:8.1f} {rate0:9.1f} {1.0:9.2f} {sum(r['success'] for r in serial):>4}/{len(serial)}")
    for workers in (1, 2):
        t = time.perf_counter()
        client, cluster = _client(None, workers)
        client.run(_warm)  # the workers' imports (pybullet, cvxpy, cell): paid once per worker, counted as start-up
        start_s = time.perf_counter() - t
        try:
            t = time.perf_counter()
            results, _ = _map(client, job, compiled, params, args.seed, io.StringIO(), lambda *a, **k: None)
            map_s = time.perf_counter() - t
        finally:
            client.close()
            cluster.close()
        rate = len(results) / map_s * 60
        print(f"{f'Dask, {workers} worker(s)':<24} {start_s:9.1f} {map_s:8.1f} {rate:9.1f} {rate / rate0:9.2f} "
              f"{sum(r['success'] for r in results):>4}/{len(results)}")
    strip = lambda r: {k: v for k, v in r.items() if k != "wall_time_s"}  # noqa: E731
    same = sum(strip(a) == strip(b) for a, b in zip(serial, sorted(results, key=lambda r: r["index"])))
    print(f"samples identical to the serial loop's (verdicts, errors, trials): {same}/{len(serial)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
