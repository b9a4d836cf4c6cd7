"""Convex decomposition of the generated set: CoACD (what cell uses) against PyBullet's V-HACD, in the same run.

    python tools/bench_decompose.py            # the table: validate's verdict, pieces and error of both, times
    python tools/bench_decompose.py --grasp    # and the plant-vs-model grasp agreement of each accepted shape (~2 min)

For every shape of ``tools/mesh_shapes.GENERATED`` (written as an STL in mm with a part file, as a user would):
what ``cell validate`` says (accepted, or the reason it refuses), and for the concave ones with slanted faces —
the ones cell decomposes — both decompositions measured by the same yardstick
(:func:`cell.task.files.pieces_error.measure`: the union's volume beyond the mesh's, the Hausdorff distance
between their surfaces, how far the mesh reaches outside the pieces), with their wall times and the ratio.
CoACD runs with cell's settings (threshold 0.05, lowered until within the bounds; seed 0); V-HACD with PyBullet's
defaults at a voxel resolution of 10⁶. Convex and rectilinear shapes are exact (their hull, or boxes) and are not
decomposed by either.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tools"))
import mesh_set  # noqa: E402


def vhacd(mesh, folder: Path) -> tuple[tuple[np.ndarray, ...], float]:
    """PyBullet's V-HACD of a mesh [m]: (pieces, wall time)."""
    from cell.sim.world import pybullet

    src, out = folder / "in.obj", folder / "out.obj"
    mesh.export(src)
    client = pybullet.connect(pybullet.DIRECT)
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:  # V-HACD prints its progress to stdout
            os.dup2(devnull.fileno(), 1)
            t0 = time.perf_counter()
            pybullet.vhacd(str(src), str(out), str(folder / "log.txt"), resolution=1_000_000, physicsClientId=client)
            elapsed = time.perf_counter() - t0
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        pybullet.disconnect(client)
    pieces, current = [], None
    for line in out.read_text().splitlines():
        if line.startswith("o "):
            current = []
            pieces.append(current)
        elif line.startswith("v ") and current is not None:
            current.append([float(x) for x in line.split()[1:4]])
    return tuple(np.array(p, float) for p in pieces if len(p) >= 4), elapsed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--grasp", action="store_true", help="also throw each accepted shape on the plant")
    args = ap.parse_args(argv)

    from cell.task import load_layout, load_part
    from cell.task.files.decompose import _coacd
    from cell.task.files.errors import CellInputError
    from cell.task.files.pieces_error import measure

    layout = load_layout()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        project = Path(tmp)
        for g in mesh_set.GENERATED:
            path = mesh_set.write_part(project, g)
            row = {"shape": g.name}
            try:
                part = load_part(path)
            except CellInputError as e:
                reason = e.errors[0].split("pose 'rest': ", 1)[-1].split(" (down", 1)[0]
                rows.append(row | {"verdict": f"refused, pose 'rest' (down {g.down}, outward {g.outward}): {reason}"})
                continue
            pieces = part.pieces
            row["verdict"] = "accepted"
            row["cell"] = f"{pieces.method} {pieces.count}"
            row["error"] = measure(part.mesh, pieces.vertices)  # measured, also for the exact hulls and boxes
            if pieces.method == "coacd":
                t0 = time.perf_counter()
                fresh = _coacd(part.mesh)  # not the cache: the time of a decomposition
                t_coacd = time.perf_counter() - t0
                vh, t_vhacd = vhacd(part.mesh, project)
                ev = measure(part.mesh, vh)
                row |= {"coacd": fresh, "t_coacd": t_coacd, "vhacd": (len(vh), ev), "t_vhacd": t_vhacd}
            if args.grasp:
                import grasp_agreement

                states = [state for _, state in grasp_agreement.held_throws(layout, part)]
                planned = [s for s in states if s is not None]
                row |= {"held": f"{planned.count('held')}/{len(planned)}"
                                + "".join(f" {s}" for s in sorted(set(planned) - {"held"})),
                        "onset": grasp_agreement.rolling_onset(layout, part)}
            rows.append(row)

    def err(e) -> str:
        return f"{e.volume_excess * 100:+.2f} % / {e.hausdorff_m * 1e3:.2f} / {e.uncovered_m * 1e3:.3f}"

    head = ("| shape | cell validate | pieces (cell) | their error: vol / Hausdorff mm / uncovered mm | CoACD time | "
            "V-HACD: pieces, error, time | V-HACD/CoACD time |")
    if args.grasp:
        head += " held / planned throws | over-fast: M_A > 0 (model) → B unloads (plant), ms; verdict |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for r in rows:
        if r["verdict"] != "accepted":
            print(f"| {r['shape']} | {r['verdict']} |" + " |" * (head.count("|") - 3))
            continue
        t = v = ratio = "—"
        if "coacd" in r:
            t = f"{r['t_coacd']:.2f} s"
            n, ev = r["vhacd"]
            v = f"{n}, {err(ev)}, {r['t_vhacd']:.2f} s"
            ratio = f"{r['t_vhacd'] / r['t_coacd']:.2f}"
        line = f"| {r['shape']} | accepted | {r['cell']} | {err(r['error'])} | {t} | {v} | {ratio} |"
        if args.grasp:
            o = r["onset"]
            line += (f" {r['held']} | {o.t_model * 1e3:.1f} → {o.t_plant * 1e3:.1f} ({(o.t_plant - o.t_model) * 1e3:+.1f});"
                     f" {o.state} at {o.t_lost * 1e3:.1f} |")
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
