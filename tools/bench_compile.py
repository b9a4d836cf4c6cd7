"""Benchmark the authoring loop (issue 14): the code before the issue and this checkout, side by side.

Run: ``python tools/bench_compile.py [--base ../i14-base] [--repeats 3] [--big-repeats 1] [--no-big] [--only GROUP...]
[--kernels] [--agreement]`` (~13 min on a shared 2-core machine with the defaults, ~7 of them the base's 27-block compile;
``--no-big`` skips that job).

The peer is the code before issue 14, checked out as a git worktree of the base commit with its own venv::

    git worktree add ../i14-base base-before-wave1
    (cd ../i14-base && python3 -m venv .venv && .venv/bin/pip install -e ".[test,bench]")

Every measurement runs in a fresh process of the checkout's own interpreter (``tools/_bench_compile_worker.py``
or the ``cell`` command itself), old and new interleaved, repeated, the median kept; the table gives both
absolute times, the ratio old / new and the issue's target. The machine is shared: the load average and how
busy both cores were (``/proc/stat``), and how much of that was this benchmark, are printed at the end.

Targets (issue 14)
------------------
compile sort_three   ``compile_job`` of ``tasks/sort_three.yaml`` after the imports, caches cold (``reset_caches``),
                     the default two scoring workers                                         ≥ 10×
compile 27 blocks    the same for the 27-block job of ``tools/bench_run.py`` (its generated floor cell)   ≥ 10×
cell run sort_three  ``cell run tasks/sort_three.yaml`` as a user runs it (images on), wall    ≥ 2×
warm plan            ``plan_convex`` of the paper's goal and the benchmark goals (``tests/data/base_agreement.json``,
                     those of ``tools/bench_plan.py``), warm: per goal the fastest of 5 calls after a warm-up,
                     the median over goals                                                   ≥ 3×
cell plan            a fresh ``cell plan --goal 0 0.4 150 0 --json``, wall                   ≥ 3×
cell validate        a fresh ``cell validate parts/block.yaml``, wall                         ≥ 5×
                     Both with the mesh cache warm (the block's mesh read before, as on every run after the first),
                     each followed by a row with it cold (a cache of its own per run: the mesh parsed by trimesh).

The compile rows are followed by their CPU time (the process and the scoring workers it forks), which the other
processes of a shared machine disturb less than the wall time.

``--kernels`` adds the alternatives for the clearance kernel (``tools/_bench_kernels.py``; numba, shapely,
coal and python-fcl are measured when installed: ``pip install -e ".[kernels]"``); ``--agreement`` the
largest differences of plans, windows and compiles from the base's record (``tools/agreement.py``).

Measured 2026-12-17 19:11–19:31 UTC (defaults: ``--repeats 3 --big-repeats 1``; both cores 100 % busy, 73 % of it other
engineers' processes, load average 4.0–8.4; base 45e6b1d, new e5d01da)
------------------------------------------------------------------------------------------------------------
compile sort_three, cold 26.9 → 4.85 s (5.5×; CPU 14.7 → 2.4 s, 6.1×); from the cache, unchanged 32.9 ms; after
pallet_C moved 1 mm 4.12 s; compile 27 blocks 486 → 66.8 s (7.3×; CPU 261 → 34.9 s, 7.5×); cell run 40.2 → 17.0 s
(2.4×; 13.0 s with a warm compile cache); warm plan 150 → 88.9 ms (1.7×, per goal 0.9–2.2×); fresh cell plan
4.22 → 3.22 s (1.3×); cell validate 3.35 → 2.25 s (1.5×). Every compile identical to the base's (ẏ, windows,
targets; margins to 3e-15), plan objectives to 7e-16. What is left: in a compile the ẏ probes (the certified
sweep's rounds, the flight inverse and its bounded scalar searches) and Clarabel's own iterations, none of them
above a fifth of the time; in a warm plan Clarabel's solve (~35 %) and the SQP polish (~30 %); in a fresh
``cell plan`` and ``cell validate`` the imports of trimesh (which imports scipy.spatial, scipy.optimize and
scipy.ndimage eagerly) and pydantic, and the mesh's loading.
A second run at 19:48 (``--only compile warm fresh validate``; load 3.0–4.2, 67 % others; new 25c2aaf): compile
sort_three 23.4 → 5.46 s (4.3×), warm plan 91.8 → 42.6 ms (2.2×, per goal 1.2–3.1×), cell plan 3.16 → 3.10 s
(1.0×; by hand just after, 3 each: 3.3–3.5 → 2.4–2.55 s, 1.4×), cell validate 3.88 → 1.96 s (2.0×). On this
machine the ratios move by ±30 % from run to run with the other engineers' load.
Wave 4 (2026-12-17, new 1254f23: window edges bisected from the neighbouring nests' edges, throws solved ahead on
the workers): ``--only big --big-repeats 1`` at 22:19 (6 % others, load 1.1): compile 27 blocks 109 → 14.6 s (7.5×;
CPU 158 → 22.0 s, 7.2×), every ẏ, window and target the same (margins to 4e-11); ``--only compile --repeats 3
--agreement`` at 22:22 (38 % others): compile sort_three 10.3 → 1.94 s (5.3×; CPU 11.1 → 1.93 s, 5.7×), agreement
within every tolerance (windows 0, ẏ 0, margins 2e-9). The base's 27-block compile is its own copy of the job
(the base's layout schema has no conveyor buffer; the compile does not read it).

Start-up, 2026-12-17 22:30 UTC (``--only warm fresh validate --repeats 5``; both cores 63 % busy, 10 % others, load
1.2–1.4; base 45e6b1d, new 7f48932: the mesh cache, SLSQP/Brent/brentq without scipy.optimize, the LP without
scipy.sparse): warm plan 65.7 → 35.7 ms (1.8×, per goal 1.6–2.0×, objectives to 7e-16); cell plan 1.28 → 0.523 s
(2.5×; mesh cache cold 1.31 → 1.12 s, 1.2×); cell validate 1.77 → 0.401 s (4.4×; cold 1.74 → 1.02 s, 1.7×). On the
busy machine an hour before (60 % others): cell plan 1.74–1.81 → 0.57–0.59 s (3.1×), validate 1.76–1.83 → 0.38 s
(4.7–4.8×). Both checkouts read their modules' cached bytecode (``__pycache__``); a first run after an edit, or
under ``PYTHONDONTWRITEBYTECODE`` with no cache yet, compiles every module it imports (the base more of them).
What is left of a fresh ``cell plan``: imports 0.25 s (numpy, pydantic and pydantic-core, clarabel), loading the cell
0.11 s (the layout's schema built on first use ~35 ms, its YAML ~15 ms, the layout's geometry checks), the plan
0.05 s; of ``cell validate``: numpy and pydantic, the part schema; of a warm plan: Clarabel's 12 LP solves per goal
(~40 %) and the SLSQP polish (~30 %).

Start-up, 2026-12-17 23:03 UTC (``--only fresh validate --repeats 5``; both cores 97 % busy, 47 % others, load
1.3–2.1; base 45e6b1d, new 11a9f15; both checkouts' bytecode now written by the benchmark itself): cell plan 1.58 →
0.456 s (3.5×; mesh cache cold 1.58 → 1.05 s), cell validate 1.58 → 0.279 s (5.7×; cold 1.59 → 0.863 s). What
went: importlib.metadata (pydantic's plugin loader, with the plugins off), numpy.ma (np.unique on the plan path),
the layout's models when validating a part, the other commands' modules and parsers, and the reach check's release
grid rebuilt per nest (9.7 → 3.8 ms a nest). Halfway (d927ea9: without the last two; 15 % others, load 1.1):
plan 1.38 → 0.473 s (2.9×), validate 1.61 → 0.343 s (4.7×).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))


class Machine:
    """How busy the two cores were between start and stop, and how much of it was this benchmark's children."""

    def __init__(self):
        self.loads = []
        self.t0, self.cpu0 = time.time(), self._cpu()
        self.kids0 = self._kids()

    @staticmethod
    def _cpu():
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
        idle = v[3] + v[4]
        return sum(v) - idle, sum(v)

    @staticmethod
    def _kids():
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime

    def sample(self):
        self.loads.append(os.getloadavg()[0])

    def summary(self) -> str:
        busy0, all0 = self.cpu0
        busy1, all1 = self._cpu()
        frac = (busy1 - busy0) / max(all1 - all0, 1)
        wall = time.time() - self.t0
        ours = (self._kids() - self.kids0) / (wall * (os.cpu_count() or 1))
        loads = sorted(self.loads) or [float("nan")]
        return (f"machine: {os.cpu_count()} cores; both cores {frac:.0%} busy over the {wall / 60:.1f} min of the run, "
                f"{ours:.0%} of them this benchmark and {max(frac - ours, 0):.0%} others; 1-min load average "
                f"{loads[0]:.2f}–{loads[-1]:.2f} (median {statistics.median(loads):.2f})")


def worker(checkout: Path, *args) -> dict:
    py = checkout / ".venv" / "bin" / "python"
    out = subprocess.run([str(py), str(ROOT / "tools" / "_bench_compile_worker.py"), *map(str, args)], cwd=checkout,
                         capture_output=True, text=True, env={**os.environ, "PYTHONPATH": ""})
    if out.returncode != 0:
        raise RuntimeError(f"{checkout.name}: {' '.join(map(str, args))} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def wall(checkout: Path, *args, ok=(0, 1), cache_dir: Path | None = None) -> float:
    """Wall time of ``cell *args`` run by the checkout's console script (its compile cache in ``cache_dir``)."""
    env = dict(os.environ, **({"CELL_CACHE_DIR": str(cache_dir)} if cache_dir is not None else {}))
    t = time.perf_counter()
    out = subprocess.run([str(checkout / ".venv" / "bin" / "cell"), *map(str, args)], cwd=checkout,
                         capture_output=True, text=True, env=env)
    seconds = time.perf_counter() - t
    if out.returncode not in ok:
        raise RuntimeError(f"{checkout.name}: cell {' '.join(map(str, args))} exited {out.returncode}:\n{out.stderr[-2000:]}")
    return seconds


def interleaved(machine: Machine, repeats: int, old, new) -> tuple[list, list]:
    """old() and new() alternately, ``repeats`` times each (old first on even rounds, new first on odd)."""
    a, b = [], []
    for i in range(repeats):
        for which in ((old, a), (new, b)) if i % 2 == 0 else ((new, b), (old, a)):
            machine.sample()
            which[1].append(which[0]())
    return a, b


def compare_compiles(old: dict, new: dict) -> str:
    """How two compiles of one job differ: throws, targets, the largest |Δẏ|, |Δ window edge|, |Δ margin|."""
    same_targets = old["target"] == new["target"]
    pairs = [(a, b) for a, b in zip(old["ydot"], new["ydot"]) if a is not None and b is not None]
    dy = max((abs(a - b) for a, b in pairs), default=0.0)
    dw = max((abs(x - y) for wa, wb in zip(old["windows"], new["windows"]) if len(wa) == len(wb)
              for a, b in zip(wa, wb) for x, y in zip(a, b)), default=0.0)
    counts = sum(len(wa) != len(wb) for wa, wb in zip(old["windows"], new["windows"]))
    dm = max((abs(a - b) for a, b in zip(old["margin"], new["margin"]) if a is not None and b is not None), default=0.0)
    thrown = [sum(v is not None for v in r["ydot"]) for r in (old, new)]
    return (f"throws with a ẏ {thrown[0]} | {thrown[1]} of {len(old['ydot'])}, targets {'same' if same_targets else 'DIFFERENT'}, "
            f"max |Δẏ| {dy:.1e} m/s, max |Δ window edge| {dw:.1e} m/s ({counts} goals with other window counts), "
            f"max |Δ margin| {dm:.1e}")


def row(name: str, old: list[float], new: list[float], target: float | None, unit: str = "s") -> dict:
    """A line of the table: medians, their ratio, the target (None: no target; ``old`` the base's cold row)."""
    o, n = statistics.median(old), statistics.median(new)
    return {"name": name, "old": o, "new": n, "ratio": o / n, "target": target, "unit": unit,
            "spread": (min(old), max(old), min(new), max(new)), "n": (len(old), len(new))}


def show(rows: list[dict]) -> None:
    print(f"\n{'target':<28}{'base':>10}{'new':>10}{'ratio':>8}{'goal':>7}  holds   (min–max base | new, repeats)")
    for r in rows:
        scale, unit = (1e3, "ms") if r["unit"] == "ms" else (1.0, "s")
        lo_o, hi_o, lo_n, hi_n = (v * scale for v in r["spread"])
        goal = f"{r['target']:>6.0f}×" if r["target"] else f"{'':>7}"
        holds = ("yes" if r["ratio"] >= r["target"] else "NO") if r["target"] else "—"
        print(f"{r['name']:<28}{r['old'] * scale:>7.3g} {unit:<2}{r['new'] * scale:>7.3g} {unit:<2}"
              f"{r['ratio']:>7.1f}×{goal}  {holds:<6}"
              f"  ({lo_o:.3g}–{hi_o:.3g} | {lo_n:.3g}–{hi_n:.3g} {unit}, {r['n'][0]}|{r['n'][1]}×)")


GROUPS = ("compile", "cache", "big", "run", "warm", "fresh", "validate")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, default=ROOT.parent / "i14-base", help="checkout of the base commit (with .venv)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--big-repeats", type=int, default=1, help="repeats of the 27-block compile")
    ap.add_argument("--no-big", action="store_true", help="skip the 27-block compile")
    ap.add_argument("--kernels", action="store_true", help="measure the clearance kernel's alternatives")
    ap.add_argument("--agreement", action="store_true", help="compare plans, windows and compiles with the base's record")
    ap.add_argument("--only", nargs="+", choices=GROUPS, default=GROUPS, metavar="GROUP",
                    help=f"measure these groups of rows only (of {', '.join(GROUPS)}; default all)")
    args = ap.parse_args(argv)
    want = set(args.only) - ({"big"} if args.no_big else set())
    base, new = args.base.resolve(), ROOT
    for c in (base, new):
        if not (c / ".venv" / "bin" / "python").exists():
            ap.error(f"{c} has no .venv (see the docstring)")
        # each checkout's bytecode written, as an install writes it: under PYTHONDONTWRITEBYTECODE a checkout without
        # its __pycache__ compiles every module of cell at each start (~0.1 s of a fresh command), the other not
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        subprocess.run([str(c / ".venv" / "bin" / "python"), "-m", "compileall", "-q", str(c / "cell")], env=env,
                       check=True, stdout=subprocess.DEVNULL)
    base_head = subprocess.run(["git", "-C", str(base), "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    new_head = subprocess.run(["git", "-C", str(new), "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    print(f"bench_compile: base {base} ({base_head}) vs new {new} ({new_head}); {args.repeats} repeats, interleaved")
    machine = Machine()
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="bench_compile_"))
    try:
        job = "tasks/sort_three.yaml"
        runs = tmp / "runs"  # the compile cache of the new checkout's commands
        if want & {"compile", "cache"}:
            o, n = interleaved(machine, args.repeats, lambda: worker(base, "compile", job), lambda: worker(new, "compile", job))
            rows.append(row("compile sort_three (cold)", [r["compile_s"] for r in o], [r["compile_s"] for r in n], 10))
            rows.append(row("  (its CPU time)", [r["cpu_s"] for r in o], [r["cpu_s"] for r in n], None))
            base_cold = [r["compile_s"] for r in o]
            print(f"compile sort_three: {compare_compiles(o[0], n[0])}; imports before it "
                  f"{statistics.median(r['import_s'] for r in o):.2f} | {statistics.median(r['import_s'] for r in n):.2f} s", flush=True)
        if "cache" in want:
            cache = tmp / "cache"
            worker(new, "compile_cached", job, cache)  # fills it
            warm = [worker(new, "compile_cached", job, cache) for _ in range(args.repeats)]
            assert all(r["cached"] for r in warm)
            rows.append(row("  cache warm (unchanged)", base_cold, [r["compile_s"] for r in warm], None, "ms"))
            moved = []
            for i in range(args.repeats):
                shutil.copytree(ROOT, tmp / f"project{i}", ignore=shutil.ignore_patterns(".venv", ".git", ".cell-cache", "*.mcap"))
                moved.append(worker(new, "recompile_moved", tmp / f"project{i}", tmp / f"cache{i}"))
            assert not any(r["moved_cached"] for r in moved)
            rows.append(row("  pallet_C moved 1 mm", base_cold, [r["moved_s"] for r in moved], None))
        if "big" in want:
            import bench_run
            from bench_run import floor_cell, write_project

            big = write_project(tmp / "sort_27", 27, floor_cell(27))
            # the base's own copy, from its own layout and parts (its schema predates the conveyor's buffer, which the
            # compile does not read: the floor cell and its flights are the same)
            ours, bench_run.ROOT = bench_run.ROOT, base
            try:
                big_base = write_project(tmp / "sort_27_base", 27, floor_cell(27))
            finally:
                bench_run.ROOT = ours
            o, n = interleaved(machine, args.big_repeats, lambda: worker(base, "compile", big_base),
                               lambda: worker(new, "compile", big))
            rows.append(row("compile 27 blocks (cold)", [r["compile_s"] for r in o], [r["compile_s"] for r in n], 10))
            rows.append(row("  (its CPU time)", [r["cpu_s"] for r in o], [r["cpu_s"] for r in n], None))
            print(f"compile 27 blocks: {compare_compiles(o[0], n[0])}", flush=True)
        if "run" in want:
            o, n = interleaved(machine, args.repeats, lambda: wall(base, "run", job, "-o", tmp / "old.mcap", "--force"),
                               lambda: wall(new, "run", job, "-o", tmp / "new.mcap", "--force", "--no-cache", cache_dir=runs))
            rows.append(row("cell run sort_three (cold)", o, n, 2))
            wall(new, "run", job, "-o", tmp / "new.mcap", "--force", cache_dir=runs)  # fills the cache
            warm = [wall(new, "run", job, "-o", tmp / "new.mcap", "--force", cache_dir=runs) for _ in range(args.repeats)]
            rows.append(row("  compile cache warm", o, warm, None))
        if "warm" in want:
            goals = ROOT / "tests" / "data" / "base_agreement.json"
            o, n = interleaved(machine, args.repeats, lambda: worker(base, "plans", goals, 5), lambda: worker(new, "plans", goals, 5))
            dobj = max(abs(a - b) for x, y in zip(o, n) for a, b in zip(x["objective"], y["objective"]))
            rows.append(row("warm plan (median)", [statistics.median(r["seconds"]) for r in o],
                            [statistics.median(r["seconds"]) for r in n], 3, "ms"))
            per_goal = [statistics.median(x["seconds"][i] for x in o) / statistics.median(y["seconds"][i] for y in n)
                        for i in range(len(o[0]["seconds"]))]
            print(f"warm plan: {len(per_goal)} goals (each: the fastest of 5 warm calls; median over goals; median over "
                  f"{args.repeats} processes each), largest objective difference {dobj:.1e}; per goal old/new "
                  f"{min(per_goal):.1f}–{max(per_goal):.1f}×", flush=True)
        if "fresh" in want:
            plan_args = ("plan", "--goal", "0", "0.4", "150", "0", "--json")
            o, n = interleaved(machine, max(args.repeats, 5), lambda: wall(base, *plan_args),
                               lambda: wall(new, *plan_args, cache_dir=runs))
            rows.append(row("cell plan (fresh)", o, n, 3))
            cold = iter(range(1 << 30))  # a mesh cache of its own for each new run: the mesh parsed as the first time
            o, n = interleaved(machine, args.repeats, lambda: wall(base, *plan_args),
                               lambda: wall(new, *plan_args, cache_dir=tmp / f"cold-{next(cold)}"))
            rows.append(row("  mesh cache cold", o, n, None))
            o, n = interleaved(machine, args.repeats, lambda: worker(base, "plan_split"), lambda: worker(new, "plan_split"))
            o, n = ({k: statistics.median(r[k] for r in rs) for k in ("import_s", "load_s", "plan_s", "output_s", "warm_plan_s")}
                    for rs in (o, n))
            cv = [worker(c, "import_cvxpy")["import_s"] for c in (base, new)]
            print("cell plan, where a fresh process spends its time (median; interpreter start-up not included):")
            for label, split, cvx in (("base", o, cv[0]), ("new ", n, cv[1])):
                print(f"  {label}: imports {split['import_s']:.2f} s (cvxpy alone {cvx:.2f} s), loading the cell {split['load_s']:.2f} s, "
                      f"first plan {split['plan_s']:.3f} s (warm {split['warm_plan_s']:.3f} s: the rest of the first is "
                      f"building programs), JSON {split['output_s'] * 1e3:.0f} ms")
        if "validate" in want:
            o, n = interleaved(machine, max(args.repeats, 5), lambda: wall(base, "validate", "parts/block.yaml"),
                               lambda: wall(new, "validate", "parts/block.yaml", cache_dir=runs))
            rows.append(row("cell validate", o, n, 5))
            cold = iter(range(1 << 30))
            o, n = interleaved(machine, args.repeats, lambda: wall(base, "validate", "parts/block.yaml"),
                               lambda: wall(new, "validate", "parts/block.yaml", cache_dir=tmp / f"cold-v{next(cold)}"))
            rows.append(row("  mesh cache cold", o, n, None))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    show(rows)
    print(machine.summary())
    if args.kernels:
        from _bench_kernels import measure

        print("\nclearance kernel alternatives: one round of the sweep (the block at 32 instants vs a pallet of 5 rectangles)")
        print(f"{'kernel':<34}{'µs/call':>9}{'× ref':>7}{'max |Δ| vs ref':>16}  note")
        rows_k = measure()
        ref = rows_k[0][1]
        for name, us, diff, note in rows_k:
            if us is None:
                print(f"{name:<34}{'—':>9}{'':>7}{'':>16}  {note}")
            else:
                print(f"{name:<34}{us:>9.0f}{ref / us:>6.1f}×{diff:>16.1e}  {note}")
    if args.agreement:
        import agreement

        record = json.loads(agreement.RECORD.read_text())
        from cell.blas import one_blas_thread

        print("\nagreement with the base's record (largest differences; tolerances: objective "
              f"{agreement.OBJECTIVE_TOL:g}, ẏ {agreement.YDOT_TOL:g} m/s, clearance {agreement.CLEARANCE_TOL:g} m)")
        with one_blas_thread():
            for name, fn in (("plans", agreement.compare_plans), ("windows", agreement.compare_windows),
                             ("jobs", agreement.compare_jobs)):
                print(f"  {name}: " + ", ".join(f"{k} {float(v):.1e}" for k, v in fn(record).items()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
