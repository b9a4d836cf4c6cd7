"""Benchmark the paper's B-spline NLP: our SLSQP against CasADi + IPOPT on identical problems.

Run: ``python tools/bench_plan.py [--goals 20] [--starts 16] [--seed 0] [--quick]``.

What is measured
----------------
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
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # single-threaded, both solvers alike
    os.environ.setdefault(_var, "1")

import casadi as ca
import numpy as np
import scipy

from cell.model import GROUPS, flight_map
from cell.plan import NLPOptions, PlanStatus, SQPOptions, ThrowNLP, plan_sqp, verify
from cell.plan.nlp import MARGIN_CAP
from cell.plan.sqp import solve_once, trajectory_of

PAPER_GOAL = np.array([0.0, 0.4, np.radians(150.0), 0.0])
U_BOX = (np.array([0.0, 4.0, 0.15, 0.12]), np.array([0.9, 11.0, 0.29, 0.5]))  # θ_t, θ̇_t, r, t_f
IPOPT_VARIANTS = {"ipopt": {}, "ipopt-lm": {"ipopt.hessian_approximation": "limited-memory"}}
SOLVERS = ("ours", *IPOPT_VARIANTS)
IPOPT_BASE = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-9, "ipopt.max_iter": 1000}
SAME = 1e-4  # objectives within this are the same local optimum


def load_model():
    try:
        from cell.task.load import DEFAULT_LAYOUT, DEFAULT_PART, load_layout, load_part, throw_model

        return throw_model(load_layout(), load_part()), f"cell.task.load ({Path(DEFAULT_LAYOUT).name}, {Path(DEFAULT_PART).name})"
    except Exception as e:  # the loader is being written concurrently
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
        from conftest import hand_model

        return hand_model(), f"tests/conftest.py::hand_model (cell.task.load failed: {e})"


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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", type=int, default=20)
    ap.add_argument("--starts", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="at most 8 goals × 8 starts (~15 s)")
    args = ap.parse_args(argv)
    if args.quick:
        args.goals, args.starts = min(args.goals, 8), min(args.starts, 8)
    t_start = time.perf_counter()
    model, source = load_model()
    rng = np.random.default_rng(args.seed)
    sqp_opts = SQPOptions(starts=args.starts, seed=args.seed, refine_rounds=0)
    twins_opts, solvers = IPOPT_VARIANTS, SOLVERS
    print("bench_plan: our SLSQP (scipy, analytic gradients) vs CasADi+IPOPT on the identical knots-only NLP")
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
          f"dense-feasible starts; best = best dense-feasible objective; total {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
