"""`cell.sweep`: Monte Carlo campaigns over plant uncertainty on Dask (``cell sweep``).

``ranges`` — the uncertain plant parameters, their default ranges, applying a draw;
``sample`` — one seeded run of a job on a
perturbed plant (what a worker runs); ``stats`` — success rate, its interval,
parameters associated with failure; ``campaign`` — the Dask map and the results file.
"""

from .campaign import SweepResult, run_sweep
from .ranges import DEFAULT_RANGES, Range, draw, perturbed

__all__ = ["DEFAULT_RANGES", "Range", "SweepResult", "draw", "perturbed", "run_sweep"]
