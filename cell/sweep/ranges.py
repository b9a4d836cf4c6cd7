"""Applying a sweep's draw to the plant: ``perturbed`` (a draw → PlantSpec + landing contact) and ``draw``.

The parameters, their default ranges and the ranges file are
:mod:`cell.task.files.schema_ranges`. Every parameter changes the *plant*
only (cell.sim's PlantSpec and the landing contact); the nominal model the
planner and the learner use stays as the layout states it, as on a real cell
whose true values are not known. Factors multiply the layout's value;
``_mm`` names are offsets or values in mm, converted to SI here.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cell.sim.spec import PlantSpec
from cell.task.files.schema_ranges import DEFAULT_RANGES, PARAMETERS, Range
from cell.task.files.units import MM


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
