"""`cell report RUN.mcap -o DIR`: PNG figures of a run, like the paper's (matplotlib, from the log alone).

- ``arm.png``      θ(t) of every throw against its reference, one panel per part (Fig. 4);
- ``learning.png`` the error per trial in position, orientation and ẏ, measured and true (Fig. 7);
- ``grasp.png``    N, M_A, M_B of the production throws: nominal model vs the plant's contacts (Fig. 5);
- ``flights.png``  the production flights in the throwing plane with the cell (Figs. 10, 11);
- ``timeline.png`` the run's timeline, a Gantt chart of the cell's cycles: each part's teach trials, then its
  production cycle phase by phase (wait at the belt's end, load, carry, throw, brake, return, settle).
"""

from __future__ import annotations

import errno
import shutil
import tempfile
import warnings
from collections import defaultdict
from pathlib import Path

from ..limits import MAX_NUMBER, MAX_REPORT_PANELS
from ..output_files import publish as publish_file
from ..signals import finishing
from .common import EXIT_OK, read_log


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="PNG figures of a run's log: arm motions, learning errors, grasp, flights")
    p.add_argument("log", metavar="RUN.mcap", help="the log written by `cell run`")
    p.add_argument("-o", "--output", metavar="DIR", required=True, help="folder for the figures (created if missing)")
    p.add_argument("--force", action="store_true", help="overwrite figures already in DIR")
    p.set_defaults(run=run)


FIGURES = ("arm.png", "learning.png", "grasp.png", "flights.png", "timeline.png")


ARM_STATE = {"order": (int, None), "throw": (str,), "theta": (float,), "theta_ref": (float, None)}  # no order: waiting
PHASES = ("wait", "load", "carry", "throw", "brake", "return", "settle")
CYCLE = {"order": (int,), "part": (str,), "arrival_s": (float,), "start_s": (float,), "end_s": (float,),
         **{f"{k}_s": (float,) for k in PHASES}}
GRASP = {"order": (int,), "throw": (str,), **{k: (float, None) for k in
                                             ("N_model", "M_A_model", "M_B_model", "N_plant", "M_A_plant", "M_B_plant")}}
LEARNING = {"order": (int,), "part": (str,), "trial": (int,), "error_measured": (dict, None), "error_true": (dict, None)}
ERROR = {"position_mm": (float,), "phi_deg": (float,), "ydot_mps": (float,)}
OUTCOME = {"order": (int,), "part": (str,), "target": (str, None)}
SCENE_TOPICS = ("/scene/cell", "/scene/flights", "/scene")  # /scene: logs written before the scene was split


def collect(path) -> dict:
    """What the figures need, read from the log; LogError for messages that are not what `cell run` writes."""
    import numpy as np
    from ..log.read import LogError, LogMessage, check_log, checked, iter_log

    check_log(path, started=True)
    arm = defaultdict(lambda: defaultdict(lambda: {"t": [], "theta": [], "theta_ref": []}))
    grasp = defaultdict(lambda: defaultdict(list))
    learning = defaultdict(list)
    boxes, flights, names, cycles = [], {}, {}, {}
    teach = defaultdict(lambda: defaultdict(lambda: [np.inf, -np.inf]))  # order → trial → [first, last] time
    for m in iter_log(path, topics=["/arm/state", "/arm/grasp", "/learning", *SCENE_TOPICS, "/outcome", "/cycle"]):
        if m.topic == "/arm/state":
            msg = checked(m, ARM_STATE)
            if msg.get("order") is None:  # the arm waiting at the load pose
                continue
            if msg["throw"] != "production":
                span = teach[msg["order"]][msg["throw"]]
                span[0], span[1] = min(span[0], m.log_time / 1e9), max(span[1], m.log_time / 1e9)
            a = arm[msg["order"]][msg["throw"]]
            a["t"].append(m.log_time / 1e9)
            a["theta"].append(msg["theta"])
            a["theta_ref"].append(np.nan if msg.get("theta_ref") is None else msg["theta_ref"])
        elif m.topic == "/arm/grasp":
            msg = checked(m, GRASP)
            if msg["throw"] != "production":
                continue
            g = grasp[msg["order"]]
            g["t"].append(m.log_time / 1e9)
            for k in ("N_model", "M_A_model", "M_B_model", "N_plant", "M_A_plant", "M_B_plant"):
                g[k].append(np.nan if msg.get(k) is None else msg[k])  # left out: not measured
        elif m.topic == "/learning":
            msg = checked(m, LEARNING)
            for key in ("error_measured", "error_true"):
                if msg.get(key) is not None:
                    checked(LogMessage(m.topic, m.schema, m.encoding, m.log_time, msg[key]), ERROR)
            learning[msg["order"]].append(msg)
            names[msg["order"]] = msg["part"]
        elif m.topic in SCENE_TOPICS:
            if m.topic == "/scene/flights":  # each message is the whole state of its topic: the last one holds them all
                flights.clear()
            try:
                _scene(m.message, boxes, flights)
            except (AttributeError, IndexError, ValueError, TypeError) as e:
                raise LogError(f"not a log of `cell run`: the {m.topic} message at {m.log_time / 1e9:.3f} s "
                               f"is not a scene of its cell ({type(e).__name__}: {e})") from None
        elif m.topic == "/outcome":
            msg = checked(m, OUTCOME)
            names[msg["order"]] = f"{msg['part']} → {msg.get('target')}"
        elif m.topic == "/cycle":
            msg = checked(m, CYCLE)
            cycles[msg["order"]] = msg
    if not arm:
        raise LogError("holds no arm motion to draw (no /arm/state messages: the run stopped before its first throw)")
    return {"arm": arm, "grasp": grasp, "learning": learning, "boxes": boxes, "flights": flights, "names": names,
            "cycles": cycles, "teach": teach}


def _scene(msg, boxes: list, flights: dict) -> None:
    """The cell's boxes and the true flights of a foxglove.SceneUpdate (every number finite)."""
    import numpy as np

    for e in msg.entities:
        if e.id.startswith(("pallet/", "obstacle/", "conveyor/")):
            for c in e.cubes:
                numbers = [c.size.x, c.size.z, c.pose.position.x, c.pose.position.y, c.pose.position.z,
                           c.pose.orientation.x, c.pose.orientation.y, c.pose.orientation.z, c.pose.orientation.w]
                if not np.isfinite(numbers).all() or np.abs(numbers).max() > MAX_NUMBER:
                    raise ValueError(f"entity {e.id[:40]!r} has a box of non-finite or huge numbers")
            boxes.extend(e.cubes)
        elif e.id.endswith("/true"):
            points = np.array([[p.x, p.z] for p in e.lines[0].points], float).reshape(-1, 2)
            if not np.isfinite(points).all() or (points.size and np.abs(points).max() > MAX_NUMBER):
                raise ValueError(f"entity {e.id[:40]!r} has a flight of non-finite or huge numbers")
            flights[int(e.id.split("/")[1])] = points


def _cube_outline(c) -> np.ndarray:
    import numpy as np
    from ..model import frames

    R = frames.matrix_from_quaternion([c.pose.orientation.x, c.pose.orientation.y, c.pose.orientation.z, c.pose.orientation.w])
    hx, hz = c.size.x / 2, c.size.z / 2
    corners = np.array([[-hx, 0, -hz], [hx, 0, -hz], [hx, 0, hz], [-hx, 0, hz], [-hx, 0, -hz]])
    centre = np.array([c.pose.position.x, c.pose.position.y, c.pose.position.z])
    return frames.world_to_plane(centre + corners @ R.T)


def figures(data: dict, out: Path) -> list[Path]:
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    orders = sorted(data["arm"])[:MAX_REPORT_PANELS]  # more panels than this outgrow what matplotlib can save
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
    if len(data["arm"]) > len(orders):
        fig.suptitle(f"the first {len(orders)} of {len(data['arm'])} parts", fontsize=9)
    fig.tight_layout()
    written.append(_save(fig, out / "arm.png"))

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    keys = (("position_mm", "position error [mm]", 2.5), ("phi_deg", "orientation error [°]", 0.1), ("ydot_mps", "ẏ error [m/s]", 0.01))
    for ax, (key, title, tol) in zip(axes, keys):
        for order, trials in sorted(data["learning"].items()):
            idx = [t["trial"] for t in trials]
            meas = [t["error_measured"][key] if t.get("error_measured") else np.nan for t in trials]
            true = [t["error_true"][key] if t.get("error_true") else np.nan for t in trials]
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
    written.append(_save(timeline(plt, data), out / "timeline.png"))
    plt.close("all")
    return written


PHASE_COLOURS = {"wait": "#d9d9d9", "load": "#8da0cb", "carry": "#66c2a5", "throw": "#fc8d62", "brake": "#e78ac3",
                 "return": "#a6d854", "settle": "#ffd92f"}


def timeline(plt, data):
    """A Gantt chart of the run: per part, its teach trials, then its production cycle by phase."""
    import numpy as np

    orders = sorted(set(data["cycles"]) | set(data["teach"]))[:MAX_REPORT_PANELS * 5]
    fig, ax = plt.subplots(figsize=(12, 1.0 + 0.35 * max(len(orders), 1)))
    for row, order in enumerate(orders):
        for label, (a, b) in sorted(data["teach"].get(order, {}).items(), key=lambda kv: kv[1][0]):
            if np.isfinite(a):
                ax.broken_barh([(a, b - a)], (row - 0.3, 0.6), color="#bdd7e7", ec="#6baed6", lw=0.5)
        c = data["cycles"].get(order)
        if c is None:
            continue
        t = c["arrival_s"]
        for k in PHASES:
            d = c[f"{k}_s"]
            if d > 0:
                ax.broken_barh([(t, d)], (row - 0.3, 0.6), color=PHASE_COLOURS[k])
            t += d
    ax.set_yticks(range(len(orders)), [f"#{o} {data['names'].get(o, '')}" for o in orders], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("t [s] on the run's clock")
    handles = [plt.Rectangle((0, 0), 1, 1, color="#bdd7e7", ec="#6baed6")] + \
              [plt.Rectangle((0, 0), 1, 1, color=PHASE_COLOURS[k]) for k in PHASES]
    ax.legend(handles, ["teach trial"] + list(PHASES), fontsize=7, ncol=8, loc="upper center",
              bbox_to_anchor=(0.5, -0.35 if len(orders) < 6 else -0.08), frameon=False)
    ax.set_title("the cell's timeline: teach trials, then production cycles by phase", fontsize=9)
    fig.tight_layout()
    return fig


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=120)
    return path


def run(args) -> int:
    from ..task.files.errors import CellInputError

    out = Path(args.output)
    try:
        if out.exists() and not out.is_dir():
            raise CellInputError(f"{out}: exists and is not a folder")
        existing = [f for f in FIGURES if (out / f).exists()]
    except OSError as e:  # a name too long, a folder we may not look into
        raise CellInputError(f"{out}: cannot use this folder ({e.strerror or e})") from None
    if existing and not args.force:
        raise CellInputError(f"{out}: already holds {', '.join(existing)} (use --force to overwrite)")
    data = read_log(collect, args.log)
    with finishing():  # a signal while drawing removes the staging folder
        written = publish(data, out, force=args.force)
    for path in written:
        print(path)
    return EXIT_OK


def publish(data: dict, out: Path, force: bool = False) -> list[Path]:
    """Draw the figures in a temporary folder beside ``out``, then move them in: never a half-drawn set in ``out``,
    and never over figures another report put there meanwhile (unless ``force``)."""
    import numpy as np

    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    except OSError as e:
        raise OSError(e.errno, e.strerror, str(out)) from None
    try:
        try:
            with warnings.catch_warnings():  # empty legends, log axes without positive data: cosmetic
                warnings.simplefilter("ignore")
                with np.errstate(all="ignore"):
                    drawn = figures(data, staging)
        except OSError as e:  # a full disk while saving: nothing reaches ``out``
            raise OSError(e.errno, f"cannot draw the figures ({e.strerror or e}); nothing was written", str(out)) from None
        try:
            staging.rename(out)  # one step: the folder appears with every figure in it (it replaces only an empty one)
            return [out / p.name for p in drawn]
        except OSError as e:
            if e.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                raise OSError(e.errno, e.strerror, str(out)) from None
        for p in drawn:  # into a folder that holds other files: each figure without replacing (unless --force)
            publish_file(p, out / p.name, force=force, what="figure")
        return [out / p.name for p in drawn]
    finally:
        shutil.rmtree(staging, ignore_errors=True)
