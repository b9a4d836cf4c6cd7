"""Part geometry on the arm, from a mesh and a resting pose.

Arm frame (the paper's u–v frame, translated): u along the arm, outward from
the pivot; v normal to the arm's top surface; w = u × v, out of the throwing
plane (world −y). A part lies on one face; its centre of mass sits at arm
coordinates (r, d), r the throwing radius and d the height above the arm's
top surface (which passes through the pivot).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .support import support

if TYPE_CHECKING:
    import trimesh


@dataclass(frozen=True)
class RestingGeometry:
    """What the nominal model needs of a part resting on one face.

    Attributes
    ----------
    mass : float, kg
    inertia : float, kg m^2 — moment of inertia about the CoM, about the
        throwing-plane normal w.
    height : float, m — CoM height above the resting face (the contact surface).
    l_A, l_B : float, m — distances along u from the CoM to the ends of the
        resting edge: A the outer end (u = +l_A), B the inner one (u = −l_B).
        Eqs (2)–(3) of the paper come out as written with this choice.
    """

    mass: float
    inertia: float
    height: float
    l_A: float
    l_B: float

    def __post_init__(self) -> None:
        for name in ("mass", "inertia", "height", "l_A", "l_B"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name} must be finite and > 0 (got {value!r})")


def resting_geometry(mesh: trimesh.Trimesh, mass: float, R_AP: np.ndarray) -> RestingGeometry:
    """Resting geometry of a part from its mesh.

    Parameters
    ----------
    mesh : trimesh.Trimesh, vertices in m, in the part frame P. Must be a
        closed volume (its mass properties are integrated over the volume).
    mass : float, kg — total mass; the part is taken as homogeneous.
    R_AP : (3, 3) float — rotation of the part frame P in the arm frame A
        (columns: P's axes expressed in u, v, w).

    The resting face is the lowest face of the convex hull in the pose
    (:func:`~cell.model.support.support`); A and B are its extreme vertices
    along u. Raises ValueError, with the reason, when no face points down
    (a vertex or an edge does) or the centre of mass is not above the face.
    """
    if not mesh.is_volume:
        raise ValueError("mesh is not a closed, consistently oriented volume")
    R_AP = np.asarray(R_AP, dtype=float)
    if not np.allclose(R_AP.T @ R_AP, np.eye(3), atol=1e-9) or np.linalg.det(R_AP) < 0:
        raise ValueError("R_AP is not a proper rotation")
    props = mesh.mass_properties  # unit density
    volume = float(props.volume)
    if volume <= 0:
        raise ValueError("mesh has no volume")
    com_P = np.asarray(props.center_mass)
    # trimesh's inertia is about the CoM, for unit density: scale to the mass.
    I_P = np.asarray(props.inertia) * (mass / volume)
    I_A = R_AP @ I_P @ R_AP.T
    inertia_w = float(I_A[2, 2])

    hull_A = (R_AP @ (mesh.convex_hull.vertices - com_P).T).T
    rest = support(hull_A)
    no_face = rest.no_face_reason()
    if no_face:
        raise ValueError(no_face)
    l_A, l_B = rest.u_range[1], -rest.u_range[0]
    if rest.margin <= 0 or l_A <= 0 or l_B <= 0:
        outside = max(-rest.margin, 0.0)
        raise ValueError(
            "the centre of mass is not above the resting face in this pose: the part would tip over "
            f"(it lies {outside * 1e3:.1f} mm outside the face)"
        )
    return RestingGeometry(mass=float(mass), inertia=inertia_w, height=rest.height, l_A=l_A, l_B=l_B)
