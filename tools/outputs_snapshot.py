"""Record what the `cell` commands print and log, and compare two records: a refactor must change neither.

    python tools/outputs_snapshot.py record OUT_DIR [--repo CHECKOUT] [--only PREFIX]
    python tools/outputs_snapshot.py compare OLD_DIR NEW_DIR

``record`` runs, from ``CHECKOUT`` (default: this one; e.g. an unpacked
``git archive`` of the base commit), ``cell plan``, ``cell throw``,
``cell compile`` (every task), ``cell run`` (the two jobs of the paper),
``cell validate`` on every broken input, ``cell schema`` and a two-sample
``cell sweep``, each with ``--json`` where it has one, and writes their exit
codes, stdout and stderr, and every payload of the run logs (decoded by
:mod:`cell.log.read`), to ``OUT_DIR/record.json``. ``compare`` prints every
difference but wall-clock fields (``*_time_s``, ``timing_s``, the log's start
time) and the paths of the two records, and exits 1 when there is one.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

WALL_CLOCK_KEYS = {"solve_time_s", "compile_time_s", "wall_time_s", "timing_s", "started_utc", "timing"}
NOT_COMPARED = WALL_CLOCK_KEYS | {"args"}  # the command line names the record's own folder

PAPER_GOAL = ["0", "0.4", "150", "0"]
COMMANDS = {
    "plan_convex": ["plan", "--goal", *PAPER_GOAL, "--json"],
    "plan_sqp": ["plan", "--goal", *PAPER_GOAL, "--method", "sqp", "--json"],
    "plan_out_of_reach": ["plan", "--goal", "0", "0.4", "150", "4", "--json"],
    "plan_infeasible_grasp": ["plan", "--goal", "0.05", "0.05", "150", "0", "--json"],
    "plan_sqp_infeasible": ["plan", "--goal", "0.05", "0.05", "150", "0", "--method", "sqp", "--starts", "4", "--json"],
    "plan_ydot_window": ["plan", "--ydot-window", "0", "0.4", "150", "--json"],
    "throw": ["throw", "--goal", *PAPER_GOAL, "--seed", "0", "--json"],
    "throw_out_of_reach": ["throw", "--goal", "0", "0.4", "150", "4", "--trials", "2", "--json"],
    "compile_paper_throw": ["compile", "tasks/paper_throw.yaml", "--json"],
    "compile_sort_three": ["compile", "tasks/sort_three.yaml", "--json"],
    "compile_assemble_ht": ["compile", "tasks/assemble_ht.yaml", "--json"],
    "compile_sort_three_table": ["compile", "tasks/sort_three.yaml"],
    "schema": ["schema"],
    "schema_ranges": ["schema", "ranges"],
    "validate_good": ["validate", "tasks/sort_three.yaml", "tasks/assemble_ht.yaml", "layouts/paper_cell.yaml",
                      "parts/block.yaml", "parts/h_part.yaml", "parts/t_part.yaml"],
}
RUNS = {"run_sort_three": "tasks/sort_three.yaml", "run_assemble_ht": "tasks/assemble_ht.yaml"}
SWEEP = ["sweep", "tasks/sort_three.yaml", "--samples", "2", "--workers", "1", "--seed", "0", "--json"]


def _cell(repo: Path, args: list[str], out: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(repo), CELL_DEBUG="")
    env.pop("CELL_DEBUG")
    done = subprocess.run([sys.executable, "-m", "cell", *args], cwd=repo, env=env, capture_output=True, text=True)
    def plain(text: str) -> str:  # the paths of this record and this checkout, and wall-clock times in tables
        text = text.replace(str(out), "<OUT>").replace(str(repo), "<REPO>").replace(str(repo.parent) + "/", "<PARENT>/")
        return re.sub(r"compiled in [0-9.]+ s", "compiled in <T> s", text)

    try:
        stdout = json.loads(plain(done.stdout))
    except ValueError:
        stdout = plain(done.stdout)
    return {"args": args, "exit": done.returncode, "stdout": stdout, "stderr": plain(done.stderr)}


def _payloads(repo: Path, log: Path) -> list:
    """Every message of ``log`` as [topic, log_time, payload] (protobuf: the hash of its deterministic bytes)."""
    sys.path.insert(0, str(repo))
    from cell.log.read import iter_log

    rows = []
    for m in iter_log(log):
        if m.encoding == "json":
            payload = m.message
        else:
            payload = hashlib.sha256(m.message.SerializeToString(deterministic=True)).hexdigest()
        rows.append([m.topic, m.log_time, payload])
    return rows


def record(out: Path, repo: Path, only: str | None = None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    result = {}
    for name, args in COMMANDS.items():
        if only and not name.startswith(only):
            continue
        result[name] = _cell(repo, args, out)
        print(f"{name}: exit {result[name]['exit']}", flush=True)
    for broken in sorted((repo / "tests" / "broken").glob("*.yaml")):
        name = f"validate_{broken.stem}"
        if not only or name.startswith(only):
            result[name] = _cell(repo, ["validate", str(broken.relative_to(repo))], out)
    for name, job in RUNS.items():
        if only and not name.startswith(only):
            continue
        log = out / f"{name}.mcap"
        result[name] = _cell(repo, ["run", job, "-o", str(log), "--seed", "0", "--json", "--force"], out)
        result[name]["payloads"] = _payloads(repo, log)
        result[name]["inspect"] = _cell(repo, ["inspect", str(log), "--json"], out)
        print(f"{name}: exit {result[name]['exit']}, {len(result[name]['payloads'])} messages", flush=True)
    if not only or "sweep".startswith(only):
        result["sweep"] = _cell(repo, [*SWEEP, "-o", str(out / "sweep.jsonl")], out)
        print(f"sweep: exit {result['sweep']['exit']}", flush=True)
    (out / "record.json").write_text(json.dumps(result, indent=1, sort_keys=True))


def _strip(value):
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in NOT_COMPARED}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _diff(a, b, where: str, found: list[str]) -> None:
    if len(found) > 200:
        return
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                found.append(f"{where}.{k}: {'only new' if k not in a else 'only old'}")
            else:
                _diff(a[k], b[k], f"{where}.{k}", found)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            found.append(f"{where}: {len(a)} items → {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            _diff(x, y, f"{where}[{i}]", found)
    elif a != b:
        found.append(f"{where}: {json.dumps(a)[:160]} → {json.dumps(b)[:160]}")


def compare(old: Path, new: Path) -> int:
    a = _strip(json.loads((old / "record.json").read_text()))
    b = _strip(json.loads((new / "record.json").read_text()))
    a = {k: v for k, v in a.items() if k in b}  # a record of some commands only (--only) is compared on those
    found: list[str] = []
    _diff(a, b, "", found)
    for line in found:
        print(line)
    print(f"{len(found)} differences" if found else "identical (but wall-clock fields)")
    return 1 if found else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    r = sub.add_parser("record")
    r.add_argument("out", type=Path)
    r.add_argument("--repo", type=Path, default=Path(__file__).resolve().parents[1])
    r.add_argument("--only", help="record only the commands whose name starts with this (e.g. compile, validate, run)")
    c = sub.add_parser("compare")
    c.add_argument("old", type=Path)
    c.add_argument("new", type=Path)
    args = parser.parse_args()
    if args.what == "record":
        record(args.out.resolve(), args.repo.resolve(), args.only)
        return 0
    return compare(args.old, args.new)


if __name__ == "__main__":
    sys.exit(main())
