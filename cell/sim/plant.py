"""The plant as a user holds it: one PyBullet world, trials on demand, and its camera."""

from __future__ import annotations

import numpy as np

from .camera import BallisticFit, Frames, fit_ballistic, observe
from .record import TrialRecord
from .spec import PartBody, PlantSpec
from .throw import ThrowCommand, run_trial
from .world import World


class Plant:
    """The simulated cell for one part: throw, then look at the flight.

    Parameters
    ----------
    spec : the plant (arm, mismatch, camera), e.g. from :func:`cell.task.files.load.plant_spec`.
    part : the part, e.g. from :func:`cell.task.files.load.part_body`.

    Each Plant owns its own PyBullet client; close it (or use ``with``) when done.
    Trials are deterministic: the same command gives the same record.
    """

    def __init__(self, spec: PlantSpec, part: PartBody):
        self.spec = spec
        self.part = part
        self.world = World(spec, part)

    def throw(self, command: ThrowCommand) -> TrialRecord:
        """Simulate one throw; the ground truth, step by step."""
        return run_trial(self.world, command)

    def measure(self, record: TrialRecord, flight_time: float, rng: np.random.Generator) -> tuple[Frames, BallisticFit]:
        """The camera's frames of a throw and the ballistic fit evaluated at ``flight_time`` [s after release]."""
        frames = observe(record, self.part, self.spec.camera, flight_time, rng)
        return frames, fit_ballistic(frames, flight_time)

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> Plant:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
