"""Applying a sweep's draw to the plant: ``perturbed`` (a draw → PlantSpec + landing contact) and ``draw``.

The parameters, their default ranges and the ranges file are
:mod:`cell.task.files.schema_ranges`. Every parameter changes the *plant*
only (cell.sim's PlantSpec and the landing contact); the nominal model the
planner and the learner use stays as the layout states it, as on a real cell
whose true values are not known. Factors multiply the layout's value;
``_mm`` names are offsets or values in mm, converted to SI here.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
from pydantic import ValidationError

from cell.sim.spec import PlantSpec
from cell.task.files.errors import CellInputError, format_path, message, translate
from cell.task.files.schema import LayoutFile
from cell.task.files.schema_ranges import DEFAULT_RANGES, PARAMETERS, Range
from cell.task.files.units import MM

# The layout key each parameter changes in the plant, and how: a factor multiplies it, an offset adds to it, a
# value replaces it (:func:`perturbed` applies the same to the PlantSpec; a test checks that the two agree).
LAYOUT_KEYS: dict[str, tuple[tuple[str, ...], str]] = {
    "part_mass_factor": (("plant", "part_error", "mass_factor"), "factor"),
    "part_inertia_factor": (("plant", "part_error", "inertia_factor"), "factor"),
    "plate_friction_factor": (("plant", "contact", "friction"), "factor"),
    "stopper_friction": (("plant", "contact", "stopper_friction"), "value"),
    "stopper_height_offset_mm": (("arm", "stoppers", "height_mm"), "offset"),
    "kp_factor": (("plant", "tracking", "kp_Nm_per_rad"), "factor"),
    "kd_factor": (("plant", "tracking", "kd_Nms_per_rad"), "factor"),
    "joint_viscous_factor": (("plant", "joint_friction", "viscous_Nms"), "factor"),
    "joint_coulomb_factor": (("plant", "joint_friction", "coulomb_Nm"), "factor"),
    "camera_noise_mm": (("plant", "camera", "noise_mm"), "value"),
    "camera_drop_probability": (("plant", "camera", "drop_probability"), "value"),
    "camera_outlier_probability": (("plant", "camera", "outlier_probability"), "value"),
    "landing_friction_factor": (("landing", "friction"), "factor"),
}


def applied(layout: dict, name: str, value: float) -> dict:
    """The layout file's data (``LayoutFile.model_dump()``) with parameter ``name`` at ``value``, as the plant sees it."""
    (*head, key), how = LAYOUT_KEYS[name]
    out = copy.deepcopy(layout)
    here = out
    for k in head:
        here = here[k]
    here[key] = {"factor": here[key] * value, "offset": here[key] + value, "value": value}[how]
    return out


def check_ranges(ranges: tuple[Range, ...], job) -> None:
    """Every range, at both its ends, applied to the job's layout must pass the layout's own rules (its schema,
    the limits): CellInputError with one line per range end that does not, at the ranges file's key.

    A sweep perturbs the plant the layout describes; a draw the layout file itself would refuse (stoppers 998 mm
    below the thin plate, an outlier probability of 0.9) is no plant at all, and its sample would "succeed" on a
    clamped value.
    """
    layout = job.layout
    data = layout.data.model_dump()
    problems = []
    for r in ranges:
        for end in ("low", "high") if r.low != r.high else ("low",):
            value = getattr(r, end)
            try:
                LayoutFile.model_validate(applied(data, r.name, value))
            except ValidationError as e:
                path, _ = LAYOUT_KEYS[r.name]
                found = next(iter(what for err in e.errors() for _, _, what in translate(err, LayoutFile)))
                joint = " " if found.startswith("must") else ": "
                problems.append(_at(r, end, value, f"{format_path(path)} of {layout.path}{joint}{found}"))
    if problems:
        raise CellInputError(problems)


def _at(r: Range, end: str, value: float, why: str) -> str:
    if not r.source:
        return (f"cell sweep: the default range of {r.name} ({r.low:g} to {r.high:g}) does not fit this cell: at "
                f"{value:g}, {why}; give a narrower one with --ranges")
    path = ("ranges", r.name, end) if r.low != r.high else ("ranges", r.name)
    return message(r.source, r.marks.at(path), path, f"{value:g}: {why}")


def perturbed(spec: PlantSpec, contact: dict, values: dict[str, float]) -> tuple[PlantSpec, dict]:
    """The plant spec and landing contact with ``values`` (parameter name → value) applied."""
    v = {r.name: None for r in DEFAULT_RANGES} | dict(values)
    unknown = set(v) - set(PARAMETERS)
    if unknown:
        raise KeyError(f"unknown sweep parameter(s): {', '.join(sorted(unknown))}")
    rep = dataclasses.replace

    def get(name, base, scale=None):
        x = v[name]
        return base if x is None else (base * x if scale == "factor" else x)

    part_error = rep(spec.part_error, mass_factor=get("part_mass_factor", spec.part_error.mass_factor, "factor"),
                     inertia_factor=get("part_inertia_factor", spec.part_error.inertia_factor, "factor"))
    c = spec.contact
    contact_arm = rep(c, plate_friction=get("plate_friction_factor", c.plate_friction, "factor"),
                      stopper_friction=get("stopper_friction", c.stopper_friction))
    offset = v["stopper_height_offset_mm"]
    arm = spec.arm if offset is None else rep(spec.arm, stopper_height=max(spec.arm.stopper_height + offset * MM, 1e-4))
    tracking = rep(spec.tracking, kp=get("kp_factor", spec.tracking.kp, "factor"), kd=get("kd_factor", spec.tracking.kd, "factor"))
    friction = rep(spec.friction, viscous=get("joint_viscous_factor", spec.friction.viscous, "factor"),
                   coulomb=get("joint_coulomb_factor", spec.friction.coulomb, "factor"))
    noise = v["camera_noise_mm"]
    camera = rep(spec.camera, noise=spec.camera.noise if noise is None else noise * MM,
                 drop_probability=get("camera_drop_probability", spec.camera.drop_probability),
                 outlier_probability=get("camera_outlier_probability", spec.camera.outlier_probability))
    out = rep(spec, part_error=part_error, contact=contact_arm, arm=arm, tracking=tracking, friction=friction, camera=camera)
    landing = dict(contact)
    if v["landing_friction_factor"] is not None:
        landing["friction"] = contact["friction"] * v["landing_friction_factor"]
    return out, landing


def draw(ranges: tuple[Range, ...], samples: int, seed: int) -> list[dict[str, float]]:
    """``samples`` parameter sets: a Latin hypercube over ``ranges`` (each range cut in ``samples`` strata), seeded.

    A Latin hypercube covers every parameter's range evenly at any sample count,
    so a failure region along one parameter shows with fewer samples than by
    independent uniform draws.
    """
    from scipy.stats import qmc

    if samples < 1:
        return []
    u = qmc.LatinHypercube(d=len(ranges), seed=np.random.default_rng(seed)).random(samples)
    return [{r.name: r.at(u[i, j]) for j, r in enumerate(ranges)} for i in range(samples)]
