"""`cell report RUN.mcap -o DIR`: PNG figures of a run, like the paper's (matplotlib, from the log alone).

- ``arm.png``      θ(t) of every throw against its reference, one panel per part (Fig. 4);
- ``learning.png`` the error per trial in position, orientation and ẏ, measured and true (Fig. 7);
- ``grasp.png``    N, M_A, M_B of the production throws: nominal model vs the plant's contacts (Fig. 5);
- ``flights.png``  the production flights in the throwing plane with the cell (Figs. 10, 11).
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from .common import EXIT_BAD_INPUT, EXIT_OK, read_log


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="PNG figures of a run's log: arm motions, learning errors, grasp, flights")
    p.add_argument("log", metavar="RUN.mcap", help="the log written by `cell run`")
    p.add_argument("-o", "--output", metavar="DIR", required=True, help="folder for the figures (created if missing)")
    p.add_argument("--force", action="store_true", help="overwrite figures already in DIR")
    p.set_defaults(run=run)


FIGURES = ("arm.png", "learning.png", "grasp.png", "flights.png")


def collect(path) -> dict:
    """What the figures need, read from the log."""
    from ..log.read import iter_log

    arm = defaultdict(lambda: defaultdict(lambda: {"t": [], "theta": [], "theta_ref": []}))
    grasp = defaultdict(lambda: defaultdict(list))
    learning = defaultdict(list)
    boxes, flights, names = [], {}, {}
    for m in iter_log(path, topics=["/arm/state", "/arm/grasp", "/learning", "/scene", "/outcome"]):
        msg = m.message
        if m.topic == "/arm/state":
            a = arm[msg["order"]][msg["throw"]]
            a["t"].append(m.log_time / 1e9)
            a["theta"].append(msg["theta"])
            a["theta_ref"].append(np.nan if msg["theta_ref"] is None else msg["theta_ref"])
        elif m.topic == "/arm/grasp" and msg["throw"] == "production":
            g = grasp[msg["order"]]
            g["t"].append(m.log_time / 1e9)
            for k in ("N_model", "M_A_model", "M_B_model", "N_plant", "M_A_plant", "M_B_plant"):
                g[k].append(np.nan if msg[k] is None else msg[k])
        elif m.topic == "/learning":
            learning[msg["order"]].append(msg)
            names[msg["order"]] = msg["part"]
        elif m.topic == "/scene":
            for e in msg.entities:
                if e.id.startswith("pallet/") or e.id.startswith("obstacle/") or e.id.startswith("conveyor/"):
                    boxes.extend(e.cubes)
                elif e.id.endswith("/true"):
                    flights[int(e.id.split("/")[1])] = np.array([[p.x, p.z] for p in e.lines[0].points])
        elif m.topic == "/outcome":
            names[msg["order"]] = f"{msg['part']} → {msg['target']}"
    return {"arm": arm, "grasp": grasp, "learning": learning, "boxes": boxes, "flights": flights, "names": names}


def _cube_outline(c) -> np.ndarray:
    from ..model import frames

    R = frames.matrix_from_quaternion([c.pose.orientation.x, c.pose.orientation.y, c.pose.orientation.z, c.pose.orientation.w])
    hx, hz = c.size.x / 2, c.size.z / 2
    corners = np.array([[-hx, 0, -hz], [hx, 0, -hz], [hx, 0, hz], [-hx, 0, hz], [-hx, 0, -hz]])
    centre = np.array([c.pose.position.x, c.pose.position.y, c.pose.position.z])
    return frames.world_to_plane(centre + corners @ R.T)


def figures(data: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    orders = sorted(data["arm"])
    n = max(len(orders), 1)
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.6 * n), squeeze=False)
    for ax, order in zip(axes[:, 0], orders):
        for label, a in data["arm"][order].items():
            t = np.asarray(a["t"]) - a["t"][0]
            line, = ax.plot(t, np.degrees(a["theta"]), lw=1.2 if label == "production" else 0.8, label=label)
            ax.plot(t, np.degrees(a["theta_ref"]), "--", lw=0.8, color=line.get_color())
        ax.set_title(f"#{order} {data['names'].get(order, '')}: θ (solid) and θ_ref (dashed)", fontsize=9)
        ax.set_ylabel("θ [°]")
        ax.legend(fontsize=7, ncol=4)
    axes[-1, 0].set_xlabel("t [s] from the part's placement on the arm")
    fig.tight_layout()
    written.append(_save(fig, out / "arm.png"))

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    keys = (("position_mm", "position error [mm]", 2.5), ("phi_deg", "orientation error [°]", 0.1), ("ydot_mps", "ẏ error [m/s]", 0.01))
    for ax, (key, title, tol) in zip(axes, keys):
        for order, trials in sorted(data["learning"].items()):
            idx = [t["trial"] for t in trials]
            meas = [t["error_measured"][key] if t["error_measured"] else np.nan for t in trials]
            true = [t["error_true"][key] if t["error_true"] else np.nan for t in trials]
            line, = ax.semilogy(idx, meas, "o-", label=f"#{order} measured")
            ax.semilogy(idx, true, "x:", color=line.get_color(), label=f"#{order} true")
        ax.axhline(tol, color="k", lw=0.6, ls="--")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("trial")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    written.append(_save(fig, out / "learning.png"))

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    for ax, q, unit, scale in zip(axes, ("N", "M_A", "M_B"), ("N", "mN m", "mN m"), (1.0, 1e3, 1e3)):
        for order, g in sorted(data["grasp"].items()):
            t = np.asarray(g["t"]) - g["t"][0]
            line, = ax.plot(t, np.asarray(g[f"{q}_model"]) * scale, lw=1.0, label=f"#{order} model")
            ax.plot(t, np.asarray(g[f"{q}_plant"]) * scale, ".", ms=1.5, color=line.get_color(), label=f"#{order} plant")
        ax.set_title(f"{q} [{unit}] before release, production throws", fontsize=9)
        ax.set_xlabel("t [s]")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    written.append(_save(fig, out / "grasp.png"))

    fig, ax = plt.subplots(figsize=(7, 6))
    for c in data["boxes"]:
        o = _cube_outline(c)
        ax.fill(o[:, 0], o[:, 1], color=(0.76, 0.6, 0.42), ec="k", lw=0.5)
    for order, f in sorted(data["flights"].items()):
        ax.plot(f[:, 0], f[:, 1], lw=1.2, label=f"#{order} {data['names'].get(order, '')}")
    ax.plot([0], [0], "k+")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("production flights in the throwing plane", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    written.append(_save(fig, out / "flights.png"))
    plt.close("all")
    return written


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=120)
    return path


def run(args) -> int:
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        print(f"{out}: exists and is not a folder", file=sys.stderr)
        return EXIT_BAD_INPUT
    existing = [f for f in FIGURES if (out / f).exists()]
    if existing and not args.force:
        print(f"{out}: already holds {', '.join(existing)} (use --force to overwrite)", file=sys.stderr)
        return EXIT_BAD_INPUT
    data = read_log(collect, args.log)
    out.mkdir(parents=True, exist_ok=True)
    for path in figures(data, out):
        print(path)
    return EXIT_OK
