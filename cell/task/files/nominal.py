"""The nominal model of a layout and a part, in SI: where the files' units become the model's.

The specs keep the file's values (mm, deg, deg/s); :func:`arm_model` and
:func:`throw_model` are where they become m, rad, rad/s and kg m². The plant's
own settings, which the nominal model never reads, are built by
:mod:`cell.sim.settings`.
"""

from __future__ import annotations

import numpy as np

from cell.model import ArmModel, ThrowModel, TorqueSpeedCurve

from .errors import CellInputError, message
from .specs import LayoutSpec, PartSpec
from .units import MM


def arm_model(layout: LayoutSpec) -> ArmModel:
    """The nominal arm of a layout, in SI.

    The main plate is a homogeneous box whose top surface passes through the
    pivot: its CoM is at arm coordinates (−pivot_offset, −thickness/2) [m],
    its inertia about the pivot about w is m(L² + t²)/12 + m|CoM|², plus the
    reflected ``extra_inertia_kgm2``. The thin plate and the stoppers are not
    given a mass: lump them into ``extra_inertia_kgm2`` if they matter.
    """
    a = layout.data.arm
    L, W, t = a.plate.length_mm * MM, a.plate.width_mm * MM, a.plate.thickness_mm * MM
    m = a.plate.density_kgpm3 * L * W * t  # kg
    com_u, com_v = -a.pivot_offset_mm * MM + 0.0, -t / 2  # m (+ 0.0: no negative zero)
    inertia = m * (L**2 + t**2) / 12 + m * (com_u**2 + com_v**2) + a.extra_inertia_kgm2
    theta_dot_max = np.deg2rad(a.theta_dot_max_deg_s)
    speeds = tuple(float(f * theta_dot_max) for f, _ in a.torque.speed_curve)
    torques = tuple(float(f * a.torque.peak_Nm) for _, f in a.torque.speed_curve)
    try:
        return ArmModel(
            inertia=float(inertia),
            first_moment_u=float(m * com_u),
            first_moment_v=float(m * com_v),
            theta_min=float(np.deg2rad(a.theta_min_deg)),
            theta_max=float(np.deg2rad(a.theta_max_deg)),
            theta_dot_max=float(theta_dot_max),
            torque_curve=TorqueSpeedCurve(speeds, torques),
            viscous_friction=float(a.viscous_friction_Nms),
            radius_min=a.thrower_plate.radius_min_mm * MM,
            radius_max=a.thrower_plate.radius_max_mm * MM,
            plate_thickness=a.thrower_plate.thickness_mm * MM,
            stopper_height=a.stoppers.height_mm * MM,
            plate_friction=float(a.thrower_plate.friction),
        )
    except ValueError as e:  # the schema should have caught it; never let it escape raw
        raise CellInputError(message(str(layout.path), layout.marks.at(("arm",)), ("arm",), str(e))) from None


def throw_model(layout: LayoutSpec, part: PartSpec, pose: str | None = None) -> ThrowModel:
    """The nominal throwing model of ``part`` resting in ``pose`` (None: its first pose) on the layout's arm."""
    return ThrowModel(part=part.geometry(pose), arm=arm_model(layout), gravity=layout.data.gravity_mps2)
