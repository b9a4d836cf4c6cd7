"""JSON Schemas (draft 2020-12) of the log's JSON channels, by schema name — in the subset Foxglove's loader parses.

Everything that has a Foxglove message type goes as that type (scene,
frames, images, events); these are the rest. Units are SI and radians unless
a key says otherwise (``_mm``, ``_deg``); times in payloads are seconds.

Foxglove reads JSON channels with its own parser (ported and explained in
:mod:`cell.log.conformance`), which takes one ``type`` per property and
nothing else: so every object here is typed with its properties, a value
that may be missing is an optional key (left out of the message, never
null), an enumeration is a string (its values listed in ``enum``, which the
viewer ignores and validators check), points are lists of ``{x, y}`` objects
and no list holds lists. ``required`` lists what every message has.
"""

from __future__ import annotations

_SCHEMA = "https://json-schema.org/draft/2020-12/schema"


def _num(description: str | None = None) -> dict:
    return {"type": "number", **({"description": description} if description else {})}


def _int(description: str | None = None) -> dict:
    return {"type": "integer", "minimum": 0, **({"description": description} if description else {})}


def _str(description: str | None = None, enum=None) -> dict:
    out = {"type": "string"}
    if enum is not None:
        out["enum"] = list(enum)
    if description:
        out["description"] = description
    return out


_BOOL = {"type": "boolean"}


def _obj(properties: dict, required=(), description: str | None = None) -> dict:
    """A nested object: typed, its properties typed, ``required`` the keys always present."""
    out = {"type": "object", "properties": properties, "required": list(required), "additionalProperties": False}
    if description:
        out["description"] = description
    return out


def _array(items: dict, description: str | None = None) -> dict:
    return {"type": "array", "items": items, **({"description": description} if description else {})}


def _root(title: str, description: str, properties: dict, required) -> dict:
    return {"$schema": _SCHEMA, "title": title, "description": description, "type": "object",
            "properties": properties, "required": list(required), "additionalProperties": False}


# ------------------------------------------------------------------ pieces several channels share
_STATE_KEYS = ("x", "y", "phi", "ydot")
_STATE = _obj({k: _num() for k in _STATE_KEYS}, _STATE_KEYS,
              "a goal state z = (x [m], y [m], φ [rad], ẏ [m/s]) of the part's CoM at its flight time")
_ERROR_KEYS = ("position_mm", "phi_deg", "ydot_mps")
_ERROR = _obj({k: _num() for k in _ERROR_KEYS}, _ERROR_KEYS, "a goal error: |Δ(x, y)| [mm], |Δφ| [°], |Δẏ| [m/s]")
_ISSUE = _obj({"kind": _str("planner_error, planner_timeout, plan_failed, virtual_goal_unreachable, no_measurement, "
                            "frames_dropped, camera_outliers, flight_disturbed, grasp_lost, diverged, misloaded"),
               "detail": _str()}, ("kind", "detail"))
_FAULT = _obj({"order": _int(), "part": _str(), "kind": _ISSUE["properties"]["kind"],
               "trial": _int("the learning trial; left out for the production throw or the compile"),
               "detail": _str()}, ("kind", "detail"))
_FINAL_ERROR = _obj({"position_mm": _num(), "phi_deg": _num()}, ("position_mm", "phi_deg"),
                    "the rest pose against the goal; left out without a landing")
_RUN_PART = {"part": _str(), "target": _str(), "success": _BOOL, "trials": _int(), "final_error": _FINAL_ERROR,
             "collision": _str("<part> hit <body> at <t> s after release; left out without one"),
             "reason": _str("why it failed; left out on success")}
_CAMERA_KEYS = ("frames", "dropped", "markers", "outliers", "disturbed_frames")
_GRASP_STATES = ("held", "slipped", "rolled_A", "rolled_B", "lifted")
_CONTACT = _obj({"body": _str(), "kind": _str(enum=("target", "collision", "after_landing", "release")),
                 "start_after_release": _num("s"), "end_after_release": _num("s"), "peak_force": _num("N")},
                ("body", "kind", "start_after_release", "end_after_release", "peak_force"))

_THROW = {"part": _str(), "order": _int("the goal's place in the throwing order, from 1"),
          "throw": _str('"trial <k>" or "production"')}
_THROW_KEYS = tuple(_THROW)

# ------------------------------------------------------------------ a plan (`cell plan --json`, the log's form)
_GROUPS = ("N", "M_A", "M_B", "theta", "theta_dot", "tau")
_REPORT = _obj({"name": _str(), "group": _str(), "slack": _num(), "normalised": _num(), "time": _num("s")},
               ("name", "group", "slack", "normalised"))
_PLAN = _obj({
    "status": _str(enum=("optimal", "infeasible", "solver_failed")), "feasible": _BOOL, "reason": _str(),
    "method": _str("convex or sqp (unknown: the planner raised)"), "objective_name": _str("maxmin or paper"),
    "objective": _num(),
    "goal": _STATE,
    "release": _obj({k: _num() for k in ("theta", "theta_dot", "radius", "flight_time", "time")},
                    ("theta", "theta_dot", "radius", "flight_time", "time")),
    "start": _obj({"theta": _num()}, ("theta",)),
    "margins": _obj({g: _num() for g in _GROUPS}, (), "slack of each group (> 0 holds), its own units"),
    "margins_normalised": _obj({g: _num() for g in _GROUPS}, (),
                               "slack over m g, m g l_A, m g l_B, π/2, θ̇_max, τ_max"),
    "binding": _array(_REPORT), "violated": _array(_REPORT),
    "part": _obj({k: _num() for k in ("mass", "inertia", "d", "l_A", "l_B")}, ("mass", "inertia", "d", "l_A", "l_B")),
    "gravity": _num(),
    "samples": _obj({k: _array(_num()) for k in ("t", "theta", "theta_dot", "theta_ddot", "tau")},
                    ("t", "theta", "theta_dot", "theta_ddot", "tau"), "the dense grid, t = 0 … t_t"),
    "solver": _obj({"name": _str(), "starts": _int(), "converged": _int(), "feasible": _int(), "iterations": _int(),
                    "start_objectives": _array(_obj({"objective": _num()}, (), "one start; no objective: it failed"))},
                   ("name", "starts", "converged", "feasible", "iterations", "start_objectives")),
    "certificate": _obj({"upper_bound": _num(), "gap": _num()}),
    "start_search": _array(_obj({"theta": _num(), "objective": _num()}, ("theta",)),
                           "the convex planner's start angles and the smallest margin at each"),
}, ("status", "feasible", "method", "objective_name", "goal", "binding", "violated", "part", "gravity", "solver"))

# ------------------------------------------------------------------ a compiled goal (`cell compile --json`, the log's form)
_WINDOW = _obj({"lo": _num("m/s"), "hi": _num("m/s"), "below": _str("what bounds it below: arm or a body"),
                "above": _str("what bounds it above")}, ("lo", "hi"))
_GOAL_KEYS = ("order", "part", "resting_pose", "target", "rule", "feasible", "why", "ydot_window", "arm_ydot_window",
              "bodies")
_GOAL = {
    "order": _int(), "part": _str(), "resting_pose": _str(), "target": _str(), "x": _num(), "y": _num(), "phi": _num(),
    "ydot": _num(), "rule": _str(), "feasible": _BOOL, "reason": _str(), "why": _str(),
    "ydot_window": _array(_WINDOW, "the feasible, clear windows of ẏ and what bounds each side"),
    "arm_ydot_window": _array(_obj({"lo": _num(), "hi": _num()}, ("lo", "hi")), "the arm's own windows"),
    "bounded_by": _obj({"below": _str(), "above": _str()}, ("below", "above"), "what bounds the chosen window"),
    "clearance_m": _num(), "clearance_by": _str(), "target_clearance_m": _num(), "margin": _num(), "approach_deg": _num(),
    "release": _obj({k: _num() for k in ("theta", "theta_dot", "radius", "flight_time")},
                    ("theta", "theta_dot", "radius", "flight_time")),
    "bodies": _array(_obj({"name": _str(), "kind": _str(), "required_m": _num(), "distance_m": _num(), "time_s": _num()},
                          ("name", "kind", "required_m"))),
}

# ------------------------------------------------------------------ an outcome's details
_DETAILS = _obj({
    "learning": _str("how the learning ended"), "learned": _BOOL, "thrown_trial": _int(), "thrown_trial_clean": _BOOL,
    "production_grasp": _str(enum=_GRASP_STATES), "rest_speed_mps": _num(), "tilt_deg": _num(),
    "landed_after_release_s": _num(), "captured_at_s": _num(), "contacts": _array(_CONTACT), "faults": _array(_FAULT),
    "camera": _obj({k: _int() for k in _CAMERA_KEYS}, _CAMERA_KEYS, "the camera over the learning trials"),
    "loading": _obj({"misloaded": _BOOL, "offset_mm": _num("from its place on the plate"), "along_mm": _num(),
                     "off_mm": _num(), "turned_deg": _num(), "detail": _str()},
                    ("misloaded", "offset_mm", "along_mm", "off_mm", "turned_deg", "detail"),
                    "where the loading from the conveyor left the part on the plate"),
    "teach": _obj({"trials": _int(), "skipped": _BOOL, "predicted_from": _int("measured throws the prediction rests on"),
                   "started": _str("where the first virtual goal came from (an uncertain prediction: its flight certified "
                                   "clear of the cell)", enum=["prediction", "uncertain prediction", "goal"]),
                   "correction": _STATE, "correction_std": _STATE, "first_error": _ERROR},
                  ("trials", "skipped", "predicted_from"),
                  "how the goal was taught: the correction predicted from the goals before it (ẑ_0 = z_d + correction), "
                  "whether a trial was needed, the first throw's measured error"),
})

_GRASP_Q = ("N", "M_A", "M_B")

_PHASE_KEYS = tuple(f"{k}_s" for k in ("wait", "load", "carry", "throw", "brake", "return", "settle"))
_CYCLE = {"order": _int(), "part": _str(), "arrival_s": _num("at the belt's end, run clock"),
          "start_s": _num("the carrier takes it"), "end_s": _num("the cell free again"), "cycle_s": _num(),
          "misloaded": _BOOL, **{k: _num() for k in _PHASE_KEYS}}
_CYCLE_KEYS = ("order", "part", "arrival_s", "start_s", "end_s", "cycle_s", "misloaded") + _PHASE_KEYS
_THROUGHPUT = _obj({
    "parts_per_min": _num(), "placed_per_min": _num(), "sustainable_per_min": _num("one part per mean cycle"),
    "mean_cycle_s": _num(), "utilisation": _num("the cycles' share of production"), "longest_queue": _int(),
    "longest_queue_at_s": _num(), "buffer": _int(), "conveyor_rate_per_min": _num(), "teach_s": _num(),
    "production_start_s": _num(), "production_end_s": _num(), "overflow": _str("why production stopped; left out: it did not"),
    "cycles": _array(_obj(_CYCLE, _CYCLE_KEYS)),
    "arrival_rate_per_min": _num("the feed's own arrive_s: the rate they came at; left out: at the conveyor's rate")},
    ("longest_queue", "buffer", "conveyor_rate_per_min", "teach_s", "production_start_s", "production_end_s", "cycles"),
    "production's rate, the arm's utilisation and the queue at the belt's end; left out without a conveyor")

JSON_SCHEMAS: dict[str, dict] = {
    "cell.ArmState": _root(
        "cell.ArmState", "The joint at the control rate: state, reference (where there is one) and torques. While the "
        "arm waits at the load pose for a part (throw: wait) there is no part and no order.",
        {**_THROW, "throw": _str('"trial <k>", "production" or "wait"'),
         "phase": _str(enum=("wait", "load", "settle", "carry", "dwell", "motion", "brake", "return", "hold")),
         "theta": _num("rad"), "theta_dot": _num("rad/s"),
         "tau": _num("N m"), "theta_ref": _num("rad; left out without a reference (after release, but on the return)"),
         "theta_dot_ref": _num("rad/s; likewise"), "tau_limit": _num("ξ(|θ̇|) [N m]"),
         "tau_friction": _num("N m")},
        ("throw", "phase", "theta", "theta_dot", "tau", "tau_limit", "tau_friction"),
    ),
    "cell.Grasp": _root(
        "cell.Grasp", "The dynamic grasp before release: N [N], M_A, M_B [N m] of the nominal model along the "
        "reference beside what the plant's contact forces show (M from the centre of pressure), and the grasp margins: "
        "the normalised slacks the planner keeps positive, N/(m g), −M_A/(m g l_A), M_B/(m g l_B).",
        {**_THROW, **{f"{q}_model": _num() for q in _GRASP_Q}, "N_plant": _num(),
         "M_A_plant": _num("left out without a plate moment"), "M_B_plant": _num("left out without a plate moment"),
         **{f"margin_{q}": _num("model, normalised slack (> 0 holds)") for q in _GRASP_Q},
         **{f"margin_{q}_plant": _num("plant, normalised slack (> 0 holds)") for q in _GRASP_Q}},
        _THROW_KEYS + ("N_model", "M_A_model", "M_B_model", "N_plant", "margin_N", "margin_M_A", "margin_M_B",
                       "margin_N_plant"),
    ),
    "cell.Plan": _root(
        "cell.Plan", "One plan: the `cell plan --json` object (samples, margins, release, certificate) and what it was "
        "for; nulls left out, start objectives and the start search as lists of objects.",
        {**_THROW, "virtual_goal": _STATE, "plan": _PLAN}, _THROW_KEYS + ("plan",),
    ),
    "cell.CameraFrame": _root(
        "cell.CameraFrame", "One camera frame: marker positions in the throwing plane [m], noisy; outliers: the indices "
        "of the markers the robust fit rejected as gross errors.",
        {**_THROW, "t_after_release": _num("s"), "points": _array(_obj({"x": _num(), "y": _num()}, ("x", "y"))),
         "outliers": _array(_int())},
        _THROW_KEYS + ("t_after_release", "points", "outliers"),
    ),
    "cell.CameraFit": _root(
        "cell.CameraFit", "The robust ballistic fit of a throw (Huber, gross errors rejected, least squares on the rest) "
        "and the measured goal state; markers seen, outliers rejected, frames rejected whole where the flight was not "
        "free (a contact), the marker noise σ [m] from the inliers. A failed fit has no state and no coefficients.",
        {**_THROW, "ok": _BOOL, "reason": _str("why the fit failed (empty when ok)"), "frames": _int(), "dropped": _int(),
         "measured": _STATE, "measured_std": _STATE, "true": _STATE,
         "coef_x": _array(_num(), "x(t) = c0 + c1 t [m]"), "coef_y": _array(_num(), "y(t) = c0 + c1 t + c2 t² [m]"),
         "coef_phi": _array(_num(), "φ(t) = c0 + c1 t [rad]"), "gravity_fit": _num("m/s²"), "residual_m": _num(),
         "markers": _int(), "outliers": _int(), "disturbed_frames": _int(), "noise_m": _num()},
        _THROW_KEYS + ("ok", "reason", "frames", "dropped", "markers", "outliers", "disturbed_frames"),
    ),
    "cell.LearningTrial": _root(
        "cell.LearningTrial", "One learning trial (eqs 26-27): the virtual goal, measured and true state, errors; "
        "the camera's counts and what went wrong (issues). A trial whose plan failed has no measurement "
        "(has_measurement false, no measured state and no errors).",
        {**_THROW, "trial": _int(), "goal": _STATE, "virtual_goal": _STATE, "measured": _STATE, "true": _STATE,
         "has_measurement": _BOOL, "error_measured": _ERROR, "error_true": _ERROR, "grasp": _str(enum=_GRASP_STATES),
         "plan_status": _str(), "plan_reason": _str(), "note": _str(), "on_target": _BOOL,
         "camera": _obj({**{k: _int() for k in _CAMERA_KEYS}, "noise_m": _num()}, _CAMERA_KEYS),
         "issues": _array(_ISSUE)},
        _THROW_KEYS + ("trial", "goal", "virtual_goal", "has_measurement", "plan_status", "note", "on_target", "issues"),
    ),
    "cell.CompiledGoal": _root(
        "cell.CompiledGoal", "A compiled throw goal (the `cell compile --json` goal, windows as {lo, hi} objects with "
        "what bounds each side): ẏ windows and why this ẏ.",
        _GOAL, _GOAL_KEYS,
    ),
    "cell.Contact": _root(
        "cell.Contact", "A contact of the thrown part with a body after release, on the plant clock of its throw.",
        {**_THROW, **_CONTACT["properties"]}, _THROW_KEYS + tuple(_CONTACT["required"]),
    ),
    "cell.PartOutcome": _root(
        "cell.PartOutcome", "The verdict of one part (the `cell run --json` part object, with details).",
        {**_RUN_PART, "order": _int(), "capture": _str(enum=("physics", "ideal")), "learned": _BOOL, "details": _DETAILS},
        ("part", "order", "target", "success", "trials", "capture", "learned", "details"),
    ),
    "cell.Cycle": _root(
        "cell.Cycle", "One part's production cycle on the run clock [s]: its arrival at the belt's end, when the carrier "
        "took it and when the cell was free again, and each phase's duration.",
        _CYCLE, _CYCLE_KEYS,
    ),
    "cell.RunSummary": _root(
        "cell.RunSummary", "The run's result: the `cell run --json` object without the wall clock and the log's path "
        "(those are in the file's metadata), so runs of one job and seed log the same payloads.",
        {"job": _str(), "parts": _array(_obj(_RUN_PART, ("part", "target", "success", "trials"))), "success": _BOOL,
         "capture": _str(enum=("physics", "ideal")), "seed": _int(), "interrupted": _BOOL, "faults": _array(_FAULT),
         "throughput": _THROUGHPUT},
        ("job", "parts", "success", "capture", "seed", "interrupted", "faults"),
    ),
}
