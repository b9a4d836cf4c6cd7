"""Benchmark `cell run` (issues 6, 16): the sorting demo end to end and its split, how the cost grows with the work,
and the production cell's numbers — its rate in simulated time, and how many trials its teaching needs.

Run: ``python tools/bench_run.py [--sizes 3 9 27] [--seed 0] [--capture physics|ideal] [--rule vertical|clear] [--workers N]
[--keep DIR] [--no-peer]``
(``--sizes 27``: 17 min on 2 cores shared with other work, 5.5 min of CPU; the timings move by ~10 % between runs
on a quiet machine, the counts do not).

What is measured
----------------
sort_three  ``cell run tasks/sort_three.yaml`` as a user runs it (images on): wall time and its split —
            load, compile (nests, ẏ windows, plans, certified clearances), plan (the learner's replans),
            simulate (every PyBullet trial and production throw), log (building and writing messages),
            render (the camera images) — and the log's size; then the cell in simulated time (``cell:``): parts
            per minute at the conveyor's rate, the sustainable rate (one part per mean cycle), the arm's
            utilisation, the longest queue at the belt's end, the teach phase.
scaling     generated sorting jobs of 3, 9 and 27 blocks (images off, ``capture: physics``) into a floor of
            pallets (below): the same split per part, how many parts were placed, and where the compile and
            the simulation spend their time (probes wrapped around ``cell.task.compile.compiler``'s steps for the
            duration of a run only; nothing in ``cell`` is changed).

The generated cell
------------------
The arm reaches a floor 1 m below its pivot from 0.35 to 1.7 m out on either side (``cell plan --ydot-window``:
a window of ẏ about −5 m/s wide 0.2–0.5 m/s at every such point, the block upside down, φ = 180°): flights
into it come down steeply (~70° below the horizontal), so a flight into one nest passes high over every nest
nearer the arm and never reaches the ones beyond. ``floor_cell`` lays pallets of 3 flat pockets there
(76 × 8 mm at 84 mm pitch, the 60 mm block lying in them upside down), alternately left and right, from the
second pallet out on each side inward last: a job of n blocks gets ceil(n / 3) + 1 pallets (one spare), so
the cell grows with the job — 6, 12 and 30 nests. The compiler says which nests it cannot reach clear: of the
30, the two nearest the pivot on the left (the flight comes down onto the braked arm) and the right one
nearest the conveyor. The jobs throw with ``ydot: vertical`` (the steepest descent the arm can make): right of
the arm the planner also has a flatter window of ẏ (about −4 m/s) whose throws are released with the arm
pointing nearly straight down after a wind-up; on the plant the block slides onto the outer stopper in them and
leaves spun down by several rad/s, 130° off at the goal, which the learner cannot take out (``ydot: clear``
picks that window for some nests: run with ``--rule clear`` to see it).

The generated project (layout, job files, the block) is written to a temporary folder (``--keep DIR`` keeps it
there instead), so nothing in the repository changes.

What grows with the work, and why (measured 2026-12-12, 2 cores, nothing else running)
------------------------------------------------------------------------------------
All 3, 9 and 27 blocks placed; per part 5.9, 4.5 and 3.6 s of wall time (0.75× and 0.61× the 3-block job);
``sort_three`` 6.2–6.8 s.

* The compile is most of it, and most of the compile is scoring: every nest of the cell is scored once
  (identical blocks share the scores), 2.5–4.5 s of a worker each on two workers, most of it the planner's ẏ
  windows (``--workers 1``: 55 of the 76 s of scoring for 27 blocks, 1.98× the 38 s on two; the 0.2 m/s scan of every ẏ the arm can
  reach, then its edges bisected, where releases that need a wind-up cost ~1 s a probe). It grows with the
  nests, not the parts: per part it falls as the spare nests weigh less (2, 1.33, 1.11 nests per part).
* Solving each throw grows with the bodies its flight is swept against (6, 12, 26 on average: the pallets and
  every block placed before it), but slowly — 0.72, 0.93, 1.06 s per throw — because the broad phase keeps far
  bodies from being sampled (the cost per body and sweep falls from 3.1 to 1.0 ms).
* Simulation per part grows 2.6× (0.20 → 0.53 s): the steps per throw are flat (~2,200 at 0.5 ms: the motion,
  the flight and 600 ms of landing), the wall time per step is not — 22, 26, 50 µs — because every trial's world
  holds the whole cell as it is at that goal's turn (10 pallets and up to 26 blocks in the largest), and
  PyBullet's collision detection grows with them.
* Learning, logging and planning per part are flat (3.0–3.9 trials per part; log 0.29–0.36 s, 1.4–1.6 MB).

The production cell (issue 16; measured 2026-12-17, ``--sizes 27``, 2 cores shared with other work)
------------------------------------------------------------------------------------------------
``sort_three`` at its conveyor's 6/min: 3/3 placed, longest queue 0, 8.4 parts/min over its 21.5 s of production
(3 parts in 2 periods and a cycle), sustainable 43.8/min (mean cycle 1.37 s: load 0.50–0.51, carry 0.25–0.27,
throw 0.09–0.23, brake 0.02–0.03, return 0.25–0.47 with its wait for the part to clear the arm, settle 0–0.13),
the arm busy 19 %.
``sort_27``: 25/27 placed, sustainable 33.1/min (mean cycle 1.81 s), no queue. Carried over (measured 2026-12-17,
wave 4): 1.44 trials per part (39) against 3.96 (107) with the paper's learning at every nest (×0.36), both placing
the same 25; of the 24 nests after the first three, 1 needed no trial and the first throw landed within the placing
tolerance at 67 % (16) — left of the arm 10 of 10, right of it 6 of 14. Before this wave: 1.85 trials per part
(4.26 for the peer), 62 %. What changed: an uncertain prediction is started from where its correction is
significant and its planned flight is certified clear of the cell (``cell.run.certify``): the first throws in and
past the right side's rise miss by 10–21 mm instead of ~85 mm; a hit well within tolerance goes unconfirmed once
three confirmations have shown a repeat lands (0.1–0.3 mm); learning stops when the grasp gave way twice in a row.
Still short of the issue's 80 %, on the right: the first nest there cannot be predicted from the left (56 mm), the
corrections rise 20 mm between 0.80 and 0.88 m out (the nests at the foot of the rise and three in and past it
miss by 5.5–21 mm: σ says so, 2σ 4–13× the tolerance), and the two outermost nests are not thrown — the part slides
on the plate in every throw planned for them (the nominal plan and corrected ones, 11.8–12.3 rad/s, below θ̇_max =
12.57 rad/s: checked by planning the neighbours' learned corrections there; all plannable, all slip on the plant):
the grasp, not the arm's top speed. The per-nest lines say this nest by nest.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import shutil
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FLOOR_MM = -1000.0  # the pallets' mouth line, below the pivot
PITCH_MM, POCKET_MM = 84.0, (76.0, 8.0)  # 8 mm walls; the block lies 8 mm deep, 22 mm proud of the mouth
NESTS_PER_PALLET = 3
# pallet centres [mm], in the order a growing cell takes them: second out on each side first, the nearest last
CENTRES_MM = (-730.0, 880.0, -990.0, 1140.0, -1250.0, 1400.0, -1510.0, 1660.0, -470.0, 620.0)


def floor_cell(n_parts: int) -> list[tuple[str, float]]:
    """(name, centre x [mm]) of the pallets for a job of ``n_parts`` blocks: enough nests and one pallet spare."""
    count = min(math.ceil(n_parts / NESTS_PER_PALLET) + 1, len(CENTRES_MM))
    chosen = sorted(CENTRES_MM[:count])
    return [(f"floor_{k}", x) for k, x in enumerate(chosen)]


def write_project(folder: Path, n_parts: int, pallets, capture: str = "physics", rule: str = "vertical") -> Path:
    """A layout with the floor pallets (no fixtures) and a job sorting ``n_parts`` blocks into them; returns the job."""
    for sub in ("parts", "layouts", "tasks"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    shutil.copy(ROOT / "parts" / "block.yaml", folder / "parts" / "block.yaml")
    shutil.copytree(ROOT / "parts" / "meshes", folder / "parts" / "meshes", dirs_exist_ok=True)
    src = (ROOT / "layouts" / "paper_cell.yaml").read_text()
    head, landing = src.split("# Fig. 10")[0], src[src.index("# How `cell run` lands"):]
    if capture != "physics":
        landing = landing.replace("\ncapture: physics", f"\ncapture: {capture}")
    rows = "".join(
        f"  - name: {name}\n"
        f"    pose: {{x_mm: {x}, y_mm: {FLOOR_MM}, angle_deg: 0.0}}\n"
        f"    nests:\n      count: {NESTS_PER_PALLET}\n      pitch_mm: {PITCH_MM}\n"
        f"      pocket: {{width_mm: {POCKET_MM[0]}, depth_mm: {POCKET_MM[1]}}}\n"
        f"      holds: {{down: +z, along: -x}}   # upside down: it lands after half a turn more than on the arm\n"
        for name, x in pallets)
    layout = head.replace("name: paper_cell", "name: floor_cell") + "pallets:\n" + rows + "\n" + landing
    (folder / "layouts" / "floor.yaml").write_text(layout)
    rules = "".join(f"  - {{part: block, pallet: {name}, ydot: {rule}}}\n" for name, _ in pallets)
    feed = "".join("    - {part: block, pose: flat}\n" for _ in range(n_parts))
    job = folder / "tasks" / f"sort_{n_parts}.yaml"
    job.write_text(f"name: sort_{n_parts}\nlayout: ../layouts/floor.yaml\nparts: [../parts/block.yaml]\n"
                   f"margin_mm: 3\nfeed:\n  sequence:\n{feed}sort:\n{rules}")
    return job


# --------------------------------------------------------------------------- probes


class CompileProbe:
    """Wall time and calls of the compiler's steps, and the bodies each scan and sweep checks, for one ``with``.

    The nests are scored on ``workers`` forked processes, where these probes do not reach: the scoring is timed
    as a whole, and what is inside it is counted only with ``workers=1`` (``--workers 1``).
    """

    def __init__(self, workers: int):
        self.workers = workers
        self.compiled = None  # the job as compiled in the run (a peer run reuses it)
        self.t = defaultdict(float)
        self.n = defaultdict(int)
        self.bodies = defaultdict(int)

    @contextlib.contextmanager
    def active(self):
        import dataclasses

        import cell.task.compile.compiler as comp
        import cell.task.compile.ydot as ydot

        saved = []

        def wrap(module, name, slot, count_bodies=False, count=None):
            fn = getattr(module, name, None)
            if fn is None:  # a step the compiler no longer calls from there (ydot.sweep since the compile cache)
                return

            def probe(*args, **kwargs):
                t = time.perf_counter()
                out = None
                try:
                    out = fn(*args, **kwargs)
                    return out
                finally:
                    self.t[slot] += time.perf_counter() - t
                    self.n[slot] += 1 if count is None else count(out)
                    if count_bodies:
                        self.bodies[slot] += len(args[2] if len(args) > 2 else kwargs["bodies"])

            saved.append((module, name, fn))
            setattr(module, name, probe)

        compile_job = comp.compile_job
        saved.append((comp, "compile_job", compile_job))

        def compile_kept(job, options=comp.CompileOptions(), **kwargs):
            self.compiled = compile_job(job, dataclasses.replace(options, workers=self.workers), **kwargs)
            return self.compiled

        comp.compile_job = compile_kept
        wrap(comp, "_score_all", "score", count=lambda cache: len(cache or ()))
        wrap(comp, "solve_goal", "solve")
        wrap(comp, "assign", "assign")
        wrap(comp, "ydot_windows", "arm_windows")
        wrap(comp, "plan", "plan")
        wrap(ydot, "sweep", "sweep", count_bodies=True)
        wrap(comp, "sweep", "sweep", count_bodies=True)
        try:
            yield self
        finally:
            for module, name, fn in reversed(saved):
                setattr(module, name, fn)

    def lines(self, compile_s: float) -> list[str]:
        t, n, b = self.t, self.n, self.bodies

        def per(k):
            return t[k] / max(n[k], 1)

        where = "in this process" if self.workers == 1 else "in this process, the throws only"
        return [
            f"compile {compile_s:6.1f} s = scoring {t['score']:6.1f} s ({n['score']} nests on {self.workers} worker(s), "
            f"{t['score'] * self.workers / max(n['score'], 1):4.2f} s of a worker each) + solving {t['solve']:6.1f} s "
            f"({n['solve']} throws, {per('solve'):4.2f} s each), restarts {max(n['assign'] - 1, 0)}",
            f"        {where}: arm windows {n['arm_windows']} × {per('arm_windows'):4.2f} s = {t['arm_windows']:5.1f} s, "
            f"clearance sweeps {n['sweep']} × {b['sweep'] / max(n['sweep'], 1):4.1f} bodies = {t['sweep']:5.1f} s "
            f"({t['sweep'] / max(b['sweep'], 1) * 1e3:4.1f} ms per body), plans {n['plan']} = {t['plan']:5.1f} s",
        ]


def timed_run(job, out, images, seed, probe: CompileProbe | None = None):
    from cell.run import RunOptions, run_job

    t = time.perf_counter()
    with probe.active() if probe is not None else contextlib.nullcontext():
        result = run_job(job, out, RunOptions(seed=seed, images=images), force=True)
    return result, time.perf_counter() - t


def cell_line(result) -> str:
    """The production cell's numbers, in simulated time: rate, sustainable rate, utilisation, queue, teach phase."""
    tp = result.throughput
    if tp is None:
        return "cell: no throughput (no conveyor, or interrupted)"
    return (f"cell (simulated): {tp.parts_per_min:5.1f} parts/min at the conveyor's {tp.conveyor_rate_per_min:g}/min, "
            f"sustainable {tp.sustainable_per_min:5.1f}/min (mean cycle {tp.mean_cycle:.2f} s), arm busy "
            f"{100 * tp.utilisation:3.0f} %, longest queue {tp.longest_queue} (buffer {tp.buffer}), teach phase "
            f"{tp.teach_s:.1f} s, production {tp.span:.1f} s" + (f"; STOPPED: {tp.overflow}" if tp.overflow else ""))


def learning_stats(result, skip_first: int = 3) -> dict:
    """Trials per part, nests taught without a trial, and how often the first throw at a nest (a trial's, or the
    production throw of a nest that needed none) was within the tolerance a throw must hit to place the part
    (half the landing tolerance; ẏ 0.05 m/s) and within the paper's learning tolerance, after the first ``skip_first``."""
    from cell.learn import TargetTolerance
    from cell.run.orchestrate import PLACEMENT_SHARE, PLACEMENT_YDOT_MPS

    layout_tol = (5e-3, 2.0)  # the generated layouts keep the paper cell's landing tolerance (5 mm, 2°)
    place = TargetTolerance(PLACEMENT_SHARE * layout_tol[0], math.radians(PLACEMENT_SHARE * layout_tol[1]), PLACEMENT_YDOT_MPS)
    paper = TargetTolerance()
    firsts, skipped = [], 0
    for p in sorted(result.parts, key=lambda p: p.order)[skip_first:]:
        teach = p.details.get("teach") or {}
        skipped += bool(teach.get("skipped"))
        e = teach.get("first_error")
        if e is None:
            firsts.append((False, False))
            continue
        within = lambda t: (e["position_mm"] <= t.position_m * 1e3 and e["phi_deg"] <= math.degrees(t.phi_rad)  # noqa: E731
                            and e["ydot_mps"] <= t.ydot_mps)
        firsts.append((within(place), within(paper)))
    n = max(len(result.parts), 1)
    later = max(len(firsts), 1)
    return {"trials_per_part": sum(p.trials for p in result.parts) / n, "skipped": skipped, "later": len(firsts),
            "first_within": sum(a for a, _ in firsts) / later, "first_within_paper": sum(b for _, b in firsts) / later,
            "hits": sum(a for a, _ in firsts), "trials": sum(p.trials for p in result.parts)}


def nest_lines(result) -> list[str]:
    """One line per nest in teaching order: trials, where the first virtual goal came from, the first throw's error,
    the verdict (or why the part was not placed)."""
    out = []
    for p in sorted(result.parts, key=lambda p: p.order):
        teach = p.details.get("teach") or {}
        e = teach.get("first_error")
        first = "—" if e is None else f"{e['position_mm']:5.1f} mm {e['phi_deg']:5.2f}°"
        started = "no trial needed" if teach.get("skipped") else f"from the {teach.get('started', '—')}"
        verdict = "placed" if p.success else f"NOT PLACED: {p.reason}"
        out.append(f"#{p.order:<3} {p.target or '—':<12} {p.trials:>2} trials, {started:<29} first {first:<17} {verdict}")
    return out


def learning_line(label: str, stats: dict) -> str:
    return (f"{label}: {stats['trials_per_part']:.2f} trials per part ({stats['trials']}); of the {stats['later']} nests "
            f"after the first three, {stats['skipped']} needed no trial, the first throw within the placing tolerance at "
            f"{100 * stats['first_within']:.0f} % ({stats['hits']}; within the paper's 2.5 mm, 0.1°, 0.01 m/s at "
            f"{100 * stats['first_within_paper']:.0f} %)")


def peer_run(job_path, compiled, seed: int, carry_over: bool, teach_to: str = "placing"):
    """The compiled job run again on the plant without a log (a sweep's NullLogger), learning as asked."""
    from cell.plan import reset_caches
    from cell.run import RunOptions
    from cell.run.orchestrate import JobRun
    from cell.run.result import RunResult, Timing
    from cell.sweep.sample import NullLogger
    from cell.task.compile.job import load_job

    reset_caches()
    job = load_job(job_path)
    t = time.perf_counter()
    jr = JobRun(job, compiled, NullLogger(), RunOptions(seed=seed, images=False, carry_over=carry_over, teach_to=teach_to))
    outcomes = jr.run()
    result = RunResult(job.name, "", job.layout.data.capture, tuple(outcomes), Timing(plan=jr.wall_plan, simulate=jr.wall_sim),
                       seed, False, jr.throughput)
    return result, time.perf_counter() - t


def split_line(label: str, result, wall: float, per: int, size_mb: float) -> str:
    t = result.timing
    other = wall - (t.load + t.compile + t.plan + t.simulate + t.log + t.render)
    placed = sum(p.success for p in result.parts)
    cells = [t.load, t.compile, t.plan, t.simulate, t.log, t.render, other]
    return (f"{label:<12} {placed:>3}/{len(result.parts):<3} {wall:7.1f} s " + " ".join(f"{c:6.2f}" for c in cells)
            + f"   per part {wall / per:5.2f} s (compile {t.compile / per:5.2f}, sim {t.simulate / per:5.2f}, "
            f"log {t.log / per:5.2f})  {size_mb:6.1f} MB")


def sim_line(result) -> str:
    t = result.timing
    trials = sum(p.trials for p in result.parts)
    throws = trials + len(result.parts)  # learning trials, and one production throw each
    return (f"simulate {t.simulate:6.1f} s: {throws} throws ({trials} learning trials + {len(result.parts)} production), "
            f"{t.simulate / max(throws, 1):4.2f} s per throw, {trials / max(len(result.parts), 1):4.2f} trials per part")


def main() -> int:
    from cell.task.files.errors import CellInputError

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[3, 9, 27])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--capture", choices=("physics", "ideal"), default="physics",
                    help="the generated layout's landing model (default: physics, as the paper cell)")
    ap.add_argument("--rule", choices=("vertical", "clear"), default="vertical", help="the generated jobs' ẏ rule")
    ap.add_argument("--workers", type=int, default=2, help="processes that score nests (1: in this process, and probed)")
    ap.add_argument("--keep", metavar="DIR", help="write the generated projects here and keep them")
    ap.add_argument("--no-peer", action="store_true", help="skip the peer run of the largest job with the paper's learning")
    args = ap.parse_args()
    folder = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench_run_"))
    head = f"{'job':<12} {'placed':>7} {'wall':>9} {'load':>6} {'compile':>6} {'plan':>6} {'sim':>6} {'log':>6} {'render':>6} {'other':>6}"
    print(head)
    out = folder / "sort_three.mcap"
    result, wall = timed_run(ROOT / "tasks" / "sort_three.yaml", out, None, args.seed)
    print(split_line("sort_three", result, wall, len(result.parts), out.stat().st_size / 1e6), flush=True)
    print("    " + cell_line(result), flush=True)

    print(f"\n{head}")
    first = None  # (size, its per-part costs)
    for n in args.sizes:
        pallets = floor_cell(n)
        job = write_project(folder / f"sort_{n}", n, pallets, args.capture, args.rule)
        out = folder / f"sort_{n}.mcap"
        probe = CompileProbe(args.workers)
        try:
            result, wall = timed_run(job, out, False, args.seed, probe)
        except CellInputError as e:  # e.g. more parts than the cell has nests
            print(f"sort_{n:<7} not run: {str(e).splitlines()[-1]}")
            continue
        print(split_line(f"sort_{n}", result, wall, n, out.stat().st_size / 1e6))
        per_part = {"wall": wall / n, "compile": result.timing.compile / n, "simulate": result.timing.simulate / n}
        first = first or (n, per_part)
        if first[0] != n:  # the peer: the smallest job of this run, per part
            print(f"    per part × sort_{first[0]}: " + ", ".join(f"{k} {v / first[1][k]:.2f}" for k, v in per_part.items()))
        print(f"    cell: {len(pallets)} pallets, {len(pallets) * NESTS_PER_PALLET} nests at x = "
              + ", ".join(f"{x / 1e3:.2f}" for _, x in pallets) + " m")
        for line in probe.lines(result.timing.compile):
            print("    " + line)
        print("    " + sim_line(result))
        print("    " + cell_line(result))
        stats = learning_stats(result)
        print("    " + learning_line("learning, carried over", stats), flush=True)
        if n == max(args.sizes) and not args.no_peer and probe.compiled is not None:
            peer, peer_wall = peer_run(job, probe.compiled, args.seed, carry_over=False, teach_to="paper")
            paper = learning_stats(peer)
            print("    " + learning_line(f"peer, the paper's learning at every nest ({peer_wall:.0f} s)", paper))
            print(f"    carried over × paper's: trials per part "
                  f"{stats['trials_per_part'] / max(paper['trials_per_part'], 1e-9):.2f}, placed "
                  f"{sum(p.success for p in result.parts)} vs {sum(p.success for p in peer.parts)}, plan + simulate "
                  f"{(result.timing.plan + result.timing.simulate) / max(peer.timing.plan + peer.timing.simulate, 1e-9):.2f}")
        if n == max(args.sizes):
            print("    per nest (teaching order):")
            for line in nest_lines(result):
                print("      " + line)
        else:
            failed = [p for p in result.parts if not p.success]
            for p in failed[:8]:
                print(f"    #{p.order} → {p.target or '—'}: {p.reason}")
            if len(failed) > 8:
                print(f"    ... and {len(failed) - 8} more")
        sys.stdout.flush()
    if not args.keep:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
