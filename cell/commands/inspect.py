"""`cell inspect RUN.mcap`: what a run's log holds — topics, counts, time span — and the outcome per part.

A log may come from anywhere: every text it holds (topic and schema names, metadata, part names) is printed
with its control characters escaped, and a number read from its metadata is used only if it is finite.
"""

from __future__ import annotations

import math

from ..limits import MAX_NUMBER
from ..terminal import printable, printable_json
from .common import EXIT_OK, read_log


def add_parser(sub) -> None:
    p = sub.add_parser("inspect", help="summarise a run's MCAP log: topics, counts, time span, outcome per part")
    p.add_argument("log", metavar="RUN.mcap", help="the log written by `cell run`")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


# What the table reads of the messages a run ends with (anything else passes through to --json as it is).
OUTCOME = {"part": (str,), "target": (str, None), "success": (bool,), "trials": (int,), "final_error": (dict, None),
           "reason": (str, None), "order": (int, None)}
FINAL_ERROR = {"position_mm": (float,), "phi_deg": (float,)}
SUMMARY = {"success": (bool,)}  # the wall time is in the timing metadata
# the log leaves optional values out; --json shows them as `cell run --json` does, null
RUN_PART_OPTIONAL = {"final_error": None, "collision": None, "reason": None}


def summarise(path) -> dict:
    """Topics (schema, count, first and last time [s]), the run's metadata and the outcome per part.

    Raises LogError for a log whose outcome or summary is not what `cell run` writes.
    """
    from ..log.read import LogMessage, check_log, checked, iter_log, read_attachments, read_metadata

    check_log(path, started=True)  # an empty file is no log, though a log just opened reads as empty
    topics: dict[str, dict] = {}
    outcomes, summary = [], None
    for m in iter_log(path):
        t = topics.setdefault(m.topic, {"schema": m.schema, "count": 0, "first_s": m.log_time / 1e9})
        t["count"] += 1
        t["last_s"] = m.log_time / 1e9
        if m.topic == "/outcome":
            outcome = {**RUN_PART_OPTIONAL, **checked(m, OUTCOME)}
            if outcome.get("final_error") is not None:
                checked(LogMessage(m.topic, m.schema, m.encoding, m.log_time, outcome["final_error"]), FINAL_ERROR)
            outcomes.append(outcome)
        elif m.topic == "/summary":
            summary = checked(m, SUMMARY)
    meta = read_metadata(path)
    span = [min((t["first_s"] for t in topics.values()), default=0.0), max((t["last_s"] for t in topics.values()), default=0.0)]
    return {"log": str(path), "run": meta.get("run", {}), "topics": topics, "time_span_s": span,
            "messages": sum(t["count"] for t in topics.values()), "attachments": sorted(read_attachments(path)),
            "parts": outcomes, "success": None if summary is None else summary["success"],
            "wall_time_s": _wall_time(meta)}


def _wall_time(meta: dict) -> float | None:
    """The run's wall time from the ``timing`` metadata (None for a run that did not finish)."""
    try:
        value = float(meta["timing"]["total_s"])
    except (KeyError, TypeError, ValueError):
        return None
    return value if math.isfinite(value) and 0 <= value <= MAX_NUMBER else None  # a foreign log's "nan" is no time


def run(args) -> int:
    info = read_log(summarise, args.log)
    if args.json:
        print(printable_json(info, allow_nan=False))
        return EXIT_OK
    run_meta = info["run"]
    lines = [f"{info['log']}: job {run_meta.get('job', '?')}, seed {run_meta.get('seed', '?')}, capture {run_meta.get('capture', '?')}; "
             f"{info['messages']} messages over {info['time_span_s'][1] - info['time_span_s'][0]:.3f} s of simulated time",
             f"{'topic':<18} {'schema':<26} {'count':>7} {'first [s]':>10} {'last [s]':>10}"]
    for name, t in sorted(info["topics"].items()):
        lines.append(f"{printable(name):<18} {printable(t['schema']):<26} {t['count']:>7} {t['first_s']:>10.3f} {t['last_s']:>10.3f}")
    lines.append(f"attachments: {', '.join(info['attachments']) or 'none'}")
    for p in info["parts"]:
        err = p.get("final_error")
        e = f"{err['position_mm']:.2f} mm, {err['phi_deg']:.2f}°" if err else "—"
        verdict = "placed" if p["success"] else f"FAILED: {p.get('reason')}"
        lines.append(f"#{p.get('order', '?')} {p['part']} → {p.get('target')}: {verdict} ({p['trials']} trials; {e})")
    if info["success"] is None:
        lines.append("no summary: the run did not finish (interrupted or failed)")
    else:
        took = "" if info["wall_time_s"] is None else f" in {info['wall_time_s']:.1f} s"
        lines.append(f"run {'succeeded' if info['success'] else 'FAILED'}{took}")
    print("\n".join(printable(line) for line in lines))  # a foreign log's text never drives the terminal
    return EXIT_OK
