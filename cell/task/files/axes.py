"""Part axes by name (``+x`` … ``-z``) and the rotations they name: the one home of the axis table.

A file says how a part sits with two of its axes: a resting pose on the arm
(``down``, ``outward``), a nest's held part or a placement (``down``,
``along``). Both are the same construction: the axis named ``along`` (or
``outward``) maps to the frame's x (the arm's u), the opposite of ``down``
to its y (the arm's v), and z = x × y completes a proper rotation.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

AXES: dict[str, tuple[float, float, float]] = {
    "+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0),
}
Axis = Literal["+x", "-x", "+y", "-y", "+z", "-z"]
# A direction in the part frame: an axis by name, or a vector (x, y, z) — e.g. a slanted face's outward normal.
Direction = Axis | tuple[float, float, float]
PERPENDICULAR_TOL_DEG = 0.5  # two vectors a file gives as perpendicular may be this far off (typed to 3–4 digits)


def direction(d: Direction) -> np.ndarray:
    """(3,) unit vector of an axis name or a vector (not zero: the schema checks)."""
    if isinstance(d, str):
        return np.array(AXES[d])
    v = np.asarray(d, float)
    return v / np.linalg.norm(v)


def show(d: Direction) -> str:
    """An axis as its name, a vector as ``[x, y, z]``."""
    return d if isinstance(d, str) else "[" + ", ".join(f"{c:g}" for c in d) + "]"


def perpendicular_to(axis: str) -> list[str]:
    """The axis names perpendicular to ``axis`` (what may go with it as ``outward`` or ``along``)."""
    return [a for a in AXES if a[1] != axis[1]]


def axes_rotation(down: Direction, along: Direction) -> np.ndarray:
    """(3, 3) R_FP of a part whose axis ``along`` points along +x of frame F and ``down`` along −y.

    Rows are F's axes written in the part frame P (so the columns are P's axes in F). Vectors are
    normalised and ``along`` made exactly perpendicular to ``down`` (axis names already are).
    """
    b = -direction(down)
    a = direction(along)
    if not isinstance(along, str) or not isinstance(down, str):
        a = a - (a @ b) * b
        a = a / np.linalg.norm(a)
    return np.vstack([a, b, np.cross(a, b)]) + 0.0  # + 0.0: no negative zeros


def R_AP(pose) -> np.ndarray:
    """(3, 3) rotation of the part frame P in the arm frame A for a resting pose (``down``, ``outward``).

    The ``outward`` part axis maps to u, the opposite of ``down`` to v, and w = u × v.
    """
    return axes_rotation(pose.down, pose.outward)
