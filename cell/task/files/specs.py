"""A loaded file as the rest of cell sees it: the validated model, where it came from, what it resolved to.

:mod:`.load` builds these; :mod:`.nominal` turns them into the nominal model in SI.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING


from cell.model import RestingGeometry

from .errors import CellInputError, did_you_mean
from .marked_yaml import Marks
from .mesh_data import MeshData
from .pieces import Pieces
from .schema import PartFile, RestingPose

if TYPE_CHECKING:
    import trimesh

    from .schema_layout import LayoutFile


@dataclass(frozen=True)
class PartSpec:
    """A loaded part file.

    Attributes
    ----------
    data : PartFile — the validated file (units as written).
    path : Path — the file, as given.
    mesh_data : the part's closed mesh in the part frame P [m] as plain arrays, with its mass properties and hull
        (:class:`~.mesh_data.MeshData`; :attr:`mesh` is the same mesh as a :class:`trimesh.Trimesh`).
    resting : pose name → RestingGeometry (kg, kg m², m), in file order.
    marks : line:col of the file's keys (for later messages about this part).
    pieces : the part as convex pieces in P [m] — what the compiler sweeps and the plant collides
        (:mod:`.pieces`).
    """

    data: PartFile
    path: Path
    mesh_data: MeshData = field(repr=False, compare=False)
    resting: Mapping[str, RestingGeometry]
    marks: Marks = field(repr=False, compare=False)
    pieces: Pieces | None = field(default=None, repr=False, compare=False)

    @property
    def name(self) -> str:
        return self.data.name

    @property
    def mesh(self) -> trimesh.Trimesh:
        """The part's mesh as trimesh holds it (built on first use when the part came from the mesh cache)."""
        return self.mesh_data.trimesh

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return next(iter(self.resting.values())).mass

    @property
    def pose_names(self) -> tuple[str, ...]:
        return tuple(self.resting)

    def pose(self, name: str | None = None) -> RestingPose:
        """The resting pose called ``name`` (None: the first); CellInputError if there is none."""
        if name is None:
            return self.data.resting_poses[0]
        for pose in self.data.resting_poses:
            if pose.name == name:
                return pose
        hint = did_you_mean(name, list(self.resting), noun="poses")
        raise CellInputError(f"{self.path}: part {self.name!r} has no resting pose {name!r} ({hint})")

    def geometry(self, pose: str | None = None) -> RestingGeometry:
        """Resting geometry in pose ``pose`` (None: the first)."""
        return self.resting[self.pose(pose).name]


@dataclass(frozen=True)
class LayoutSpec:
    """A loaded layout file.

    Attributes
    ----------
    data : LayoutFile — the validated file (units as written).
    path : Path — the file, as given.
    marks : line:col of the file's keys.
    fixture_parts : fixture name → its loaded part (filled in once the layout is checked,
        :func:`cell.task.geometry.layout_checks.load_layout`).
    """

    data: LayoutFile
    path: Path
    marks: Marks = field(repr=False, compare=False)
    fixture_parts: Mapping[str, PartSpec] = field(default_factory=lambda: MappingProxyType({}), repr=False, compare=False)

    @property
    def name(self) -> str:
        return self.data.name
