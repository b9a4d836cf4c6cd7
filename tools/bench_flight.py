"""The flight inverse alone: the code before its speed-up (``tests/flight_reference.py``) against today's, in one run.

Two workloads, each timed old and new interleaved, ``--repeats`` rounds, best and median per round:

* compile — every inverse one cold compile of ``tasks/sort_three.yaml`` asks for (one worker, no cache,
  recorded from the compile itself; ``feasible_only``, the planners' question)
* random  — seeded random releases of the paper's cell mapped to goals and inverted in full (every root, with
  the limits it breaks: what ``cell plan`` reports for a goal out of reach)

Each workload's answers are compared too: the same roots in the same order, ``u`` to the last bit (or the
largest difference), the same violations.

    .venv/bin/python tools/bench_flight.py [--repeats 5] [--random 150]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def compile_workload(job: Path) -> list[tuple]:
    """The (goal, d, gravity, box, samples, feasible_only) of every inverse a cold one-worker compile computes."""
    import cell.model.flight as flight
    from cell.task.compile.compiler import CompileOptions, compile_job
    from cell.task.compile.job import load_job

    calls, inner = [], flight._flight_inverse

    def record(goal, d, gravity, box, samples=4000, feasible_only=False):
        calls.append((np.array(goal, float), d, gravity, box, samples, feasible_only))
        return inner(goal, d, gravity, box, samples, feasible_only)

    flight._flight_inverse, flight._memo = record, type(flight._memo)()
    try:
        compile_job(load_job(job), CompileOptions(workers=1))
    finally:
        flight._flight_inverse = inner
    return calls


def random_workload(n: int, seed: int = 11) -> list[tuple]:
    """Goals of seeded random releases of the paper's cell, inverted in full (all roots)."""
    from conftest import hand_model

    from cell.model import flight_map

    model, rng, calls = hand_model(), np.random.default_rng(seed), []
    for _ in range(n):
        u = np.array([rng.uniform(-1.5, 1.5), rng.uniform(0.5, 12.5), rng.uniform(0.1, 0.3), rng.uniform(0.03, 1.9)])
        calls.append((flight_map(u, model.d, model.gravity), model.d, model.gravity, model.box, 4000, False))
    return calls


def run(inverse, calls) -> tuple[float, list]:
    t0 = time.perf_counter()
    out = [inverse(*c) for c in calls]
    return time.perf_counter() - t0, out


def agreement(old: list, new: list) -> str:
    worst, same_set = 0.0, True
    for a, b in zip(old, new):
        if len(a) != len(b) or any(x.violations != y.violations or x.revolutions != y.revolutions for x, y in zip(a, b)):
            same_set = False
            continue
        for x, y in zip(a, b):
            worst = max(worst, float(np.max(np.abs(x.u - y.u))))
    roots = sum(map(len, old))
    if not same_set:
        return f"DIFFERENT roots or violations ({roots} roots)"
    return f"same {roots} roots, order and violations; |Δu| max {worst:.1e}" + (" (bit for bit)" if worst == 0 else "")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--random", type=int, default=150, help="random goals of the second workload")
    ap.add_argument("--job", type=Path, default=ROOT / "tasks" / "sort_three.yaml")
    args = ap.parse_args(argv)

    import flight_reference

    from cell.model import flight

    workloads = {"compile": compile_workload(args.job), "random": random_workload(args.random)}
    print(f"{'workload':<9} {'calls':>5} {'old best':>9} {'new best':>9} {'ratio':>6} {'old med':>8} {'new med':>8} "
          f"{'ratio':>6}  per call old → new")
    for name, calls in workloads.items():
        old_t, new_t = [], []
        for _ in range(args.repeats):  # interleaved: a busy moment slows both
            t, old = run(flight_reference._flight_inverse, calls)
            old_t.append(t)
            t, new = run(flight._flight_inverse, calls)
            new_t.append(t)
        bo, bn, mo, mn = min(old_t), min(new_t), statistics.median(old_t), statistics.median(new_t)
        print(f"{name:<9} {len(calls):>5} {bo:>8.3f}s {bn:>8.3f}s {bo / bn:>5.2f}× {mo:>7.3f}s {mn:>7.3f}s {mo / mn:>5.2f}×"
              f"  {bo / len(calls) * 1e3:.2f} → {bn / len(calls) * 1e3:.2f} ms")
        print(f"{'':<9} agreement: {agreement(old, new)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
