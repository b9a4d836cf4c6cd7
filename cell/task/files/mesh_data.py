"""What loading a part reads of its mesh, as plain arrays: enough to load it again without trimesh.

A part's mesh (:mod:`.mesh`) is parsed and checked by trimesh, whose import alone (scipy.spatial, scipy.optimize)
is most of the start-up of ``cell validate`` and ``cell plan``. What loading the part then reads of it — the
vertices and faces as loaded, the mass properties, the convex hull — is a :class:`MeshData`, which
:mod:`.mesh_cache` stores so that an unchanged mesh is read back without trimesh. The full
:class:`trimesh.Trimesh` (for the plant, the 3-D scene, a message listing the faces a mesh can rest on) is built
from the same vertices and faces when first asked for (:attr:`MeshData.trimesh`).

It offers the names of :class:`trimesh.Trimesh` that loading reads (``vertices``, ``faces``, ``triangles``,
``extents``, ``volume``, ``center_mass``, ``mass_properties``, ``convex_hull``, ``is_volume``), so that
:func:`cell.model.resting_geometry` and the checks take either.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import trimesh


@dataclass(frozen=True)
class MassProperties:
    """Mass properties at unit density, as trimesh gives them: volume [m³], centre of mass (3,) [m], inertia (3, 3)
    about the centre of mass [m⁵] (kg m² per kg/m³)."""

    volume: float
    center_mass: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class Hull:
    """The mesh's convex hull: its vertices (k, 3) [m] and its faces' outward unit normals (h, 3)."""

    vertices: np.ndarray
    face_normals: np.ndarray


@dataclass(frozen=True)
class MeshData:
    """A closed, checked mesh in the part frame P [m], and what loading a part reads of it.

    Attributes
    ----------
    vertices : (n, 3) float, m — as loaded (merged, scaled to m).
    faces : (f, 3) int64 — triangles, indices into ``vertices``, consistently wound.
    mass : mass properties at unit density (:class:`MassProperties`).
    hull : the convex hull (:class:`Hull`).
    """

    vertices: np.ndarray = field(repr=False)
    faces: np.ndarray = field(repr=False)
    mass: MassProperties = field(repr=False)
    hull: Hull = field(repr=False)

    # Only checked meshes become MeshData (:func:`.mesh.mesh_from_file`, :func:`.mesh.shape_mesh`): closed volumes.
    is_volume = True

    @classmethod
    def of(cls, mesh: trimesh.Trimesh) -> MeshData:
        """The data of a loaded, checked mesh; its :attr:`trimesh` is ``mesh`` itself."""
        props = mesh.mass_properties
        hull = mesh.convex_hull
        data = cls(np.array(mesh.vertices, float), np.array(mesh.faces, np.int64),
                   MassProperties(float(props.volume), np.array(props.center_mass, float), np.array(props.inertia, float)),
                   Hull(np.array(hull.vertices, float), np.array(hull.face_normals, float)))
        data.__dict__["trimesh"] = mesh  # cached_property's slot: no second mesh built
        return data

    @property
    def volume(self) -> float:
        return self.mass.volume

    @property
    def center_mass(self) -> np.ndarray:
        return self.mass.center_mass

    @property
    def mass_properties(self) -> MassProperties:
        return self.mass

    @property
    def convex_hull(self) -> Hull:
        return self.hull

    @property
    def extents(self) -> np.ndarray:
        """(3,) m — the axis-aligned bounding box's size."""
        return np.ptp(self.vertices, axis=0)

    @property
    def triangles(self) -> np.ndarray:
        """(f, 3, 3) m — each face's corners."""
        return self.vertices[self.faces]

    @cached_property
    def trimesh(self) -> trimesh.Trimesh:
        """The mesh as trimesh holds it (built from ``vertices`` and ``faces`` on first use, imports trimesh)."""
        import trimesh

        from cell.signals import protected

        with protected():
            return trimesh.Trimesh(vertices=self.vertices, faces=self.faces, process=False)
