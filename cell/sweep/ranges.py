"""What a sweep varies: the plant's uncertain parameters, their default ranges, a ranges file, and applying a draw.

Every parameter changes the *plant* only (cell.sim's PlantSpec and the landing
contact); the nominal model the planner and the learner use stays as the
layout states it, as on a real cell whose true values are not known. Factors
multiply the layout's value; ``_mm``/``_deg`` names are offsets or values in
those units, converted to SI here.

Default ranges (the uncertainty of a cell built to the paper's description,
measured with ordinary tools):

=========================  ==============  =============================================================
parameter                  default range   what it changes
=========================  ==============  =============================================================
part_mass_factor           0.90 – 1.10     the part's mass (on top of the layout's part_error)
part_inertia_factor        0.85 – 1.15     the part's inertia about its CoM
plate_friction_factor      0.85 – 1.15     friction between the part and the arm's thin plate
stopper_friction           0.0 – 0.15      friction on the stoppers (the paper assumes none)
stopper_height_offset_mm   −0.3 – +0.3     the plant's stopper height against the model's
kp_factor, kd_factor       0.8 – 1.25      the joint's PD gains
joint_viscous_factor       0.5 – 2.0       the joint's viscous friction
joint_coulomb_factor       0.5 – 1.5       the joint's Coulomb friction
camera_noise_mm            0.05 – 0.3      marker noise (1 σ, per coordinate)
camera_drop_probability    0.0 – 0.15      frames lost
camera_outlier_probability 0.0 – 0.02      marker positions seen 20 mm off (gross errors the robust fit rejects)
landing_friction_factor    1.0 – 1.25      friction of the nests' liners (see below)
=========================  ==============  =============================================================

The liners' friction is drawn from the layout's value *up*: the layout states
the friction its nests are designed for (a minimum the liner must meet), and
below it a nest may not hold its part — in the paper cell the block in
pallet_A (at 30° to the horizontal, its CoM outside the mouth) creeps out when
the liner's friction is below 0.76 (against 0.8 stated), a threshold
``cell sweep --ranges`` with a wider range finds (see docs/sweep.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from cell.sim.spec import PlantSpec


@dataclass(frozen=True)
class Range:
    """A parameter drawn uniformly in [low, high] (low == high pins it)."""

    name: str
    low: float
    high: float
    doc: str = ""

    def at(self, u: float) -> float:
        """The value at the unit-interval coordinate ``u``."""
        return float(self.low + (self.high - self.low) * u)


DEFAULT_RANGES: tuple[Range, ...] = (
    Range("part_mass_factor", 0.90, 1.10, "the part's mass"),
    Range("part_inertia_factor", 0.85, 1.15, "the part's inertia about its CoM"),
    Range("plate_friction_factor", 0.85, 1.15, "part–plate friction"),
    Range("stopper_friction", 0.0, 0.15, "part–stopper friction"),
    Range("stopper_height_offset_mm", -0.3, 0.3, "plant stopper height minus the model's"),
    Range("kp_factor", 0.8, 1.25, "joint P gain"),
    Range("kd_factor", 0.8, 1.25, "joint D gain"),
    Range("joint_viscous_factor", 0.5, 2.0, "joint viscous friction"),
    Range("joint_coulomb_factor", 0.5, 1.5, "joint Coulomb friction"),
    Range("camera_noise_mm", 0.05, 0.3, "marker noise, 1 sigma"),
    Range("camera_drop_probability", 0.0, 0.15, "frames lost"),
    Range("camera_outlier_probability", 0.0, 0.02, "marker positions seen far off"),
    Range("landing_friction_factor", 1.0, 1.25, "nest liner friction"),
)
PARAMETERS = {r.name: r for r in DEFAULT_RANGES}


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
    arm = spec.arm if offset is None else rep(spec.arm, stopper_height=max(spec.arm.stopper_height + offset * 1e-3, 1e-4))
    tracking = rep(spec.tracking, kp=get("kp_factor", spec.tracking.kp, "factor"), kd=get("kd_factor", spec.tracking.kd, "factor"))
    friction = rep(spec.friction, viscous=get("joint_viscous_factor", spec.friction.viscous, "factor"),
                   coulomb=get("joint_coulomb_factor", spec.friction.coulomb, "factor"))
    noise = v["camera_noise_mm"]
    camera = rep(spec.camera, noise=spec.camera.noise if noise is None else noise * 1e-3,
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
