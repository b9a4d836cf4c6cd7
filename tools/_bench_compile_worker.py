"""One measurement of ``tools/bench_compile.py``, in a process of its own, against whichever ``cell`` is installed.

Run by the benchmark as ``PYTHON tools/_bench_compile_worker.py WHAT [ARGS]`` with PYTHON the interpreter of
one checkout's venv (the base's or this one's) and that checkout as the working directory; prints one JSON
line. It never puts this checkout on the path, so the base's interpreter measures the base's code.
"""

from __future__ import annotations

import json
import sys
import time

T0 = time.perf_counter()


def _plan_to_dict():
    try:  # after issue 13
        from cell.plan.output import plan_to_dict
    except ImportError:  # the base
        from cell.plan.report import plan_to_dict
    return plan_to_dict


def compile_(job_path: str) -> dict:
    from cell.blas import one_blas_thread
    from cell.plan import reset_caches
    from cell.task import compile_job, load_job  # the same names before and after issue 13's layering

    t_import = time.perf_counter() - T0
    job = load_job(job_path)
    with one_blas_thread():
        reset_caches()
        cpu = _cpu()
        t = time.perf_counter()
        compiled = compile_job(job)
        seconds = time.perf_counter() - t
        cpu = _cpu() - cpu  # this process and the scoring workers it forked (reaped by the end of the compile)
    return {"import_s": t_import, "compile_s": seconds, "cpu_s": cpu, "feasible": compiled.feasible,
            "ydot": [g.ydot for g in compiled.goals], "target": [g.target for g in compiled.goals],
            "windows": [[[w.lo, w.hi] for w in g.windows] for g in compiled.goals],
            "margin": [g.plan.objective if g.plan is not None else None for g in compiled.goals]}


def compile_cached(job_path: str, cache_dir: str) -> dict:
    """This checkout only: a compile through a compile cache in ``cache_dir`` (filled by an earlier call)."""
    from cell.blas import one_blas_thread
    from cell.plan import reset_caches
    from cell.task import compile_job, load_job
    from cell.task.compile.cache import CompileCache

    job = load_job(job_path)
    with one_blas_thread():
        reset_caches()
        t = time.perf_counter()
        compiled = compile_job(job, cache=CompileCache(cache_dir))
        seconds = time.perf_counter() - t
    return {"compile_s": seconds, "cached": compiled.cached}


def recompile_moved(project: str, cache_dir: str) -> dict:
    """This checkout only: ``sort_three`` of a copy of the project compiled through an empty cache, then again after
    pallet_C moved by 1 mm (the other goals keep their plans and sweep their flights against the moved pallet only)."""
    from pathlib import Path

    from cell.blas import one_blas_thread
    from cell.plan import reset_caches
    from cell.task import compile_job, load_job
    from cell.task.compile.cache import CompileCache

    root = Path(project)
    layout = root / "layouts" / "paper_cell.yaml"
    out = {}
    with one_blas_thread():
        for step in ("first", "moved"):
            if step == "moved":
                layout.write_text(layout.read_text().replace("x_mm: -494.8492, y_mm: 125.1508", "x_mm: -495.8492, y_mm: 125.1508"))
            job = load_job(root / "tasks" / "sort_three.yaml")
            reset_caches()
            t = time.perf_counter()
            compiled = compile_job(job, cache=CompileCache(cache_dir))
            out[f"{step}_s"] = time.perf_counter() - t
            out[f"{step}_cached"] = compiled.cached
    return out


def _cpu() -> float:
    import resource

    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def plans(goals_json: str, repeats: str) -> dict:
    """Warm certified plans: per goal one call to warm up, then the fastest of ``repeats`` calls (the least disturbed
    by the other processes of a shared machine)."""
    import numpy as np

    from cell.blas import one_blas_thread
    from cell.plan import plan_convex
    from cell.plan.convex import ConvexOptions
    from cell.task import load_layout, load_part, throw_model

    model = throw_model(load_layout(), load_part())
    goals = json.loads(open(goals_json).read())["goals"]
    out_t, out_obj = [], []
    with one_blas_thread():
        for z in goals:
            z = np.asarray(z, float)
            res = plan_convex(model, z, ConvexOptions())
            times = []
            for _ in range(int(repeats)):
                t = time.perf_counter()
                res = plan_convex(model, z, ConvexOptions())
                times.append(time.perf_counter() - t)
            out_t.append(float(np.min(times)))
            out_obj.append(float(res.objective))
    return {"seconds": out_t, "objective": out_obj}


def plan_split() -> dict:
    """What a fresh ``cell plan --goal 0 0.4 150 0 --json`` spends on: imports, loading the cell, planning, output."""
    import io
    from contextlib import redirect_stdout

    t = time.perf_counter()
    import cell.cli  # noqa: F401
    import cell.plan  # noqa: F401  (what `plan` imports when it runs)
    import cell.task  # noqa: F401
    _plan_to_dict()
    cell.task.throw_model  # noqa: B018  (the loading side of `cell plan`, in either layout of the package)
    t_import = time.perf_counter() - t
    import numpy as np

    from cell.blas import one_blas_thread
    from cell.plan import plan_convex
    from cell.plan.convex import ConvexOptions
    from cell.task import load_layout, load_part, throw_model

    plan_to_dict = _plan_to_dict()

    t = time.perf_counter()
    model = throw_model(load_layout(), load_part())
    t_load = time.perf_counter() - t
    with one_blas_thread():
        t = time.perf_counter()
        res = plan_convex(model, np.array([0.0, 0.4, np.radians(150.0), 0.0]), ConvexOptions())
        t_plan = time.perf_counter() - t
        t = time.perf_counter()
        with redirect_stdout(io.StringIO()):
            print(json.dumps(plan_to_dict(res, model), allow_nan=False))
        t_out = time.perf_counter() - t
        t = time.perf_counter()
        plan_convex(model, np.array([0.0, 0.4, np.radians(150.0), 0.0]), ConvexOptions())
        t_warm = time.perf_counter() - t
    cvxpy_loaded = "cvxpy" in sys.modules
    return {"import_s": t_import, "load_s": t_load, "plan_s": t_plan, "output_s": t_out, "warm_plan_s": t_warm,
            "cvxpy_imported": cvxpy_loaded, "interpreter_to_here_s": time.perf_counter() - T0}


def import_cvxpy() -> dict:
    t = time.perf_counter()
    import cvxpy  # noqa: F401

    return {"import_s": time.perf_counter() - t}


if __name__ == "__main__":
    what, *args = sys.argv[1:]
    fn = {"compile": compile_, "compile_cached": compile_cached, "recompile_moved": recompile_moved, "plans": plans,
          "plan_split": plan_split, "import_cvxpy": import_cvxpy}[what]
    print(json.dumps(fn(*args)))
