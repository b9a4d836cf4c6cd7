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


def perpendicular_to(axis: str) -> list[str]:
    """The axis names perpendicular to ``axis`` (what may go with it as ``outward`` or ``along``)."""
    return [a for a in AXES if a[1] != axis[1]]


def axes_rotation(down: str, along: str) -> np.ndarray:
    """(3, 3) R_FP of a part whose axis ``along`` points along +x of frame F and ``down`` along −y.

    Rows are F's axes written in the part frame P (so the columns are P's axes in F).
    """
    a = np.array(AXES[along])
    b = -np.array(AXES[down])
    return np.vstack([a, b, np.cross(a, b)]) + 0.0  # + 0.0: no negative zeros


def R_AP(pose) -> np.ndarray:
    """(3, 3) rotation of the part frame P in the arm frame A for a resting pose (``down``, ``outward``).

    The ``outward`` part axis maps to u, the opposite of ``down`` to v, and w = u × v.
    """
    return axes_rotation(pose.down, pose.outward)
