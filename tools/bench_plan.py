"""Benchmark the planners: the convex phase-plane planner, our SLSQP and CasADi + IPOPT.

Run: ``python tools/bench_plan.py [--section all|nlp|convex] [--goals 20] [--starts 16] [--seed 0]
[--repeats 3] [--convex-goals N] [--quick]`` (default: both sections, ~3.5 min on 2 cores;
``--quick`` ~30 s).

What is measured (``--section nlp``: SLSQP vs IPOPT on the paper's NLP)
-----------------------------------------------------------------------
* A seeded suite of reachable goals: releases u = (θ_t, θ̇_t, r, t_f) drawn in a
  plausible box, mapped to goals z = flight_map(u), kept when ``plan_sqp``
  (default options, refinement included) returns a feasible plan. The paper's
  goal (0, 0.4 m, 150°, 0) is always first. ``plan_sqp`` is timed per goal.
* For each goal, each feasible flight-inverse root and each objective
  (``maxmin``, ``paper``): ONE knots-only ``ThrowNLP`` (refine_rounds = 0) and ONE
  list of starting motions (``random_start`` with a seeded rng; the same
  motions for both objectives, with margins set by ``with_margins``), solved by
    ours      ``solve_once`` — scipy SLSQP, analytic Jacobians;
    ipopt     the same NLP rebuilt symbolically in CasADi (SX) from the NLP's own
              arrays (P, dP, ddP, P0, coeffs, G, bounds); exact Hessian;
    ipopt-lm  the same with ``hessian_approximation = limited-memory``.
  The CasADi constraints and their Jacobian are checked against ``nlp.eq``/
  ``nlp.ineq``(``_jac``) once per NLP; the nlpsol build is timed apart.
  Timings are wall-clock per start, single-threaded BLAS for both.
* Every solution is verified densely (``verify``); its objective is
  ``nlp.objective_value(check.margins_normalised)``, the same number for every
  solver. A start is *converged* when the solver says so, *feasible* when it
  also passes the dense check.
* Reported: per goal the median solve time per start, best objective,
  converged / feasible counts, time ratio ours / IPOPT; suite medians; the
  spread of local optima over starts (the paper's Fig. 5); how many
  knots-only solutions violate a constraint between knots; why starts failed;
  for ``paper``, the symptoms of maximising a convex function; and where the
  time goes (SLSQP's compiled core vs our callbacks vs scipy's wrapper).

What is measured (``--section convex``: issue 3, item 9)
-------------------------------------------------------
On the same seeded suite (and, reported apart, a few goals that need a wind-up:
releases pointing down, θ_t ≈ −1 rad, θ̇_t ≈ 8 rad/s), in one process:
    convex    ``plan_convex(model, goal, ConvexOptions())`` — start-angle search,
              the K = 100 solve, B-spline fit and SLSQP polish; one warm-up call
              per goal (cvxpy compiles a new program shape once per process, timed
              apart from a cold start), then the median of ``--repeats`` calls;
    SQP-64    ``plan_sqp(SQPOptions(starts=64, seed))`` (refinement included), one run;
    warm      ``solve_from`` one SLSQP start from the convex plan's (ctrl, Δt);
    IPOPT-64  CasADi + IPOPT (exact Hessian) on the knots-only NLP from the same 64
              starts plan_sqp draws (its rng replayed); best dense-feasible start;
              time = CasADi build + every solve.
For each: objective (dense), smallest normalised margin, its gap to the
release-instant certificate (``release_bound`` for the release the plan uses),
dense feasibility; per-goal rows, suite medians, time ratios, the worst
convex − best SQP-64 objective and the count of goals within 1e-4. Then where
``plan_convex``'s time goes (probes in ``tools/_bench_probe.py`` wrap cvxpy,
Clarabel and the planner's steps; ``cell`` is not modified) on the paper's goal
and on a wind-up goal, and how its time scales with K and the search grid.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # single-threaded, both solvers alike
    os.environ.setdefault(_var, "1")

from dataclasses import replace

import casadi as ca
import clarabel
import cvxpy as cp
import numpy as np
import scipy

import cell.plan.phase_plane as pp_mod
import cell.plan.phase_plane_conic as conic_mod
from cell.model import GROUPS, flight_map, throw_constraints
from cell.plan import ConvexOptions, NLPOptions, PhasePlaneOptions, PlanStatus, SQPOptions, ThrowNLP, plan_convex, plan_sqp, verify
from cell.plan.certificate import release_bound
from cell.plan.nlp import MARGIN_CAP
from cell.plan.sqp import release_reproduces_goal, solve_from, solve_once, trajectory_of

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tools/_bench_probe.py, also when imported from elsewhere
from _bench_probe import probing  # noqa: E402

PAPER_GOAL = np.array([0.0, 0.4, np.radians(150.0), 0.0])
U_BOX = (np.array([0.0, 4.0, 0.15, 0.12]), np.array([0.9, 11.0, 0.29, 0.5]))  # θ_t, θ̇_t, r, t_f
IPOPT_VARIANTS = {"ipopt": {}, "ipopt-lm": {"ipopt.hessian_approximation": "limited-memory"}}
SOLVERS = ("ours", *IPOPT_VARIANTS)
IPOPT_BASE = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-9, "ipopt.max_iter": 1000}
SAME = 1e-4  # objectives within this are the same local optimum


def load_model():
    try:
        from cell.task import DEFAULT_LAYOUT, DEFAULT_PART, load_layout, load_part, throw_model

        return throw_model(load_layout(), load_part()), f"cell.task.files.load ({Path(DEFAULT_LAYOUT).name}, {Path(DEFAULT_PART).name})"
    except Exception as e:  # the loader is being written concurrently
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
        from conftest import hand_model

        return hand_model(), f"tests/conftest.py::hand_model (cell.task.files.load failed: {e})"


# ----------------------------------------------------------------------------- CasADi twin


def casadi_nlp(nlp: ThrowNLP):
    """The NLP of ``nlp`` as CasADi SX expressions: (x, f, g) with g = [eq; ineq]."""
    n, nc = nlp.n, nlp.n + 3
    x = ca.SX.sym("x", nlp.size)
    ctrl, dt, m, s = x[:nc], x[nlp.i_dt], x[nlp.i_m : nlp.i_m + 6], x[nlp.i_s]
    sp = lambda a: ca.sparsify(ca.DM(np.atleast_2d(a)))  # noqa: E731 -- keep B-spline zeros structural
    th = ca.mtimes(sp(nlp.P), ctrl)
    w = ca.mtimes(sp(nlp.dP), ctrl) / dt
    a = ca.mtimes(sp(nlp.ddP), ctrl) / dt**2
    p = nlp.P.shape[0]
    F = ca.horzcat(a, w**2, w, ca.cos(th), ca.sin(th), th, ca.DM.ones(p))  # (p, 7) features
    C, G, grasp = nlp.cons.coeffs, nlp.G, nlp.grasp
    S = ca.mtimes(F, sp(C.T)) - ca.repmat(ca.mtimes(sp(G), m).T, p, 1)  # (p, k) slack − margin
    th0 = ca.mtimes(sp(nlp.P0), ctrl)
    f0 = ca.vertcat(0, 0, 0, ca.cos(th0), ca.sin(th0), th0, 1)  # at rest: θ̇ = θ̈ = 0
    static = ca.mtimes(sp(C[grasp]), f0) - ca.mtimes(sp(G[grasp]), m)
    ineq = [ca.vec(S.T), static]  # row-major like numpy's ravel
    if nlp.options.objective == "maxmin":
        ineq.append(m - s)
        f = -(s + nlp.options.tie_break * ca.sum1(m))
    else:
        f = -0.5 * ca.dot(m, m)
    eq = ca.vertcat(
        ctrl[2] - ctrl[0],
        (ctrl[n] + 4 * ctrl[n + 1] + ctrl[n + 2]) / 6 - nlp.theta_t,
        (ctrl[n + 2] - ctrl[n]) / 2 - dt * nlp.theta_dot_t,
    )
    return x, f, ca.vertcat(eq, *ineq)


class IpoptTwin:
    def __init__(self, nlp: ThrowNLP, extra_opts):
        t0 = time.perf_counter()
        x, f, g = casadi_nlp(nlp)
        self.solver = ca.nlpsol("ipopt", "ipopt", {"x": x, "f": f, "g": g}, {**IPOPT_BASE, **extra_opts})
        self.build_s = time.perf_counter() - t0
        self.g_fun = ca.Function("g", [x], [g, ca.jacobian(g, x)])  # for the cross-check only
        lo, hi = np.array(nlp.bounds()).T
        self.args = {"lbx": lo, "ubx": hi, "lbg": np.zeros(g.numel()), "ubg": np.r_[np.zeros(3), np.full(g.numel() - 3, np.inf)]}
        self.nlp = nlp

    def mismatch(self, x) -> tuple[float, float]:
        """max |CasADi − ours| of the constraints and of their Jacobian at x."""
        g, jac = (np.asarray(v) for v in self.g_fun(x))
        ours_g = np.concatenate([self.nlp.eq(x), self.nlp.ineq(x)])
        ours_j = np.vstack([self.nlp.eq_jac(x), self.nlp.ineq_jac(x)])
        return float(np.max(np.abs(g.ravel() - ours_g))), float(np.max(np.abs(jac - ours_j)))

    def solve(self, x0):
        t0 = time.perf_counter()
        sol = self.solver(x0=x0, **self.args)
        st = dict(self.solver.stats(), wall=time.perf_counter() - t0)
        return np.asarray(sol["x"]).ravel(), bool(st["success"]), int(st["iter_count"]), st


# ----------------------------------------------------------------------------- one start


def record(model, nlp, x0, x, converged, iterations, seconds, message=""):
    check = verify(model, nlp.radius, trajectory_of(nlp, x))
    _, dt, m, _ = nlp.split(x)
    return {
        "t": seconds, "conv": converged, "feas": converged and check.feasible, "it": iterations,
        "obj": nlp.objective_value(check.margins_normalised), "dense_min": float(check.margins_normalised.min()),
        "worst": min(check.reports, key=lambda r: r.normalised).name, "m": np.array(m), "m0": np.array(nlp.split(x0)[2]), "dt": float(dt),
        "min_acc": float(check.samples.theta_ddot.min()), "msg": message, "duration": float(dt * nlp.n),
    }


def run_goal(model, objective, motions_by_root, sqp_opts, twins_opts, acc):
    """All starts of one goal and objective; returns per-solver lists of start records (IPOPT stats into acc)."""
    out = {s: [] for s in SOLVERS}
    nlp_opts = NLPOptions(objective=objective)
    for u, motions in motions_by_root:
        nlp = ThrowNLP(model, u, nlp_opts)
        twins = {name: IpoptTwin(nlp, o) for name, o in twins_opts.items()}
        for name, tw in twins.items():
            acc["build"][name].append(tw.build_s)
            acc["mismatch"] = np.maximum(acc["mismatch"], tw.mismatch(nlp.with_margins(*motions[0])))
        for ctrl, dt in motions:
            x0 = nlp.with_margins(ctrl, dt)
            t0 = time.perf_counter()
            x, ok, it, msg = solve_once(nlp, x0, sqp_opts)
            out["ours"].append(record(model, nlp, x0, x, ok, it, time.perf_counter() - t0, msg))
            for name, tw in twins.items():
                x, ok, it, st = tw.solve(x0)
                out[name].append(record(model, nlp, x0, x, ok, it, st["wall"], st["return_status"]))
                acc["stats"][name].append(st)
    return out


# ----------------------------------------------------------------------------- the suite


def timed_plan(model, z, opts):
    t0 = time.perf_counter()
    return plan_sqp(model, z, opts), time.perf_counter() - t0


def goal_suite(model, n_goals, rng, plan_opts):
    """[(goal, plan_sqp seconds)], the paper's goal first; reachable goals only."""
    suite, tried = [], 0
    while len(suite) < n_goals and tried < 5 * n_goals:
        z = PAPER_GOAL if tried == 0 else flight_map(rng.uniform(*U_BOX), model.d, model.gravity)
        tried += 1
        if not any(r.feasible for r in model.releases(z)):
            continue
        plan, seconds = timed_plan(model, z, plan_opts)
        if plan.status is PlanStatus.OPTIMAL and plan.feasible:
            suite.append((z, seconds))
    return suite, tried


def spread(objs):
    """Distinct optima (rounded to SAME), min/median/max, share within SAME of the best."""
    if not objs:
        return None
    o = np.asarray(objs)
    return len(np.unique(np.round(o / SAME))), o.min(), np.median(o), o.max(), float(np.mean(o >= o.max() - SAME))


def fmt_goal(z):
    return f"({z[0]:+.3f},{z[1]:+.3f},{np.degrees(np.angle(np.exp(1j * z[2]))):+5.0f}°,{z[3]:+.2f})"


def med(v):
    v = [a for a in v if np.isfinite(a)]
    return float(np.median(v)) if v else float("nan")


def report_objective(objective, suite, results, plan_times, solvers):
    print(f"\n=== objective: {objective} " + "=" * (98 - len(objective)))
    n = len(results[0]["ours"])
    print(f"{'':3}{'goal (x m, y m, φ, ẏ m/s)':31}{'plan':>7}  " + "".join(f"{s:^27}" for s in solvers) + "  ours/ipopt")
    print(f"{'#':3}{f'(N = {n} starts per goal)':31}{'ms':>7}  " + "".join(f"{'ms':>7}{'it':>5}{'best':>8}{'cv':>4}{'fs':>3}" for _ in solvers)
          + "".join(f"{'exact' if s == 'ipopt' else 'lm':>7}" for s in solvers[1:]))
    rows = []
    for i, ((z, _), res) in enumerate(zip(suite, results)):
        row = [plan_times[i] * 1e3]
        for s in solvers:
            recs = res[s]
            feas = [r["obj"] for r in recs if r["feas"]]
            row += [med([r["t"] for r in recs]) * 1e3, med([r["it"] for r in recs]), max(feas) if feas else np.nan,
                    sum(r["conv"] for r in recs), sum(r["feas"] for r in recs)]
        row += [row[1] / row[1 + 5 * j] for j in range(1, len(solvers))]  # ours / each IPOPT
        rows.append(row)
        print(f"{i:<3}{fmt_goal(z):31}" + _fmt_row(row, solvers))
    print(f"{'med':3}{'(median over the suite)':31}" + _fmt_row(list(np.nanmedian(np.array(rows), axis=0)), solvers))


def _fmt_row(row, solvers):
    s = f"{row[0]:7.0f}  "
    for j in range(len(solvers)):
        ms, it, best, cv, fs = row[1 + 5 * j : 6 + 5 * j]
        s += f"{ms:7.1f}{it:5.0f}{best:8.4f}{cv:4.0f}{fs:3.0f}"
    return s + "".join(f"{r:7.2f}" for r in row[1 + 5 * len(solvers) :])


def report_spread(objective, suite, results, solvers):
    print(f"\n--- {objective}: spread of local optima over converged starts (Fig. 5); objectives rounded to {SAME:g}")
    print(f"{'':3}" + "".join(f"{s:^40}" for s in solvers))
    print(f"{'#':3}" + "".join(f"{'#opt':>10}{'min':>8}{'med':>8}{'max':>8}{'@best':>6}" for _ in solvers))
    for i, res in enumerate(results):
        line = f"{i:<3}"
        for s in solvers:
            sp = spread([r["obj"] for r in res[s] if r["conv"]])
            line += f"{'(none converged)':>40}" if sp is None else f"{sp[0]:10d}{sp[1]:8.4f}{sp[2]:8.4f}{sp[3]:8.4f}{sp[4]:6.0%}"
        print(line)
    for s in solvers:
        sps = [spread([r["obj"] for r in res[s] if r["conv"]]) for res in results]
        sps = [p for p in sps if p]
        print(f"    {s:9}: median #distinct optima {np.median([p[0] for p in sps]):.0f}, median share of starts at the best "
              f"{np.median([p[4] for p in sps]):.0%}, goals where every converged start agrees: {sum(p[0] == 1 for p in sps)}/{len(sps)}")
    print(f"--- {objective}: knots-only solutions that violate a constraint between knots (dense grid, converged starts)")
    for s in solvers:
        conv = [r for res in results for r in res[s] if r["conv"]]
        bad = [r for r in conv if r["dense_min"] < 0]
        worst = min(bad, key=lambda r: r["dense_min"]) if bad else None
        tail = f", worst {worst['dense_min']:.4f} normalised ({worst['worst']})" if worst else ""
        print(f"    {s:9}: {len(bad)}/{len(conv)} dense-infeasible{tail}")
    print(f"--- {objective}: why starts did not converge")
    for s in solvers:
        fails = [r["msg"] for res in results for r in res[s] if not r["conv"]]
        tally = sorted(((fails.count(m), m) for m in set(fails)), reverse=True)
        near = sum(r["dense_min"] >= 0 and r["obj"] >= max(q["obj"] for q in res[s] if q["feas"]) - SAME
                   for res in results if any(q["feas"] for q in res[s]) for r in res[s] if not r["conv"])
        print(f"    {s:9}: {len(fails)} ({near} of them dense-feasible and at the best anyway) — "
              + ("; ".join(f"{c}× {m}" for c, m in tally) or "none"))
    if objective == "paper":
        print("--- paper: symptoms of maximising the convex ½d̃ᵀd̃ (converged starts)")
        for s in solvers:
            conv = [r for res in results for r in res[s] if r["conv"]]
            at0 = sum(np.any(r["m"] <= 1e-6) for r in conv)
            stuck = sum(np.any((r["m"] <= 1e-6) & (r["m0"] <= 1e-6)) for r in conv)
            cap = sum(np.any(r["m"] >= MARGIN_CAP - 1e-6) for r in conv)
            dtmin = sum(r["dt"] <= NLPOptions().dt_min * (1 + 1e-6) for r in conv)
            acc0 = sum(r["min_acc"] <= 0 for r in conv)
            zero_g = np.bincount([int(np.argmin(r["m"])) for r in conv], minlength=6)
            print(f"    {s:9}: some d̃ at its bound 0: {at0}/{len(conv)} ({stuck} of them 0 already at x0), at the cap {MARGIN_CAP:g}: {cap}, Δt at Δt_min: {dtmin}, "
                  f"θ̈ ≤ 0 somewhere: {acc0};\n{'':16}smallest margin is " + ", ".join(f"{g} {c}" for g, c in zip(GROUPS, zero_g) if c)
                  + f"; release time min/med/max {min(r['duration'] for r in conv) * 1e3:.0f}/"
                  f"{med([r['duration'] for r in conv]) * 1e3:.0f}/{max(r['duration'] for r in conv) * 1e3:.0f} ms")


def paper_comparison(model, opts_by_objective):
    """Our plan for the paper's goal beside the numbers the paper reports (Fig. 4): a comparison, not a target."""
    print("\n--- the paper's goal (0, 0.4 m, 150°, 0) beside the paper's Fig. 4: θ_0 -0.596 rad, t_t 0.199 s, "
          "(θ_t, θ̇_t) = (0.346 rad, 9.28 rad/s)")
    for objective, opts in opts_by_objective.items():
        plan = plan_sqp(model, PAPER_GOAL, opts)
        rel = plan.release
        print(f"    {objective:<7}: θ_0 {plan.start_theta:+.3f} rad, t_t {rel.time:.3f} s, θ_t {rel.theta:.3f} rad, "
              f"θ̇_t {rel.theta_dot:.3f} rad/s, r {rel.radius * 1e3:.1f} mm, t_f {rel.flight_time:.4f} s, "
              f"smallest margin {min(plan.margins_normalised, key=plan.margins_normalised.get)} "
              f"{min(plan.margins_normalised.values()):.3f}")


def anatomy(model, goal, sqp_opts, motions, acc, solvers):
    """Where the time goes, on the paper's goal (maxmin): per-call cost of our callbacks vs IPOPT's."""
    u = next(r.u for r in model.releases(goal) if r.feasible)
    nlp = ThrowNLP(model, u, NLPOptions())
    x0 = nlp.with_margins(*motions[0])
    calls = {k: [0, 0.0] for k in ("objective", "eq", "eq_jac", "ineq", "ineq_jac", "bounds")}
    core, t_tot, its = [0, 0.0], 0.0, 0

    def timed(f, slot):  # f, counting its calls and time into slot
        def call(*a):
            t0 = time.perf_counter()
            try:
                return f(*a)
            finally:
                slot[0] += 1
                slot[1] += time.perf_counter() - t0
        return call

    class Counting:  # nlp as solve_once sees it, each callback timed
        def __getattr__(self, name):
            return timed(getattr(nlp, name), calls[name]) if name in calls else getattr(nlp, name)

    import scipy.optimize._slsqp_py as slsqp_py  # time SLSQP's compiled core apart from scipy's Python wrapper

    raw = slsqp_py.slsqp
    slsqp_py.slsqp = timed(raw, core)
    try:
        for ctrl, dt in motions:
            t0 = time.perf_counter()
            its += solve_once(Counting(), nlp.with_margins(ctrl, dt), sqp_opts)[2]
            t_tot += time.perf_counter() - t0
    finally:
        slsqp_py.slsqp = raw
    n_rec = len(motions)
    cb = sum(v[1] for v in calls.values())
    print(f"\n--- where the time goes (paper goal, maxmin, {n_rec} starts, {nlp.ineq(x0).size} inequalities + 3 equalities, "
          f"{nlp.size} variables; means per start)")
    print(f"    ours      : {t_tot / its * 1e3:.2f} ms/iteration × {its / n_rec:.0f} it; SLSQP compiled core {core[1] / t_tot:.0%} "
          f"({core[0] / n_rec:.0f} calls × {core[1] / core[0] * 1e6:.0f} µs), our Python callbacks {cb / t_tot:.0%}, scipy's wrapper "
          f"{1 - (cb + core[1]) / t_tot:.0%};\n{'':16}callbacks: " + ", ".join(f"{k} {v[0] / n_rec:.0f}×{v[1] / max(v[0], 1) * 1e6:.0f}µs" for k, v in calls.items()))
    for s in solvers[1:]:
        st = acc["stats"][s][:n_rec]  # the paper goal's starts come first
        it = sum(x["iter_count"] for x in st)
        wall = sum(x["wall"] for x in st)
        cbk = sum(v for x in st for k, v in x.items() if k.startswith("t_wall_nlp_"))
        ncall = {k[7:]: np.mean([x[k] for x in st]) for k in st[0] if k.startswith("n_call_nlp_")}
        print(f"    {s:9} : {wall / it * 1e3:.2f} ms/iteration × {it / len(st):.0f} it; CasADi callbacks "
              f"{cbk / wall:.0%} of IPOPT's time; calls/start " + ", ".join(f"{k} {v:.0f}" for k, v in ncall.items())
              + f"; build {np.median(acc['build'][s]) * 1e3:.0f} ms/NLP (median), {sum(acc['build'][s]):.1f} s total")


# ----------------------------------------------------------------------------- convex planner vs SQP-64 vs IPOPT-64

CONVEX_STARTS = 64  # the SQP's and IPOPT's random starts in the convex section (issue 3, item 9)
OBJ_TOL = 1e-4  # done-when: convex objective ≥ best of 64 SQP starts − this
TARGET_MS = 50.0  # done-when: median plan_convex time for K = 100 on the 2-core machine
# releases (θ_t, θ̇_t, r, t_f) behind the wind-up goals: released pointing down, the arm must swing back first
WINDUP_RELEASES = ((-1.0, 8.0, 0.25, 0.30), (-0.9, 7.5, 0.20, 0.25), (-1.1, 8.5, 0.27, 0.35))


def release_u(release) -> np.ndarray:
    return np.array([release.theta, release.theta_dot, release.radius, release.flight_time])


def bound_of(model, u) -> float:
    """The release-instant certificate: no motion ending at release u has a larger smallest margin."""
    return float(release_bound(throw_constraints(model, float(u[2])), float(u[0]), float(u[1])).upper_bound)


def plan_entry(model, res, seconds, **extra):
    """objective, smallest normalised margin, certificate and gap of a PlanResult."""
    if res.release is None or res.margins_normalised is None:
        return {"t": seconds, "obj": np.nan, "min": np.nan, "ub": np.nan, "gap": np.nan, "feas": False, **extra}
    u = release_u(res.release)
    smallest = float(min(res.margins_normalised.values()))
    ub = bound_of(model, u)
    return {"t": seconds, "obj": float(res.objective), "min": smallest, "ub": ub, "gap": ub - smallest,
            "feas": bool(res.feasible), "u": u, **extra}


def timed_convex(model, z, opts, repeats):
    """plan_convex: one warm-up call (compiles any new cvxpy program shape), then the median of ``repeats`` calls."""
    t0 = time.perf_counter()
    res = plan_convex(model, z, opts)
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = plan_convex(model, z, opts)
        times.append(time.perf_counter() - t0)
    timed_convex.fastest = min(times, default=first)
    return res, first, float(np.median(times))


def sqp_start_points(model, z, starts, seed):
    """The starting points plan_sqp(SQPOptions(starts, seed)) draws: [(u, [x0, ...])] per usable root, same rng order."""
    rng = np.random.default_rng(seed)
    out = []
    for root in (r for r in model.releases(z) if r.feasible):
        base = ThrowNLP(model, root.u, NLPOptions())
        out.append((root.u, [base.random_start(rng) for _ in range(starts)]))
    return out


def run_convex_goal(model, z, args, acc):
    """The four planners on one goal: convex, SQP-64, SQP warm-started from the convex plan, IPOPT-64."""
    row = {"z": z, "roots": sum(r.feasible for r in model.releases(z))}
    res, first, t = timed_convex(model, z, ConvexOptions(), args.repeats)
    traj = res.trajectory
    row["convex"] = plan_entry(model, res, t, first=first, fastest=timed_convex.fastest, solves=res.stats.starts,
                               seg=traj.n_segments if traj else 0, reported_gap=res.certificate.gap if res.certificate else np.nan,
                               windup=bool(res.samples is not None and res.samples.theta_dot.min() < -0.1))
    # (b) the paper's SQP, 64 seeded random starts, refinement included
    t0 = time.perf_counter()
    sqp = plan_sqp(model, z, SQPOptions(starts=CONVEX_STARTS, seed=args.seed))
    row["sqp"] = plan_entry(model, sqp, time.perf_counter() - t0, nfeas=sqp.stats.feasible, nstarts=sqp.stats.starts)
    # (c) SQP warm-started from the convex plan (one start, refinement included)
    row["warm"] = {"t": np.nan, "obj": np.nan, "min": np.nan, "ub": np.nan, "gap": np.nan, "feas": False}
    if traj is not None:
        u = release_u(res.release)
        nlp_opts = NLPOptions(n_segments=traj.n_segments)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            nlp = ThrowNLP(model, u, nlp_opts)
            sol = solve_from(model, u, nlp.with_margins(traj.ctrl, traj.dt), SQPOptions(nlp=nlp_opts, starts=1))
            times.append(time.perf_counter() - t0)
        smallest = float(sol.check.margins_normalised.min())
        ub = bound_of(model, u)
        row["warm"] = {"t": float(np.median(times)), "obj": float(sol.objective), "min": smallest, "ub": ub, "gap": ub - smallest,
                       "feas": bool(sol.converged and sol.check.feasible and release_reproduces_goal(model, z, u, sol)),
                       "it": sol.iterations}
    # (d) CasADi + IPOPT (exact Hessian) on the knots-only NLP from the same 64 starts as (b)
    best, nfeas, t_solve, t_build, n = None, 0, 0.0, 0.0, 0
    for u, x0s in sqp_start_points(model, z, CONVEX_STARTS, args.seed):
        nlp = ThrowNLP(model, u, NLPOptions())
        tw = IpoptTwin(nlp, IPOPT_VARIANTS["ipopt"])
        t_build += tw.build_s
        acc["mismatch"] = np.maximum(acc["mismatch"], tw.mismatch(x0s[0]))
        for x0 in x0s:
            x, ok, it, st = tw.solve(x0)
            rec = record(model, nlp, x0, x, ok, it, st["wall"], st["return_status"])
            t_solve += st["wall"]
            n += 1
            nfeas += rec["feas"]
            if rec["feas"] and (best is None or rec["obj"] > best[0]["obj"]):
                best = (rec, u)
    if best is None:
        row["ipopt"] = {"t": t_solve + t_build, "obj": np.nan, "min": np.nan, "ub": np.nan, "gap": np.nan, "feas": False}
    else:
        rec, u = best
        ub = bound_of(model, u)
        row["ipopt"] = {"t": t_solve + t_build, "obj": rec["obj"], "min": rec["dense_min"], "ub": ub, "gap": ub - rec["dense_min"],
                        "feas": True}
    row["ipopt"].update(nfeas=nfeas, nstarts=n, build=t_build, solve=t_solve)
    return row


METHODS_CX = ("convex", "sqp", "warm", "ipopt")
LABELS_CX = {"convex": "convex", "sqp": f"SQP-{CONVEX_STARTS}", "warm": "SQP warm", "ipopt": f"IPOPT-{CONVEX_STARTS}"}


def _fs(m, e):
    if m in ("sqp", "ipopt"):
        return f"{e.get('nfeas', 0):>3d}/{e.get('nstarts', 0):<2d}"
    return "   yes" if e["feas"] else "    NO"


def report_convex(rows, title):
    n = len(rows)
    print(f"\n--- {title}: times (ms; convex and warm = median of the repeats after a warm-up call, SQP-{CONVEX_STARTS} and "
          f"IPOPT-{CONVEX_STARTS} = one run of all starts, IPOPT incl. its CasADi build)")
    print(f"{'#':3}{'goal (x m, y m, φ, ẏ m/s)':31}{'convex':>8}{'1st':>7}{'solves':>7}{'seg':>4}{'wind':>5}"
          f"{LABELS_CX['sqp']:>9}{LABELS_CX['warm']:>9}{LABELS_CX['ipopt']:>9}{'build':>7}   {'sqp/cv':>7}{'ipopt/cv':>9}{'warm/cv':>8}")
    T = []
    for i, r in enumerate(rows):
        c = r["convex"]
        t = [c["t"], c["first"], r["sqp"]["t"], r["warm"]["t"], r["ipopt"]["t"], r["ipopt"]["build"]]
        ratios = [r["sqp"]["t"] / c["t"], r["ipopt"]["t"] / c["t"], r["warm"]["t"] / c["t"]]
        T.append(t + ratios + [c["solves"], c["seg"]])
        print(f"{i:<3}{fmt_goal(r['z']):31}{t[0] * 1e3:8.1f}{t[1] * 1e3:7.0f}{c['solves']:7d}{c['seg']:4d}{'yes' if c['windup'] else '-':>5}"
              f"{t[2] * 1e3:9.0f}{t[3] * 1e3:9.1f}{t[4] * 1e3:9.0f}{t[5] * 1e3:7.0f}   {ratios[0]:7.1f}{ratios[1]:9.1f}{ratios[2]:8.2f}")
    T = np.array(T)
    md = np.median(T, axis=0)
    print(f"{'med':3}{f'(median over {n} goals)':31}{md[0] * 1e3:8.1f}{md[1] * 1e3:7.0f}{md[9]:7.0f}{md[10]:4.0f}{'':5}"
          f"{md[2] * 1e3:9.0f}{md[3] * 1e3:9.1f}{md[4] * 1e3:9.0f}{md[5] * 1e3:7.0f}   {md[6]:7.1f}{md[7]:9.1f}{md[8]:8.2f}")
    print(f"{'min':3}{'(worst goal for the ratios)':31}{'':8}{'':7}{'':7}{'':4}{'':5}{'':9}{'':9}{'':9}{'':7}   "
          f"{T[:, 6].min():7.1f}{T[:, 7].min():9.1f}{T[:, 8].max():8.2f}")

    print(f"--- {title}: objective (maxmin, dense), smallest normalised margin, gap = certificate bound − smallest, "
          f"dense feasibility (SQP/IPOPT: feasible starts)")
    hdr = "".join(f"{LABELS_CX[m]:^33}" for m in METHODS_CX)
    print(f"{'#':3}{'bound':>8}  {hdr}{'cv−sqp':>9}")
    print(f"{'':3}{'':8}  " + "".join(f"{'obj':>8}{'min':>8}{'gap':>10}{'fs':>7}" for _ in METHODS_CX) + f"{'':9}")
    for i, r in enumerate(rows):
        line = f"{i:<3}{r['convex']['ub']:8.4f}  "
        for m in METHODS_CX:
            e = r[m]
            line += f"{e['obj']:8.4f}{e['min']:8.4f}{e['gap']:10.2e}{_fs(m, e):>7}"
        print(line + f"{r['convex']['obj'] - r['sqp']['obj']:+9.1e}")
    med_line = f"{'med':3}{np.nanmedian([r['convex']['ub'] for r in rows]):8.4f}  "
    for m in METHODS_CX:
        med_line += (f"{np.nanmedian([r[m]['obj'] for r in rows]):8.4f}{np.nanmedian([r[m]['min'] for r in rows]):8.4f}"
                     f"{np.nanmedian([r[m]['gap'] for r in rows]):10.2e}{'':7}")
    print(med_line)

    d_sqp = np.array([r["convex"]["obj"] - r["sqp"]["obj"] for r in rows])
    d_ip = np.array([r["convex"]["obj"] - r["ipopt"]["obj"] for r in rows])
    d_warm = np.array([r["warm"]["obj"] - r["convex"]["obj"] for r in rows])
    ok = np.sum(d_sqp >= -OBJ_TOL)  # NaN (SQP found nothing) counts as a failure of the comparison, shown below
    no_sqp = int(np.sum(~np.isfinite([r["sqp"]["obj"] for r in rows])))
    print(f"    convex − best SQP-{CONVEX_STARTS}: worst {np.nanmin(d_sqp):+.2e}, best {np.nanmax(d_sqp):+.2e}; goals with convex ≥ "
          f"SQP-{CONVEX_STARTS} − {OBJ_TOL:g}: {ok}/{n}" + (f" (SQP-{CONVEX_STARTS} infeasible on {no_sqp})" if no_sqp else ""))
    print(f"    convex − best IPOPT-{CONVEX_STARTS}: worst {np.nanmin(d_ip):+.2e}; SQP warm − convex: worst {np.nanmin(d_warm):+.2e}, "
          f"best {np.nanmax(d_warm):+.2e}; convex dense-feasible {sum(r['convex']['feas'] for r in rows)}/{n}, "
          f"warm {sum(r['warm']['feas'] for r in rows)}/{n}")
    mine = np.array([max(r["convex"]["gap"], 0.0) - r["convex"]["reported_gap"] for r in rows])
    print(f"    convex gap: median {np.nanmedian([r['convex']['gap'] for r in rows]):.1e}, max {np.nanmax([r['convex']['gap'] for r in rows]):.1e}; "
          f"goals certified (gap ≤ 1e-3) {sum(r['convex']['gap'] <= 1e-3 for r in rows)}/{n}; |bench gap − result.certificate.gap| "
          f"≤ {np.nanmax(np.abs(mine)):.1e}; goals with > 1 usable release root: {sum(r['roots'] > 1 for r in rows)}")
    speed = np.array([r["sqp"]["t"] / r["convex"]["t"] for r in rows])
    print(f"    convex median {np.median(T[:, 0]) * 1e3:.1f} ms (target < {TARGET_MS:.0f} ms), max {T[:, 0].max() * 1e3:.1f} ms "
          f"(fastest repeat of each goal: median {np.median([r['convex']['fastest'] for r in rows]) * 1e3:.1f} ms); "
          f"SQP-{CONVEX_STARTS} / convex ≥ 10 on {np.sum(speed >= 10)}/{n} goals (median {np.median(speed):.0f}×, "
          f"worst {speed.min():.1f}×); ratio of the medians {np.median(T[:, 2]) / np.median(T[:, 0]):.0f}×")
    return T


def _pp_row(label, probe, tag):
    k, s = probe.by_tag(tag)
    calls = [c for c in probe.pp_calls if c["tag"] == tag]
    if not calls:
        return
    wall_pp = sum(c["wall"] for c in calls)
    loops = [lp for c in calls for lp in c["loops"]]
    tb = [n for bound, n in loops if bound]
    over_stat, over_true = s["wall"] - s["clarabel"], s["wall"] - s["solve"] - s["setup"]
    print(f"    {label:24}{len(calls):4d} programs, K = {calls[0]['cells']:3d}: {wall_pp * 1e3:6.1f} ms, {k:3d} cvxpy solves = "
          f"{len(loops) - len(tb)} LP loops × {np.mean([n for bound, n in loops if not bound]):.1f} rounds"
          + (f" + {len(tb)} time-bound SOCP re-solves × {np.mean(tb):.1f} rounds" if tb else "")
          + f"; {s['iters'] / k:.0f} Clarabel it/solve")
    print(f"    {'':24}    = Problem.solve {s['wall'] * 1e3:6.1f} ms (Clarabel solve() {s['solve'] * 1e3:.1f} + setup/update "
          f"{s['setup'] * 1e3:.1f}; cvxpy overhead {over_true * 1e3:.1f} ms = {over_true / k * 1e3:.2f} ms/solve; by solver_stats.solve_time "
          f"{s['clarabel'] * 1e3:.1f} ms → overhead {over_stat / k * 1e3:.2f} ms/solve) + phase_plane's Python {(wall_pp - s['wall']) * 1e3:.1f} ms")
    print(f"    {'':24}    per solve {s['wall'] / k * 1e3:.2f} ms = get_problem_data {s['data'] / k * 1e3:.2f} + Clarabel interface "
          f"{s['via'] / k * 1e3:.2f} (update {s['setup'] / k * 1e3:.2f}, solve() {s['solve'] / k * 1e3:.2f}, Python "
          f"{(s['via'] - s['setup'] - s['solve']) / k * 1e3:.2f}) + unpack_results {s['unpack'] / k * 1e3:.2f} + rest "
          f"{(s['wall'] - s['data'] - s['via'] - s['unpack']) / k * 1e3:.2f}")
    if tb:
        for flag, name in ((False, "LP"), (True, "time-bound SOCP")):
            kk, ss = probe.by_tag(tag, tb=flag)
            print(f"    {'':24}    {name:>15} solves: {kk:3d} × {ss['wall'] / kk * 1e3:.2f} ms (Clarabel solve() {ss['solve'] / kk * 1e3:.2f} ms, "
                  f"{ss['iters'] / kk:.0f} it) = {ss['wall'] * 1e3:.1f} ms")


def convex_breakdown(model, z, label, repeats):
    """Where plan_convex's time goes on one goal (probes patched in; cell/ untouched)."""
    opts = ConvexOptions()
    plan_convex(model, z, opts)  # warm: the programs are compiled
    runs = []
    for _ in range(max(repeats, 1)):
        with probing(opts.phase_plane) as pr:
            t0 = time.perf_counter()
            res = plan_convex(model, z, opts)
            wall = time.perf_counter() - t0
        runs.append((wall, pr))
    wall, pr = sorted(runs, key=lambda r: r[0])[len(runs) // 2]  # the median run
    k_all, s_all = pr.by_tag()
    print(f"\n--- where plan_convex's time goes: {label} {fmt_goal(z)}, median of {len(runs)} probed runs: {wall * 1e3:.1f} ms "
          f"({res.stats.starts} phase-plane programs, {k_all} cvxpy/Clarabel solves, B-spline of {res.trajectory.n_segments} segments)")
    for tag, name in (("search", "start-angle search"), ("search-windup", "wind-up search"), ("final", f"final (full grid)"),
                      ("final-windup", "final wind-up (full grid)")):
        _pp_row(name, pr, tag)
    t = pr.t
    pp_total = t["phase_plane"]
    print(f"    {'B-spline + polish':24}{pr.n['track']:4d} × _track ("
          + ", ".join(f"{n} segments {sec * 1e3:.1f} ms" for n, sec in pr.tracks) + f"): {t['track'] * 1e3:6.1f} ms = fit {t['track.fit'] * 1e3:.1f} + "
          f"SLSQP polish (solve_from, starts=1, refine_rounds=1, incl. dense check) {t['track.polish'] * 1e3:.1f} + fitted-spline check "
          f"{t['track.fit_check'] * 1e3:.1f} + rest {(t['track'] - t['track.fit'] - t['track.polish'] - t['track.fit_check']) * 1e3:.1f}")
    fixed = t["flight_inverse"] + t["throw_constraints"] + t["certificate"] + t["plan_result"]
    rest = wall - pp_total - t["track"] - fixed
    print(f"    {'fixed costs':24}flight inverse {t['flight_inverse'] * 1e3:.1f} ms, certificate LP (HiGHS) {t['certificate'] * 1e3:.1f} ms, "
          f"throw_constraints ×{pr.n['throw_constraints']} {t['throw_constraints'] * 1e3:.1f} ms, PlanResult {t['plan_result'] * 1e3:.1f} ms; "
          f"search logic + rest {rest * 1e3:.1f} ms")
    over = s_all["wall"] - s_all["solve"] - s_all["setup"]
    print(f"    {'shares of the total':24}Clarabel (solve() + update) {(s_all['solve'] + s_all['setup']) / wall:.0%}, cvxpy overhead "
          f"{over / wall:.0%} ({over / k_all * 1e3:.2f} ms × {k_all} solves), phase_plane's Python {(pp_total - s_all['wall']) / wall:.0%}, "
          f"B-spline + polish {t['track'] / wall:.0%}, fixed {fixed / wall:.0%}, rest {rest / wall:.0%}")
    return wall, pr


def cold_compile(model, z):
    """The first plan_convex in a process: building and canonicalising the DPP programs (lru cache cleared first)."""
    conic_mod.compiled.cache_clear()
    opts = ConvexOptions()
    with probing(opts.phase_plane) as pr:
        t0 = time.perf_counter()
        plan_convex(model, z, opts)
        cold = time.perf_counter() - t0
    warm = timed_convex(model, z, opts, 3)[2]
    first_gpd = [r["data"] for r in pr.rounds]
    n_shapes = conic_mod.compiled.cache_info().currsize
    print(f"    compile (first call in a process, paper goal): {cold * 1e3:.0f} ms vs {warm * 1e3:.1f} ms warm → {(cold - warm) * 1e3:.0f} ms "
          f"for {n_shapes} program shapes: building the cvxpy expressions {pr.t['compile(build)'] * 1e3:.0f} ms, first canonicalisation "
          f"(get_problem_data, DPP) {sum(sorted(first_gpd)[-n_shapes:]) * 1e3:.0f} ms; cached per process (lru_cache, 32 shapes)")


def convex_scaling(model, goals, repeats, quick):
    """plan_convex's time (and result) against K and the search grid."""
    print("\n--- how plan_convex scales (warm-up call first; paper goal: fastest of 5 calls, least disturbed by other load; search/final/"
          "polish ms from one probed call; "
          f"suite: median over {len(goals)} goals, one call each; Δobj = min/max over the suite vs the default; variants interleaved)")
    print(f"    {'variant':34}{'paper ms':>9}{'programs':>9}{'solves':>7}{'search':>8}{'final':>7}{'polish':>7}{'obj':>9}{'gap':>9}"
          f"{'suite ms':>9}{'Δobj vs default':>16}")
    default = ConvexOptions()
    variants = [("default (K 100, grid 7, search K 15)", default)]
    for K in ((50, 200) if quick else (25, 50, 200, 400)):
        variants.append((f"K = {K}", replace(default, phase_plane=PhasePlaneOptions(cells=K))))
    for g, sc in (((5, 15), (7, 10)) if quick else ((5, 15), (11, 15), (7, 10), (7, 30), (4, 10))):
        variants.append((f"search grid {g}, search K {sc}", replace(default, search_grid=g, search_cells=sc)))
    if not quick:
        variants.append(("search maxiter 3", replace(default, search_maxiter=3)))
    # interleaved (variant by variant within each round, goal by goal) so that load from other processes hits all alike
    res = {name: plan_convex(model, PAPER_GOAL, opts) for name, opts in variants}  # warm-up: compiles each variant's shapes
    best = dict.fromkeys(res, np.inf)
    for _ in range(max(repeats, 5)):
        for name, opts in variants:
            t0 = time.perf_counter()
            res[name] = plan_convex(model, PAPER_GOAL, opts)
            best[name] = min(best[name], time.perf_counter() - t0)
    suite_t, suite_obj = {name: [] for name, _ in variants}, {name: [] for name, _ in variants}
    for z in goals:  # shapes were compiled by the paper goal's warm-up (a time-bound shape may still compile here)
        for name, opts in variants:
            t0 = time.perf_counter()
            r = plan_convex(model, z, opts)
            suite_t[name].append(time.perf_counter() - t0)
            suite_obj[name].append(r.objective)
    ref = np.array(suite_obj[variants[0][0]])
    for name, opts in variants:
        with probing(opts.phase_plane) as pr:
            plan_convex(model, PAPER_GOAL, opts)
        search = sum(c["wall"] for c in pr.pp_calls if c["tag"].startswith("search"))
        final = sum(c["wall"] for c in pr.pp_calls if c["tag"].startswith("final"))
        r = res[name]
        dobj = np.array(suite_obj[name]) - ref
        gap = r.certificate.gap if r.certificate else np.nan
        print(f"    {name:34}{best[name] * 1e3:9.1f}{r.stats.starts:9d}{len(pr.rounds):7d}{search * 1e3:8.1f}{final * 1e3:7.1f}"
              f"{pr.t['track'] * 1e3:7.1f}{r.objective:9.5f}{gap:9.1e}{np.median(suite_t[name]) * 1e3:9.1f}"
              f"{np.min(dobj):+8.0e}/{np.max(dobj):+7.0e}")


def windup_whatifs(model, rows):
    """What the wind-up costs and buys: plan_convex variants on the wind-up goals (one warm-up, then one timed call)."""
    d = ConvexOptions()
    variants = (("monotone only (windup=False)", replace(d, windup=False)),
                ("20-segment spline only", replace(d, spline_segments=(20,))),
                ("wind-up grid 3 (9 + ≤ 20 programs)", replace(d, windup_grid=3)),
                ("no time bound (max_time_s=None)", replace(d, phase_plane=replace(d.phase_plane, max_time_s=None))))
    print(f"    what-ifs on these goals (ms, objective − default convex's, SQP-{CONVEX_STARTS}'s best − it):")
    for name, opts in variants:
        cells = []
        for r in rows:
            plan_convex(model, r["z"], opts)
            t0 = time.perf_counter()
            res = plan_convex(model, r["z"], opts)
            sec = time.perf_counter() - t0
            obj = res.objective if res.feasible else np.nan
            cells.append(f"{sec * 1e3:5.0f} ms {obj - r['convex']['obj']:+.1e} ({r['sqp']['obj'] - obj:+.1e})")
        print(f"      {name:36}" + " | ".join(cells))


def replace_args(args, **changes):
    return argparse.Namespace(**{**vars(args), **changes})


def windup_goals(model):
    out = []
    for u in WINDUP_RELEASES:
        z = flight_map(np.array(u, float), model.d, model.gravity)
        if any(r.feasible for r in model.releases(z)):
            out.append((z, u))
    return out


def convex_section(model, suite, args):
    n_main = min(args.convex_goals, len(suite)) if args.convex_goals else len(suite)
    goals = [z for z, _ in suite[:n_main]]
    print("\n" + "=" * 119)
    print(f"=== convex phase-plane planner vs SQP-{CONVEX_STARTS} vs SQP warm-started from it vs IPOPT-{CONVEX_STARTS} (issue 3, item 9)")
    d = ConvexOptions()
    print(f"convex: plan_convex(ConvexOptions()) — K = {d.phase_plane.cells}, search K {d.search_cells}, grid {d.search_grid} + Brent "
          f"(maxiter {d.search_maxiter}), ≤ {d.phase_plane.rounds} rounds, wind-ups when gap > {d.certified_gap:g}, splines {d.spline_segments}; "
          f"cvxpy {cp.__version__}, Clarabel {clarabel.__version__}")
    print(f"SQP-{CONVEX_STARTS}: plan_sqp(SQPOptions(starts={CONVEX_STARTS}, seed={args.seed})), refine_rounds {SQPOptions().refine_rounds}; "
          f"warm: solve_from(model, u, nlp.with_margins(convex ctrl, dt), SQPOptions(starts=1)); IPOPT-{CONVEX_STARTS}: exact Hessian, "
          f"knots-only NLP, plan_sqp's {CONVEX_STARTS} starts replayed; bound = release_bound(throw_constraints(model, r), θ_t, θ̇_t)")
    print(f"suite: the first {n_main} goals of the seeded suite above; {args.repeats} timed repeats; load average at start "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cpus")
    acc = {"mismatch": np.zeros(2)}
    t0 = time.perf_counter()
    cold_compile(model, PAPER_GOAL)
    rows = [run_convex_goal(model, z, args, acc) for z in goals]
    report_convex(rows, f"main suite ({n_main} goals)")
    print(f"    compile: first call on each goal minus its median: median {np.median([r['convex']['first'] - r['convex']['t'] for r in rows]) * 1e3:.1f} ms, "
          f"max {np.max([r['convex']['first'] - r['convex']['t'] for r in rows]) * 1e3:.1f} ms (a new program shape: time bound / wind-up)")
    main_s = time.perf_counter() - t0

    wind = windup_goals(model)[: (1 if args.quick else len(WINDUP_RELEASES))]
    t1 = time.perf_counter()
    if wind:
        print(f"\n=== goals that need a wind-up (reported apart from the suite): flight_map of releases "
              + ", ".join(f"({u[0]:+.1f} rad, {u[1]:.1f} rad/s, {u[2] * 1e3:.0f} mm, {u[3]:.2f} s)" for _, u in wind))
        wargs = replace_args(args, repeats=1) if args.quick else args
        wrows = [run_convex_goal(model, z, wargs, acc) for z, _ in wind]
        report_convex(wrows, f"wind-up goals ({len(wind)})")
        if not args.quick:
            windup_whatifs(model, wrows)
    wind_s = time.perf_counter() - t1

    t2 = time.perf_counter()
    convex_breakdown(model, PAPER_GOAL, "the paper's goal", args.repeats)
    if wind and not args.quick:
        convex_breakdown(model, wind[0][0], "wind-up goal 0", 1)
    convex_scaling(model, goals, args.repeats, args.quick)
    print(f"\nCasADi twin vs nlp.eq/ineq (and Jacobians) at the first start of every NLP of this section: max |difference| "
          f"{acc['mismatch'][0]:.1e} ({acc['mismatch'][1]:.1e}); section time: suite {main_s:.0f} s, wind-ups {wind_s:.0f} s, "
          f"breakdown + scaling {time.perf_counter() - t2:.0f} s; load average now {os.getloadavg()[0]:.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--section", choices=("all", "nlp", "convex"), default="all",
                    help="nlp: SLSQP vs IPOPT on the knots-only NLP; convex: plan_convex vs SQP-64 vs warm SQP vs IPOPT-64")
    ap.add_argument("--goals", type=int, default=20)
    ap.add_argument("--starts", type=int, default=16, help="starts per root in the nlp section (and for choosing the suite)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3, help="timed repeats of plan_convex / warm SQP (median), after a warm-up")
    ap.add_argument("--convex-goals", type=int, default=0, help="goals of the suite in the convex section (0 = all)")
    ap.add_argument("--quick", action="store_true", help="at most 8 goals × 8 starts; convex section on 3 goals + 1 wind-up, fewer variants (~30 s)")
    args = ap.parse_args(argv)
    if args.quick:
        args.goals, args.starts = min(args.goals, 8), min(args.starts, 8)
        args.convex_goals = min(args.convex_goals or 3, 3)
    t_start = time.perf_counter()
    model, source = load_model()
    rng = np.random.default_rng(args.seed)
    sqp_opts = SQPOptions(starts=args.starts, seed=args.seed, refine_rounds=0)
    twins_opts, solvers = IPOPT_VARIANTS, SOLVERS
    print("bench_plan: our SLSQP (scipy, analytic gradients) vs CasADi+IPOPT on the identical knots-only NLP"
          + ("; the convex phase-plane planner against both" if args.section != "nlp" else ""))
    print(f"machine: {os.cpu_count()} cpus, python {sys.version.split()[0]}, numpy {np.__version__}, scipy {scipy.__version__}, casadi {ca.__version__}, "
          f"OPENBLAS/OMP threads {os.environ['OPENBLAS_NUM_THREADS']}/{os.environ['OMP_NUM_THREADS']}")
    print(f"model: {source}")
    print(f"NLP: {NLPOptions()} (objective varied); ours: SLSQP max_iter {sqp_opts.max_iter}, ftol {sqp_opts.ftol:g}")
    print(f"IPOPT: {IPOPT_BASE} + exact Hessian / limited-memory; timings are wall-clock per start, build apart")
    print(f"suite: {args.goals} goals (paper's first), {args.starts} starts per release root, seed {args.seed}; "
          f"u box θ_t {U_BOX[0][0]}–{U_BOX[1][0]} rad, θ̇_t {U_BOX[0][1]}–{U_BOX[1][1]} rad/s, r {U_BOX[0][2]}–{U_BOX[1][2]} m, "
          f"t_f {U_BOX[0][3]}–{U_BOX[1][3]} s")

    plan_opts = {o: SQPOptions(nlp=NLPOptions(objective=o), starts=args.starts, seed=args.seed) for o in ("maxmin", "paper")}
    suite, tried = goal_suite(model, args.goals, rng, plan_opts["maxmin"])
    print(f"goals: {len(suite)} reachable of {tried} drawn (kept when plan_sqp finds a dense-feasible plan)")
    if args.section in ("all", "nlp"):
        nlp_section(model, suite, args, rng, sqp_opts, plan_opts, twins_opts, solvers)
    if args.section in ("all", "convex"):
        convex_section(model, suite, args)
    print(f"\ntotal {time.perf_counter() - t_start:.0f} s")


def nlp_section(model, suite, args, rng, sqp_opts, plan_opts, twins_opts, solvers):
    """Our SLSQP vs CasADi + IPOPT (exact / limited-memory) on the identical knots-only NLP, both objectives."""
    t_start = time.perf_counter()
    # one list of starting motions per goal and root, shared by both objectives and every solver
    motions = []
    for z, _ in suite:
        per_root = []
        for root in (r for r in model.releases(z) if r.feasible):
            base = ThrowNLP(model, root.u, NLPOptions())
            per_root.append((root.u, [base.split(base.random_start(rng))[:2] for _ in range(args.starts)]))
        motions.append(per_root)
    accs = {}
    for objective in ("maxmin", "paper"):
        acc = accs[objective] = {"build": {s: [] for s in solvers[1:]}, "stats": {s: [] for s in solvers[1:]}, "mismatch": np.zeros(2)}
        results = [run_goal(model, objective, m, sqp_opts, twins_opts, acc) for m in motions]
        plan_times = ([t for _, t in suite] if objective == "maxmin"  # measured while choosing the goals
                      else [timed_plan(model, z, plan_opts["paper"])[1] for z, _ in suite])
        report_objective(objective, suite, results, plan_times, solvers)
        report_spread(objective, suite, results, solvers)
    paper_comparison(model, plan_opts)
    anatomy(model, PAPER_GOAL, sqp_opts, motions[0][0][1], accs["maxmin"], solvers)
    mism = np.max([a["mismatch"] for a in accs.values()], axis=0)
    print(f"\nCasADi twin vs nlp.eq/ineq (and their Jacobians) at the first start of every NLP: max |difference| "
          f"{mism[0]:.1e} ({mism[1]:.1e})")
    print(f"'plan ms' = full plan_sqp ({args.starts} starts, refine_rounds {SQPOptions().refine_rounds}); cv/fs = converged / "
          f"dense-feasible starts; best = best dense-feasible objective; nlp section {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
