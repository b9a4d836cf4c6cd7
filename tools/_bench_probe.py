"""Where ``plan_convex`` spends its time: wall-clock probes patched in for one ``with`` block.

Used by ``tools/bench_plan.py --section convex``. Nothing in ``cell`` is modified:
the probes wrap, for the duration of the block only,

* the planner's steps, by the names ``cell.plan.convex`` calls them through:
  the flight inverse (``ThrowModel.releases``), ``throw_constraints``,
  ``release_bound`` (the certificate LP), every ``solve_phase_plane`` (tagged
  search / final / wind-up by its grid), ``_track`` (B-spline fit + SLSQP polish
  + dense check) with ``solve_from`` inside it, and ``plan_result``;
* cvxpy's ``Problem.solve`` (each convexification round is one), split into
  ``get_problem_data`` (applying the DPP parameters to the cached program),
  cvxpy's Clarabel interface (``CLARABEL.solve_via_data``) with, inside it,
  the solver's setup — a new ``clarabel.DefaultSolver`` or, when cvxpy re-uses
  the cached one (warm_start), its ``update()`` — and its ``solve()``, and
  ``unpack_results`` (mapping the solution back onto the cvxpy variables);
  Clarabel's own ``solver_stats.solve_time`` and iteration count are kept too;
* ``cell.plan.phase_plane._solve`` (one convexification loop; a second one with
  ``time_bound`` when the motion is too slow for the B-spline: the SOCP);
* ``cell.plan.phase_plane_conic.compiled`` (building a DPP program: a cache miss).

Clarabel's own ``solve_time`` (cvxpy's ``solver_stats.solve_time``) includes
the setup time of the solver's construction, and cvxpy re-uses a solver through
``update()`` (warm_start), so on every solve after the first it counts a setup
that was not spent again; the probes time ``solve()`` itself as well.
"""

from __future__ import annotations

import contextlib
import time
from collections import defaultdict

import clarabel
import cvxpy as cp
from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import CLARABEL

import cell.plan.convex as convex_mod
import cell.plan.phase_plane as pp_mod
import cell.plan.phase_plane_conic as conic_mod
from cell.model import ThrowModel


class Probe:
    def __init__(self):
        self.t = defaultdict(float)  # seconds per slot
        self.n = defaultdict(int)  # calls per slot
        self.pp_calls = []  # per solve_phase_plane call: dict(tag, wall, rounds, problem_solves)
        self.rounds = []  # per Problem.solve: dict(tag, wall, data, setup, solve, clarabel, unpack, iters)
        self._tag = "other"
        self._loops = []
        self._tb = False
        self.tracks = []  # per _track call: (B-spline segments, seconds)

    def add(self, slot, dt, n=1):
        self.t[slot] += dt
        self.n[slot] += n

    # ------------------------------------------------------------------ summaries
    def by_tag(self, tag=None, tb=None):
        rows = [r for r in self.rounds if (tag is None or r["tag"] == tag) and (tb is None or r["tb"] == tb)]
        keys = ("wall", "data", "via", "setup", "solve", "clarabel", "unpack", "iters", "new")
        return len(rows), {k: sum(r[k] for r in rows) for k in keys}


class _TimedSolver:
    """A Clarabel solver with ``update`` and ``solve`` timed into ``probe._cur``."""

    def __init__(self, probe, solver):
        self._s, self._probe = solver, probe

    def update(self, *a, **k):
        t0 = time.perf_counter()
        try:
            return self._s.update(*a, **k)
        finally:
            self._probe._cur["setup"] += time.perf_counter() - t0

    def solve(self):
        t0 = time.perf_counter()
        try:
            return self._s.solve()
        finally:
            self._probe._cur["solve"] += time.perf_counter() - t0

    def __getattr__(self, name):  # get_settings, is_data_update_allowed, ...
        return getattr(self._s, name)


@contextlib.contextmanager
def probing(full_phase_plane=None):
    """Patch the probes in; yields a :class:`Probe`. ``full_phase_plane``: the PhasePlaneOptions of the final solve."""
    probe = Probe()
    probe._cur = defaultdict(float)
    saved = []

    def patch(obj, name, new):
        saved.append((obj, name, getattr(obj, name)))
        setattr(obj, name, new)

    def timed(slot, f):
        def call(*a, **k):
            t0 = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                probe.add(slot, time.perf_counter() - t0)
        return call

    real_pp = convex_mod.solve_phase_plane

    def solve_phase_plane(model, release_u, theta0, options=pp_mod.PhasePlaneOptions(), cons=None, theta_turn=None, **kw):
        final = options is full_phase_plane if full_phase_plane is not None else options.cells >= 50
        tag = ("final" if final else "search") + ("-windup" if theta_turn is not None else "")
        before = len(probe.rounds)
        probe._loops = []
        prev, probe._tag = probe._tag, tag
        t0 = time.perf_counter()
        try:
            sol = real_pp(model, release_u, theta0, options, cons, theta_turn=theta_turn, **kw)
        finally:
            probe._tag = prev
        wall = time.perf_counter() - t0
        probe.pp_calls.append({"tag": tag, "wall": wall, "problem_solves": len(probe.rounds) - before, "cells": options.cells,
                               "loops": list(probe._loops)})
        probe.add("phase_plane", wall)
        return sol

    real_solve, real_gpd, real_unpack = cp.Problem.solve, cp.Problem.get_problem_data, cp.Problem.unpack_results

    def problem_solve(self, *a, **k):
        probe._cur = defaultdict(float)
        t0 = time.perf_counter()
        try:
            return real_solve(self, *a, **k)
        finally:
            wall = time.perf_counter() - t0
            st = self.solver_stats
            c = probe._cur
            probe.rounds.append({"tag": probe._tag, "tb": probe._tb, "wall": wall, "data": c["data"], "setup": c["setup"], "solve": c["solve"],
                                 "via": c["via"], "new": c["new"], "unpack": c["unpack"], "clarabel": (st.solve_time or 0.0) if st else 0.0,
                                 "iters": (st.num_iters or 0) if st else 0})

    def get_problem_data(self, *a, **k):
        t0 = time.perf_counter()
        try:
            return real_gpd(self, *a, **k)
        finally:
            probe._cur["data"] += time.perf_counter() - t0

    def unpack_results(self, *a, **k):
        t0 = time.perf_counter()
        try:
            return real_unpack(self, *a, **k)
        finally:
            probe._cur["unpack"] += time.perf_counter() - t0

    real_new = clarabel.DefaultSolver

    def new_solver(*a, **k):  # a fresh solver: setup (equilibration, KKT structure and symbolic factorisation)
        t0 = time.perf_counter()
        try:
            return _TimedSolver(probe, real_new(*a, **k))
        finally:
            probe._cur["setup"] += time.perf_counter() - t0
            probe._cur["new"] += 1

    real_via = CLARABEL.solve_via_data

    def solve_via_data(self, data, warm_start, verbose, solver_opts, solver_cache=None):
        name = self.name()
        if solver_cache is not None and name in solver_cache and not isinstance(solver_cache[name], _TimedSolver):
            solver_cache[name] = _TimedSolver(probe, solver_cache[name])  # cvxpy re-uses it through update()
        t0 = time.perf_counter()
        try:
            return real_via(self, data, warm_start, verbose, solver_opts, solver_cache)
        finally:
            probe._cur["via"] += time.perf_counter() - t0
            if solver_cache is not None and isinstance(solver_cache.get(name), _TimedSolver):
                solver_cache[name] = solver_cache[name]._s  # leave cvxpy's cache as it was

    real_inner = pp_mod._solve

    def inner_solve(*a, time_bound=False, **k):  # one convexification loop; time_bound: the SOCP re-solve
        before = len(probe.rounds)
        probe._tb = bool(time_bound)
        try:
            return real_inner(*a, time_bound=time_bound, **k)
        finally:
            probe._tb = False
            probe._loops.append((bool(time_bound), len(probe.rounds) - before))

    real_compiled = conic_mod.compiled

    def compiled(*a):
        misses = real_compiled.cache_info().misses
        t0 = time.perf_counter()
        try:
            return real_compiled(*a)
        finally:
            if real_compiled.cache_info().misses > misses:
                probe.add("compile(build)", time.perf_counter() - t0)

    compiled.cache_info, compiled.cache_clear = real_compiled.cache_info, real_compiled.cache_clear

    try:
        patch(convex_mod, "solve_phase_plane", solve_phase_plane)
        patch(cp.Problem, "solve", problem_solve)
        patch(cp.Problem, "get_problem_data", get_problem_data)
        patch(cp.Problem, "unpack_results", unpack_results)
        patch(clarabel, "DefaultSolver", new_solver)
        patch(CLARABEL, "solve_via_data", solve_via_data)
        patch(conic_mod, "compiled", compiled)
        patch(pp_mod, "_solve", inner_solve)
        patch(ThrowModel, "releases", timed("flight_inverse", ThrowModel.releases))
        patch(convex_mod, "throw_constraints", timed("throw_constraints", convex_mod.throw_constraints))
        patch(convex_mod, "release_bound", timed("certificate", convex_mod.release_bound))
        real_track = convex_mod._track

        def track(model, goal, release_u, pp, n_segments, options):
            t0 = time.perf_counter()
            try:
                return real_track(model, goal, release_u, pp, n_segments, options)
            finally:
                probe.add("track", time.perf_counter() - t0)
                probe.tracks.append((n_segments, time.perf_counter() - t0))

        patch(convex_mod, "_track", track)
        patch(convex_mod, "solve_from", timed("track.polish", convex_mod.solve_from))
        patch(convex_mod, "_fit_solution", timed("track.fit_check", convex_mod._fit_solution))
        patch(convex_mod, "phase_plane_trajectory", timed("track.fit", convex_mod.phase_plane_trajectory))
        patch(convex_mod, "plan_result", timed("plan_result", convex_mod.plan_result))
        yield probe
    finally:
        for obj, name, old in reversed(saved):
            setattr(obj, name, old)
