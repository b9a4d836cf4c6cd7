"""Compare the current code's plans, ẏ windows and compiles with the record of the base (``tests/data/base_agreement.json``).

``python tools/agreement.py [--plans] [--windows] [--jobs]`` (all three without flags) prints the largest
differences; ``tests/test_agreement.py`` asserts them and ``tools/bench_compile.py`` prints them beside its
timings. The record is made by ``tools/record_agreement.py`` (its docstring says how).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from record_agreement import RECORD, default_model, job_record, plan_record, windows_record  # noqa: E402

OBJECTIVE_TOL = 1e-6  # the certified optimum, normalised margin
YDOT_TOL = 1e-4  # windows and the chosen ẏ [m/s]
CLEARANCE_TOL = 1e-6  # certified distances [m]


def _windows_diff(a, b) -> float:
    """Largest difference between two lists of [lo, hi] windows (inf when their counts differ)."""
    if len(a) != len(b):
        return np.inf
    return max((abs(x - y) for wa, wb in zip(a, b) for x, y in zip(wa, wb)), default=0.0)


def compare_plans(record: dict, model=None) -> dict:
    model = model or default_model()
    worst = {"plan objective": 0.0, "phase-plane optimum": 0.0, "certificate": 0.0, "status": 0}
    for old in record["plans"]:
        new = plan_record(model, old["goal"])
        worst["status"] += new["status"] != old["status"] or len(new["roots"]) != len(old["roots"])
        worst["plan objective"] = max(worst["plan objective"], abs(new["objective"] - old["objective"]))
        for a, b in zip(new["roots"], old["roots"]):
            worst["phase-plane optimum"] = max(worst["phase-plane optimum"], abs(a["objective"] - b["objective"]))
            worst["certificate"] = max(worst["certificate"], abs(a["upper_bound"] - b["upper_bound"]))
    return worst


def compare_windows(record: dict, model=None) -> dict:
    model = model or default_model()
    worst = {"ẏ window": 0.0, "grid margin": 0.0}
    for old in record["windows"]:
        new = windows_record(model, old["goal"])
        worst["ẏ window"] = max(worst["ẏ window"], _windows_diff(new["windows"], old["windows"]))
        for a, b in zip(new["margin"], old["margin"]):
            if (a is None) != (b is None):
                worst["grid margin"] = np.inf
            elif a is not None and a > 0:  # positive margins are the phase-plane optimum; negative ones only say "no"
                worst["grid margin"] = max(worst["grid margin"], abs(a - b))
    return worst


def compare_jobs(record: dict) -> dict:
    worst = {"ẏ chosen": 0.0, "ẏ window": 0.0, "arm ẏ window": 0.0, "margin": 0.0, "clearance": 0.0, "release": 0.0,
             "names": 0}
    for name, old in record["jobs"].items():
        new = job_record(name)
        for a, b in zip(new["goals"], old["goals"]):
            worst["names"] += (a["feasible"] != b["feasible"] or a["bounded_by"] != b["bounded_by"]
                               or a["target"] != b["target"] or [x["name"] for x in a["bodies"]] != [x["name"] for x in b["bodies"]])
            if a["ydot"] is not None and b["ydot"] is not None:
                worst["ẏ chosen"] = max(worst["ẏ chosen"], abs(a["ydot"] - b["ydot"]))
            worst["ẏ window"] = max(worst["ẏ window"], _windows_diff(a["ydot_window"], b["ydot_window"]))
            worst["arm ẏ window"] = max(worst["arm ẏ window"], _windows_diff(a["arm_ydot_window"], b["arm_ydot_window"]))
            if a["margin"] is not None and b["margin"] is not None:
                worst["margin"] = max(worst["margin"], abs(a["margin"] - b["margin"]))
            for x, y in zip(a["bodies"], b["bodies"]):
                if x["distance_m"] is not None and y["distance_m"] is not None:
                    worst["clearance"] = max(worst["clearance"], abs(x["distance_m"] - y["distance_m"]))
            if a["release"] and b["release"]:
                worst["release"] = max(worst["release"], max(abs(a["release"][k] - b["release"][k]) for k in a["release"]))
        worst["names"] += len(new["goals"]) != len(old["goals"])
    return worst


def main(argv=None) -> int:
    from cell.blas import one_blas_thread

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for flag in ("plans", "windows", "jobs"):
        ap.add_argument(f"--{flag}", action="store_true")
    args = ap.parse_args(argv)
    every = not (args.plans or args.windows or args.jobs)
    record = json.loads(RECORD.read_text())
    with one_blas_thread():
        for flag, fn in (("plans", compare_plans), ("windows", compare_windows), ("jobs", compare_jobs)):
            if every or getattr(args, flag):
                print(flag, {k: float(v) for k, v in fn(record).items()}, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
