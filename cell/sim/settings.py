"""The plant's settings built from the files: the arm as built, the plant section's mismatch, the part as it is.

The nominal model never reads these (:mod:`cell.task.files.nominal` builds
the model's); the gap between the two is what the learner closes. Every
field of the ``plant:`` section is documented, with its default and the
reason for it, in :mod:`cell.task.files.schema_plant`.
"""

from __future__ import annotations

import numpy as np

from cell.task.files.axes import R_AP
from cell.task.files.nominal import arm_model
from cell.task.files.specs import LayoutSpec, PartSpec
from cell.task.files.units import MM, MS

from . import spec as sim


def plant_spec(layout: LayoutSpec) -> sim.PlantSpec:
    """The layout's plant in SI: the arm as built, gravity, the ``plant:`` section's mismatch and camera.

    """
    a, pl = layout.data.arm, layout.data.plant
    L, W, t = a.plate.length_mm * MM, a.plate.width_mm * MM, a.plate.thickness_mm * MM
    c, cam = pl.contact, pl.camera
    arm = sim.ArmBody(
        plate_length=L,
        plate_width=W,
        plate_thickness=t,
        plate_mass=a.plate.density_kgpm3 * L * W * t,
        pivot_offset=a.pivot_offset_mm * MM,
        extra_inertia=a.extra_inertia_kgm2,
        theta_min=float(np.deg2rad(a.theta_min_deg)),
        theta_max=float(np.deg2rad(a.theta_max_deg)),
        theta_dot_max=float(np.deg2rad(a.theta_dot_max_deg_s)),
        torque_curve=arm_model(layout).torque_curve,
        thrower_plate_thickness=a.thrower_plate.thickness_mm * MM,
        stopper_height=a.stoppers.height_mm * MM,
    )
    return sim.PlantSpec(
        arm=arm,
        gravity=layout.data.gravity_mps2,
        sim=sim.SimSettings(time_step=pl.time_step_ms * MS, solver_iterations=pl.solver_iterations, settle_time=pl.settle_ms * MS),
        tracking=sim.Tracking(kp=pl.tracking.kp_Nm_per_rad, kd=pl.tracking.kd_Nms_per_rad),
        friction=sim.JointFriction(
            viscous=pl.joint_friction.viscous_Nms,
            coulomb=pl.joint_friction.coulomb_Nm,
            smoothing_speed=float(np.deg2rad(pl.joint_friction.smoothing_deg_s)),
        ),
        part_error=sim.PartError(mass_factor=pl.part_error.mass_factor, inertia_factor=pl.part_error.inertia_factor),
        contact=sim.Contact(
            plate_friction=c.friction,
            stopper_friction=c.stopper_friction,
            restitution=c.restitution,
            stiffness=None if c.stiffness_N_per_mm is None else c.stiffness_N_per_mm / MM,
            damping=c.damping_Ns_per_m,
        ),
        stoppers=sim.Stoppers(
            inner_clearance=pl.stoppers.inner_clearance_mm * MM,
            outer_clearance=pl.stoppers.outer_clearance_mm * MM,
            thickness=pl.stoppers.thickness_mm * MM,
        ),
        release=sim.ReleaseSpec(brake_fraction=pl.release.brake_fraction),
        camera=sim.CameraSpec(
            rate_hz=cam.rate_hz,
            noise=cam.noise_mm * MM,
            drop_probability=cam.drop_probability,
            window_start=cam.window_start_ms * MS,
            window_end=None if cam.window_end_ms is None else cam.window_end_ms * MS,
            outlier_probability=cam.outlier_probability,
            outlier=cam.outlier_mm * MM,
        ),
        loading=sim.LoadingSpec(
            speed=pl.loading.carrier_speed_mm_s * MM,
            lift=pl.loading.lift_mm * MM,
            drop=pl.loading.drop_mm * MM,
            settle=pl.loading.settle_ms * MS,
            placement_error=pl.loading.placement_error_mm * MM,
            placement_noise=pl.loading.placement_noise_mm * MM,
            tolerance=pl.loading.tolerance_mm * MM,
            angle_tolerance=float(np.deg2rad(pl.loading.tolerance_deg)),
        ),
    )


def part_body(part: PartSpec, pose: str | None = None) -> sim.PartBody:
    """The part as the plant builds it, resting in ``pose`` (None: its first)."""
    rest = part.pose(pose)
    mesh = part.mesh
    props = mesh.mass_properties  # unit density
    markers = part.data.markers
    return sim.PartBody(
        name=part.name,
        pose=rest.name,
        vertices=np.asarray(mesh.vertices, float).copy(),
        faces=np.asarray(mesh.faces, int).copy(),
        mass=part.mass,
        com=np.asarray(props.center_mass, float).copy(),
        inertia=np.asarray(props.inertia, float) * (part.mass / float(props.volume)),
        R_AP=R_AP(rest),
        resting=part.geometry(rest.name),
        markers=None if markers is None else np.array([m.position_mm for m in markers], float) * MM,
        marker_names=() if markers is None else tuple(m.name for m in markers),
        pieces=None if part.pieces is None else tuple(np.array(v, float) for v in part.pieces.vertices),
        pieces_are_boxes=part.pieces is not None and part.pieces.boxes,
    )
