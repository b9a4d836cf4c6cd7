"""Benchmark `cell run` (issue 6): the sorting demo end to end and its split, and how the cost grows with the work.

Run: ``python tools/bench_run.py [--sizes 3 9 27] [--seed 0] [--keep DIR]`` (~2–4 min on 2 cores).

What is measured
----------------
sort_three  ``cell run tasks/sort_three.yaml`` as a user runs it (images on): wall time and its split —
            load, compile (nests, ẏ windows, plans, certified clearances), plan (the learner's replans),
            simulate (every PyBullet trial and production throw), log (building and writing messages),
            render (the camera images) — and the log's size.
scaling     generated sorting jobs of 3, 9 and 27 blocks into pallet arrays (rows of 3 nests at sites the
            arm reaches, chosen greedily from a grid with the flight inverse; see ``sites``), images off:
            the same split per part fed, and how many parts were placed.

The generated project (layout, job files, the block) is written to a temporary folder (``--keep DIR``
keeps it there instead), so nothing in the repository changes.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PITCH_MM, NESTS_PER_PALLET = 56.0, 3
PHIS_DEG = (150.0, 165.0, 180.0, 195.0, 205.0, 215.0, 225.0)


def sites(count: int) -> list[tuple[float, float, float]]:
    """(x_mm, y_mm, pallet angle_deg) of pallets whose ``NESTS_PER_PALLET`` nests the arm can reach.

    A nest holding the block end first at φ has its pallet at angle φ + 90°; a site is kept when the
    flight inverse has a feasible release into each of its nests for some ẏ in a coarse grid and the
    planner has a ẏ window for each, the pallet stays 340 mm from the pivot (the arm sweeps 310 mm)
    and 200 mm from every site kept. Whether the flights clear the other pallets and the parts placed
    before is the compiler's call (a nest it cannot reach clear is left to the others).
    """
    from cell.plan import ydot_windows
    from cell.task.load import load_layout, load_part, throw_model

    model = throw_model(load_layout(), load_part(), "flat")
    chosen: list[tuple[float, float, float]] = []
    offsets = (np.arange(NESTS_PER_PALLET) - (NESTS_PER_PALLET - 1) / 2) * PITCH_MM * 1e-3
    for y in np.arange(0.45, -0.05, -0.05):
        for x in np.arange(-0.65, 0.01, 0.05):
            for phi_deg in PHIS_DEG:
                angle = np.radians(phi_deg + 90.0)
                along = np.array([np.cos(angle), np.sin(angle)])
                mouth = np.array([-np.sin(angle), np.cos(angle)])  # the pallet's y: out of its mouths
                nests = [np.array([x, y]) + o * along for o in offsets]
                half = offsets[-1] + 0.024 + 0.006  # the row's half length, pockets and walls [m]
                corners = [np.array([x, y]) + a * along + b * mouth for a in (-half, half) for b in (-0.018, 0.036)]
                if min(np.hypot(*c) for c in corners) < 0.34 or any(np.hypot(x - cx / 1e3, y - cy / 1e3) < 0.2 for cx, cy, _ in chosen):
                    continue
                goals = [n + 0.021 * mouth for n in nests]  # the held block's CoM is 21 mm out of the mouth
                ok = all(any(r.feasible for yd in (-2.0, -1.0, 0.0) for r in model.releases([*g, np.radians(phi_deg), yd]))
                         for g in goals)  # cheap: the flight inverse ...
                ok = ok and all(ydot_windows(model, *g, np.radians(phi_deg)).windows for g in goals)  # ... then the planner
                if ok:
                    chosen.append((x * 1e3, y * 1e3, phi_deg + 90.0))
                    break
            if len(chosen) == count:
                return chosen
    return chosen


def write_project(folder: Path, n_parts: int, site_list) -> Path:
    """A layout with pallet arrays at ``site_list`` (no fixtures) and a job sorting ``n_parts`` blocks; returns the job."""
    for sub in ("parts", "layouts", "tasks"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    shutil.copy(ROOT / "parts" / "block.yaml", folder / "parts" / "block.yaml")
    shutil.copytree(ROOT / "parts" / "meshes", folder / "parts" / "meshes", dirs_exist_ok=True)
    src = (ROOT / "layouts" / "paper_cell.yaml").read_text()
    head, landing = src.split("# Fig. 10")[0], src[src.index("# How `cell run` lands"):]
    pallets = ["pallets:"]
    for k, (x, y, angle) in enumerate(site_list):
        side = "+x" if -np.sin(np.radians(angle)) > 0 else "-x"  # the side gravity pulls the block to
        pallets.append(f"""  - name: array_{k}
    pose: {{x_mm: {x:.1f}, y_mm: {y:.1f}, angle_deg: {angle:.1f}}}
    nests:
      count: {NESTS_PER_PALLET}
      pitch_mm: {PITCH_MM}
      pocket: {{width_mm: 48, depth_mm: 10}}
      holds: {{down: +x, along: +z}}
      ledge: {{side: {side}, face_mm: 17.5, length_mm: 36}}""")
    (folder / "layouts" / "arrays.yaml").write_text(head.replace("name: paper_cell", "name: array_cell") + "\n".join(pallets) + "\n\n" + landing)
    rules = "".join(f"  - {{part: block, pallet: array_{k}, ydot: clear}}\n" for k in range(len(site_list)))
    feed = "".join("    - {part: block, pose: flat}\n" for _ in range(n_parts))
    job = folder / "tasks" / f"sort_{n_parts}.yaml"
    job.write_text(f"name: sort_{n_parts}\nlayout: ../layouts/arrays.yaml\nparts: [../parts/block.yaml]\nmargin_mm: 3\n"
                   f"feed:\n  sequence:\n{feed}sort:\n{rules}")
    return job


def timed_run(job, out, images, seed):
    from cell.run import RunOptions, run_job

    t = time.perf_counter()
    result = run_job(job, out, RunOptions(seed=seed, images=images), force=True)
    return result, time.perf_counter() - t


def split_line(label: str, result, wall: float, per: int, size_mb: float) -> str:
    t = result.timing
    other = wall - (t.load + t.compile + t.plan + t.simulate + t.log + t.render)
    placed = sum(p.success for p in result.parts)
    cells = [t.load, t.compile, t.plan, t.simulate, t.log, t.render, other]
    return (f"{label:<12} {placed:>3}/{len(result.parts):<3} {wall:7.1f} s " + " ".join(f"{c:6.2f}" for c in cells)
            + f"   per part {wall / per:5.2f} s (compile {t.compile / per:5.2f}, sim {t.simulate / per:5.2f}, "
            f"log {t.log / per:5.2f})  {size_mb:6.1f} MB")


def main() -> int:
    from cell.task.errors import CellInputError

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[3, 9, 27])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--keep", metavar="DIR", help="write the generated project here and keep it")
    args = ap.parse_args()
    folder = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench_run_"))
    head = f"{'job':<12} {'placed':>7} {'wall':>9} {'load':>6} {'compile':>6} {'plan':>6} {'sim':>6} {'log':>6} {'render':>6} {'other':>6}"
    print(head)
    out = folder / "sort_three.mcap"
    result, wall = timed_run(ROOT / "tasks" / "sort_three.yaml", out, None, args.seed)
    print(split_line("sort_three", result, wall, len(result.parts), out.stat().st_size / 1e6))
    t = time.perf_counter()
    site_list = sites(int(np.ceil(max(args.sizes) / NESTS_PER_PALLET)) + 2)
    print(f"{len(site_list)} pallet sites of {NESTS_PER_PALLET} nests found in {time.perf_counter() - t:.1f} s: "
          + ", ".join(f"({x:.0f}, {y:.0f}) mm at {a:.0f}°" for x, y, a in site_list))
    for n in args.sizes:
        job = write_project(folder / f"sort_{n}", n, site_list)
        out = folder / f"sort_{n}.mcap"
        try:
            result, wall = timed_run(job, out, False, args.seed)
        except CellInputError as e:  # e.g. more parts than the sites found have nests
            print(f"sort_{n:<7} not run: {str(e).splitlines()[-1]}")
            continue
        print(split_line(f"sort_{n}", result, wall, n, out.stat().st_size / 1e6))
        failed = [p for p in result.parts if not p.success]
        for p in failed[:5]:
            print(f"    #{p.order} → {p.target or '—'}: {p.reason}")
        if len(failed) > 5:
            print(f"    ... and {len(failed) - 5} more")
    if not args.keep:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
