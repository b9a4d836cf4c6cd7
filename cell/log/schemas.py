"""JSON Schemas (draft 2020-12) of the log's JSON channels, by schema name.

Everything that has a Foxglove message type goes as that type (scene,
frames, images, events); these are the rest. Units are SI and radians unless
a key says otherwise (``_mm``, ``_deg``); times in payloads are seconds.
"""

from __future__ import annotations

_NUM = {"type": "number"}
_NUM_NULL = {"type": ["number", "null"]}
_STR = {"type": "string"}
_INT = {"type": "integer"}
_Z = {"type": ["object", "null"], "properties": {k: _NUM for k in ("x", "y", "phi", "ydot")}}
_ERR = {"type": ["object", "null"], "properties": {k: _NUM for k in ("position_mm", "phi_deg", "ydot_mps")}}
# what went wrong in a trial (cell.learn.issues): kind names it (planner_error, grasp_lost, ...), detail says what was seen
_ISSUES = {"type": "array", "items": {"type": "object", "properties": {"kind": _STR, "detail": _STR},
                                      "required": ["kind", "detail"]}}
_FAULTS = {"type": "array", "items": {"type": "object", "properties": {
    "order": _INT, "part": _STR, "kind": _STR, "trial": {"type": ["integer", "null"]}, "detail": _STR},
    "required": ["kind", "trial", "detail"]}}


def _obj(title: str, description: str, properties: dict, required=None) -> dict:
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": list(required if required is not None else properties),
    }


_THROW = {"part": _STR, "order": _INT, "throw": _STR}  # throw: "trial 2" or "production"

JSON_SCHEMAS: dict[str, dict] = {
    "cell.ArmState": _obj(
        "cell.ArmState", "The joint at the control rate: state, reference and torques.",
        {**_THROW, "theta": _NUM, "theta_dot": _NUM, "tau": _NUM, "theta_ref": _NUM_NULL, "theta_dot_ref": _NUM_NULL,
         "tau_limit": _NUM, "tau_friction": _NUM, "phase": {"enum": ["settle", "motion", "brake"]}},
    ),
    "cell.Grasp": _obj(
        "cell.Grasp", "The dynamic grasp before release: N [N], M_A, M_B [N m] of the nominal model along the "
        "reference beside what the plant's contact forces show (M from the centre of pressure).",
        {**_THROW, "N_model": _NUM, "M_A_model": _NUM, "M_B_model": _NUM, "N_plant": _NUM, "M_A_plant": _NUM_NULL,
         "M_B_plant": _NUM_NULL},
    ),
    "cell.Plan": _obj(
        "cell.Plan", "One plan: the `cell plan --json` object (samples, margins, release, certificate) and what it was for.",
        {**_THROW, "virtual_goal": _Z, "plan": {"type": "object"}},
    ),
    "cell.CameraFrame": _obj(
        "cell.CameraFrame", "One camera frame: marker positions in the throwing plane [m], noisy; outliers: the indices "
        "of the markers the robust fit rejected as gross errors.",
        {**_THROW, "t_after_release": _NUM, "points": {"type": "array", "items": {"type": "array", "items": _NUM}},
         "outliers": {"type": "array", "items": _INT}},
    ),
    "cell.CameraFit": _obj(
        "cell.CameraFit", "The robust ballistic fit of a throw (Huber, gross errors rejected, least squares on the rest) "
        "and the measured goal state; markers seen, outliers rejected, frames rejected whole where the flight was not "
        "free (a contact), the marker noise σ [m] from the inliers.",
        {**_THROW, "ok": {"type": "boolean"}, "reason": _STR, "frames": _INT, "dropped": _INT, "measured": _Z,
         "measured_std": _Z, "true": _Z, "coef_x": {"type": "array"}, "coef_y": {"type": "array"},
         "coef_phi": {"type": "array"}, "gravity_fit": _NUM_NULL, "residual_m": _NUM_NULL, "markers": _INT,
         "outliers": _INT, "disturbed_frames": _INT, "noise_m": _NUM_NULL},
    ),
    "cell.LearningTrial": _obj(
        "cell.LearningTrial", "One learning trial (eqs 26-27): the virtual goal, measured and true state, errors; "
        "the camera's counts and what went wrong (issues). A trial whose plan failed has no measurement.",
        {**_THROW, "trial": _INT, "goal": _Z, "virtual_goal": _Z, "measured": _Z, "true": _Z,
         "error_measured": _ERR, "error_true": _ERR, "grasp": {"type": ["string", "null"]}, "plan_status": _STR,
         "plan_reason": {"type": ["string", "null"]}, "note": _STR, "on_target": {"type": "boolean"},
         "camera": {"type": ["object", "null"],
                    "properties": {k: _INT for k in ("frames", "dropped", "markers", "outliers", "disturbed_frames")}},
         "issues": _ISSUES},
    ),
    "cell.CompiledGoal": _obj(
        "cell.CompiledGoal", "A compiled throw goal (the `cell compile --json` goal): ẏ windows and why this ẏ.",
        {"goal": {"type": "object"}},
    ),
    "cell.Contact": _obj(
        "cell.Contact", "A contact of the thrown part with a body after release, on the plant clock of its throw.",
        {**_THROW, "body": _STR, "kind": {"enum": ["target", "collision", "after_landing", "release"]},
         "start_after_release": _NUM, "end_after_release": _NUM, "peak_force": _NUM},
    ),
    "cell.PartOutcome": _obj(
        "cell.PartOutcome", "The verdict of one part (the `cell run --json` part object, with details).",
        {"part": _STR, "order": _INT, "target": _STR, "success": {"type": "boolean"}, "trials": _INT,
         "final_error": {"type": ["object", "null"]}, "collision": {"type": ["string", "null"]},
         "reason": {"type": ["string", "null"]}},
        required=["part", "target", "success", "trials", "final_error", "collision", "reason"],
    ),
    "cell.RunSummary": _obj(
        "cell.RunSummary", "The run's result: the `cell run --json` object without the wall clock and the log's path "
        "(those are in the file's metadata), so runs of one job and seed log the same payloads.",
        {"job": _STR, "parts": {"type": "array"}, "success": {"type": "boolean"}, "capture": _STR,
         "seed": {"type": "integer"}, "interrupted": {"type": "boolean"}, "faults": _FAULTS},
    ),
}
