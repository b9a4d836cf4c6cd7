"""File model of a layout's ``plant:`` section: how the simulated world differs from the nominal model.

Only :mod:`cell.sim` reads these (:func:`cell.sim.settings.plant_spec`); the
planners never do. Every default is a deliberate, non-zero mismatch.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field, Strict, model_validator

from cell.limits import IDEAL_LANDING_S, LOADING_PRESS_S, LONGEST_FLIGHT_S, LONGEST_MOTION_S, MAX_SOLVER_ITERATIONS, MAX_TRIAL_STEPS

from .fields import FieldError, FileModel, Number, format_number as _num


class PlantTracking(FileModel):
    """The joint's PD compensator, added to the nominal model's feed-forward torque."""

    kp_Nm_per_rad: Number = Field(default=120.0, gt=0, description="Proportional gain [N m/rad] (finite: the arm lags).")
    kd_Nms_per_rad: Number = Field(default=3.0, ge=0, description="Derivative gain [N m s/rad].")


class PlantFriction(FileModel):
    """The joint's true friction, which the nominal model underestimates (it knows only its viscous term)."""

    viscous_Nms: Number = Field(default=0.12, ge=0, description="True viscous friction [N m s/rad] (the model's is arm.viscous_friction_Nms).")
    coulomb_Nm: Number = Field(default=0.5, ge=0, description="Coulomb friction [N m], unknown to the model.")
    smoothing_deg_s: Number = Field(
        default=1.0, gt=0, description="Speed [deg/s] over which the Coulomb term changes sign (tanh), so the held arm does not chatter."
    )


class PlantPartError(FileModel):
    """The part's true mass properties relative to the homogeneous ones the model computes from its mesh."""

    mass_factor: Number = Field(default=1.05, gt=0, description="True mass / nominal mass.")
    inertia_factor: Number = Field(
        default=1.10, gt=0, description="True inertia about the CoM / nominal inertia (independent of mass_factor)."
    )


class PlantContact(FileModel):
    """Contact between the part and the arm. Friction and restitution are the pair's values."""

    friction: Number = Field(default=1.2, ge=0, description="Friction coefficient between the part and the thin plate (rubber-lined: it carries the centripetal load, so the part leaves without touching the outer stopper).")
    stopper_friction: Number = Field(default=0.0, ge=0, description="Friction at the stoppers (the paper assumes none).")
    restitution: Number = Field(default=0.0, ge=0, le=1, description="Coefficient of restitution between the part and the arm.")
    stiffness_N_per_mm: Number | None = Field(
        default=50.0, gt=0, description="Contact stiffness per contact point [N/mm] (compliance); null: PyBullet's rigid contact."
    )
    damping_Ns_per_m: Number = Field(default=20.0, ge=0, description="Contact damping per contact point [N s/m] (with stiffness).")


class PlantStoppers(FileModel):
    """The stoppers as built (their height is arm.stoppers.height_mm)."""

    inner_clearance_mm: Number = Field(
        default=0.1, gt=0, description="Gap between the part and the inner stopper as it is put on the plate [mm] (never 0: a part "
        "touching both stoppers exactly spins up spuriously)."
    )
    outer_clearance_mm: Number = Field(
        default=2.0, gt=0, description="Gap between the part and the outer stopper [mm]. With the part bearing on the outer "
        "stopper at release (e.g. 0.1), the stopper pushes it while it rises past the edge and slows its spin by 2-6 rad/s."
    )
    thickness_mm: Number = Field(default=3.0, gt=0, description="Thickness of each stopper along the arm [mm].")


class PlantRelease(FileModel):
    """The release: from the planned release instant the arm brakes until it stops."""

    brake_fraction: Number = Field(default=1.0, gt=0, le=1, description="Braking torque as a fraction of the torque limit ξ(|θ̇|).")


class PlantCamera(FileModel):
    """The flight camera: markers on the part seen in the throwing plane."""

    rate_hz: Number = Field(default=1000.0, gt=0, description="Frame rate [Hz]; its period must be a whole number of time steps.")
    noise_mm: Number = Field(default=0.1, ge=0, description="Standard deviation of each marker coordinate [mm].")
    drop_probability: Number = Field(default=0.05, ge=0, lt=1, description="Probability that a frame is lost.")
    window_start_ms: Number = Field(default=10.0, ge=0, description="First frame after the commanded release [ms].")
    window_end_ms: Number | None = Field(
        default=None, gt=0, description="Last frame after the commanded release [ms]; null: the planned flight time."
    )
    outlier_probability: Number = Field(
        default=0.0, ge=0, lt=0.5, description="Probability that a marker seen is a gross error (a reflection, a marker "
        "taken for another) instead; the ballistic fit is robust to them (0: none, so seeded runs stay as they were)."
    )
    outlier_mm: Number = Field(default=20.0, gt=0, description="How far an outlier lies from the true marker [mm], in a random direction.")

    @model_validator(mode="after")
    def _window_in_order(self) -> PlantCamera:
        if self.window_end_ms is not None and self.window_end_ms <= self.window_start_ms:
            raise FieldError(("window_end_ms",), f"must be > window_start_ms ({_num(self.window_start_ms)}): the camera "
                                                 f"would see no frame (got {_num(self.window_end_ms)})")
        return self


class PlantLoading(FileModel):
    """How a part comes from the belt's end onto the waiting arm: a carrier lifts it over the outer stopper and sets it down."""

    carrier_speed_mm_s: Number = Field(default=500.0, gt=0, description="Speed of the carrier along its path [mm/s].")
    lift_mm: Number = Field(
        default=3.0, gt=0, description="How far above the stoppers' tops the part's resting face is carried [mm] (it crosses "
        "the outer stopper)."
    )
    drop_mm: Number = Field(
        default=0.0, ge=0, description="Height above the thin plate at which the carrier lets the part go [mm] (0: set down; "
        "dropped 0.5 mm at -45° it slides 0.6 mm down the plate)."
    )
    settle_ms: Number = Field(default=100.0, gt=0, description="Time the part settles on the held arm after it is let go [ms].")
    placement_error_mm: Number = Field(
        default=0.0, description="Where the carrier sets the part down, along the arm (outward positive), off its place by the "
        "inner stopper [mm]: a systematic error."
    )
    placement_noise_mm: Number = Field(default=0.0, ge=0, description="Standard deviation of a random error along the arm, drawn per part (seeded) [mm].")
    tolerance_mm: Number = Field(
        default=0.5, gt=0, description="A part that settles farther than this from its place on the plate is misloaded and "
        "not thrown [mm]."
    )
    tolerance_deg: Number = Field(default=0.5, gt=0, description="... or turned by more than this relative to the arm [deg].")


class Plant(FileModel):
    """The simulated plant: integrator settings and how the world differs from the nominal model."""

    time_step_ms: Number = Field(
        default=0.5, gt=0, le=0.5,
        description="Integrator step [ms], at most 0.5 (at 1/240 s the part sinks into the 2 mm stopper and thin walls tunnel).",
    )
    solver_iterations: Annotated[int, Strict(), Field(ge=1, le=MAX_SOLVER_ITERATIONS)] = Field(
        default=50, description=f"Contact solver iterations per step (at most {MAX_SOLVER_ITERATIONS}).")
    settle_ms: Number = Field(default=50.0, ge=0, description="Time the part rests on the held arm before the motion [ms].")
    tracking: PlantTracking = Field(default_factory=PlantTracking, description="The joint's PD compensator.")
    joint_friction: PlantFriction = Field(default_factory=PlantFriction, description="The joint's true friction.")
    part_error: PlantPartError = Field(default_factory=PlantPartError, description="The part's true mass properties.")
    contact: PlantContact = Field(default_factory=PlantContact, description="Contact between the part and the arm.")
    stoppers: PlantStoppers = Field(default_factory=PlantStoppers, description="The stoppers as built.")
    release: PlantRelease = Field(default_factory=PlantRelease, description="Braking at release.")
    camera: PlantCamera = Field(default_factory=PlantCamera, description="The flight camera.")
    loading: PlantLoading = Field(default_factory=PlantLoading, description="How a part comes from the conveyor onto the arm.")

    @model_validator(mode="after")
    def _camera_on_the_clock(self) -> Plant:
        steps = 1000.0 / self.camera.rate_hz / self.time_step_ms
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            raise FieldError(
                ("camera", "rate_hz"),
                f"the frame period must be a whole number of time steps ({_num(self.time_step_ms)} ms; got {_num(self.camera.rate_hz)} Hz)",
            )
        return self


def _default(model, key: str) -> float:
    return float(model.model_fields[key].default)


def trial_steps_problem(plant: Plant, landing_settle_ms: float | None) -> tuple[tuple, str] | None:
    """(field path in the layout, message) when the longest trial takes more than MAX_TRIAL_STEPS plant steps, else None.

    A trial is simulated step by step, its record allocated up front: settling, the motion (at most
    LONGEST_MOTION_S), then after the release the flight (at most LONGEST_FLIGHT_S) or the camera's window if
    longer, and for the production throw the landing (``landing_settle_ms``; None: an ideal capture's short look).
    The message names the key that moved furthest from its default toward a longer trial.
    """
    after_learning = max(LONGEST_FLIGHT_S, (plant.camera.window_end_ms or 0.0) / 1e3)
    landing = IDEAL_LANDING_S if landing_settle_ms is None else landing_settle_ms / 1e3
    fixed = LONGEST_MOTION_S + max(after_learning, LONGEST_FLIGHT_S + landing)
    longest = plant.settle_ms / 1e3 + fixed
    dt = plant.time_step_ms / 1e3
    steps = math.ceil(longest / dt)
    if steps <= MAX_TRIAL_STEPS:
        return None
    # the key that moved furthest from its default toward a longer trial: a duration (how many times its default)
    # or the time step (how many times finer than its default)
    moved = {("plant", "settle_ms"): plant.settle_ms / _default(Plant, "settle_ms"),
             ("plant", "camera", "window_end_ms"): after_learning / LONGEST_FLIGHT_S,
             ("plant", "time_step_ms"): _default(Plant, "time_step_ms") / plant.time_step_ms}
    if landing_settle_ms is not None:
        from .schema_cell import Landing

        moved[("landing", "settle_ms")] = landing_settle_ms / _default(Landing, "settle_ms")
    blamed = max(moved, key=moved.get)
    parts = [f"{_num(plant.settle_ms)} ms settling", f"up to {_num(LONGEST_MOTION_S)} s of motion",
             f"up to {_num(max(after_learning, LONGEST_FLIGHT_S + landing))} s after the release"]
    return blamed, (f"a trial would take up to {steps:,} plant steps ({', '.join(parts)}, at {_num(plant.time_step_ms)} ms "
                    f"a step); at most {MAX_TRIAL_STEPS:,} (see docs/input_limits.md)")


def loading_steps_problem(plant: Plant, belt_end_from_pivot_mm: float, plate_length_mm: float,
                          stopper_height_mm: float) -> tuple[tuple, str] | None:
    """(field path in the layout, message) when loading a part would take more than MAX_TRIAL_STEPS plant steps.

    The carrier's path (:func:`cell.sim.loading.carrier_path`) is bounded by the layout: from the belt's end to the
    pivot, out beyond the plate's tip (its outer end, or the outer stopper beyond it) and back in to the part's place,
    plus its lifts; then it presses the part down (LOADING_PRESS_S) and the part settles. The message names the key
    that moved furthest from its default toward a longer loading.
    """
    lo, st = plant.loading, plant.stoppers
    reach_mm = plate_length_mm + st.inner_clearance_mm + st.outer_clearance_mm + 2 * st.thickness_mm
    path_mm = belt_end_from_pivot_mm + 2 * reach_mm + 4 * (stopper_height_mm + lo.lift_mm + lo.drop_mm)
    seconds = path_mm / lo.carrier_speed_mm_s + LOADING_PRESS_S + lo.settle_ms / 1e3
    steps = math.ceil(seconds / (plant.time_step_ms / 1e3))
    if steps <= MAX_TRIAL_STEPS:
        return None
    moved = {("plant", "loading", "carrier_speed_mm_s"): _default(PlantLoading, "carrier_speed_mm_s") / lo.carrier_speed_mm_s,
             ("plant", "loading", "settle_ms"): lo.settle_ms / _default(PlantLoading, "settle_ms"),
             ("plant", "stoppers", "inner_clearance_mm"): st.inner_clearance_mm / _default(PlantStoppers, "inner_clearance_mm"),
             ("plant", "stoppers", "outer_clearance_mm"): st.outer_clearance_mm / _default(PlantStoppers, "outer_clearance_mm"),
             ("plant", "time_step_ms"): _default(Plant, "time_step_ms") / plant.time_step_ms}
    blamed = max(moved, key=moved.get)
    return blamed, (f"loading a part would take up to {steps:,} plant steps (a carrier path of up to {path_mm:,.0f} mm at "
                    f"{_num(lo.carrier_speed_mm_s)} mm/s, then {_num(lo.settle_ms)} ms settling, at "
                    f"{_num(plant.time_step_ms)} ms a step); at most {MAX_TRIAL_STEPS:,} (see docs/input_limits.md)")
