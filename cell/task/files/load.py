"""Part, layout and ranges files as validated, immutable specs.

The flow is read → parse (with marks) → validate (pydantic, :mod:`.schema`)
→ resolve (mesh, resting geometry, the fixtures' parts) — each step in
:mod:`.read`, :mod:`.mesh` and here. Every problem of a file is collected
and raised at once as a :class:`~cell.task.files.errors.CellInputError`, one
line each, ``file:line:col: field.path: what is wrong``.

Units: the files carry their units in their keys (mm, deg, deg/s); the specs
keep the file's values; :mod:`.nominal` is where they become SI.
"""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from cell.limits import MAX_BODIES, MAX_NESTS
from cell.model import RestingGeometry, resting_geometry
from cell.model.support import offered, stable_poses

from .axes import PERPENDICULAR_TOL_DEG, R_AP, direction, show
from .errors import CellInputError, message, referred
from .marked_yaml import FieldPath
from . import mesh_cache
from .mesh import parse_mesh_file, read_mesh_file, shape_mesh
from .mesh_data import MeshData
from .paths import resolve_below, resolve_reference
from .pieces import DecompositionError, Pieces
from .plausibility import marker_problems, warn_layout
from .read import PathLike, load_file
from .schema import PartFile, RestingPose
from .specs import LayoutSpec, PartSpec

if TYPE_CHECKING:
    from .schema_ranges import Range

# The repository root holds the cell package; its data folders (parts/, layouts/) sit there in the
# editable install we use.
REPO_ROOT = Path(__file__).resolve().parents[3]
DEFAULT_LAYOUT = REPO_ROOT / "layouts" / "paper_cell.yaml"
DEFAULT_PART = REPO_ROOT / "parts" / "block.yaml"


# --------------------------------------------------------------------------- parts


def load_part(path: PathLike | None = None) -> PartSpec:
    """Load a part file: validate it, load its mesh and compute every resting pose's geometry.

    What the mesh gives (its arrays, mass properties, hull and convex pieces) is read from the mesh cache
    (:mod:`.mesh_cache`) when the mesh is unchanged, without trimesh; else the mesh is parsed, checked and
    decomposed, and the cache written.

    Parameters
    ----------
    path : the part YAML; None for :data:`DEFAULT_PART`.

    Raises
    ------
    CellInputError — every problem of the file at once.
    """
    path = _default(path, DEFAULT_PART, "part")
    loaded = load_file(path, PartFile)
    part, source, marks = loaded.data, loaded.source, loaded.marks
    if part.mesh is not None:
        file, error = read_mesh_file(source, part.mesh, marks)
        if error:
            raise CellInputError(error)
        key = mesh_cache.key_of("file", file.kind, part.mesh.units, file.raw)
    else:
        assert part.shape is not None  # schema: exactly one of mesh / shape
        file, key = None, mesh_cache.key_of("shape", part.shape.model_dump_json())
    folder = mesh_cache.folder_for(Path(path))
    cached = mesh_cache.read(folder, key)
    if cached is not None:
        mesh, pieces = cached
    else:
        if file is not None:
            loaded_mesh, error = parse_mesh_file(file, source, part.mesh, marks)
            if error:
                raise CellInputError(error)
        else:
            loaded_mesh = shape_mesh(part.shape)
        mesh, pieces = MeshData.of(loaded_mesh), None
    mass = part.mass_kg if part.mass_kg is not None else part.density_kgpm3 * float(mesh.volume)
    resting: dict[str, RestingGeometry] = {}
    errors = []
    poses = []
    for i, pose in enumerate(part.resting_poses):
        here = ("resting_poses", i)
        pose, why = _on_a_face(mesh, pose)
        poses.append(pose)
        try:
            if why:
                raise ValueError(why)
            resting[pose.name] = resting_geometry(mesh, mass, R_AP(pose))
        except ValueError as e:
            errors.append(message(source, marks.at(here), here, f"pose {pose.name!r}: {e} (down {show(pose.down)}, "
                                  f"outward {show(pose.outward)}); {offered(stable_poses(mesh.trimesh))}"))
    if errors:
        raise CellInputError(errors)
    part = part.model_copy(update={"resting_poses": tuple(poses)})
    if pieces is None:
        pieces = _pieces(source, part, mesh.trimesh, marks)
        mesh_cache.write(folder, key, mesh, pieces)
    spec = PartSpec(part, Path(path), mesh, MappingProxyType(resting), marks, pieces)
    problems = marker_problems(spec)  # markers the camera could not measure the part by
    if problems:
        raise CellInputError(problems)
    return spec


def _on_a_face(mesh, pose: RestingPose) -> tuple[RestingPose, str | None]:
    """A pose named by a face normal, snapped to the mesh's face (within PERPENDICULAR_TOL_DEG); axes stay as written."""
    if isinstance(pose.down, str):
        return pose, None
    hull = mesh.convex_hull
    normals = np.asarray(hull.face_normals, float)
    asked = direction(pose.down)
    k = int(np.argmax(normals @ asked))
    off = float(np.degrees(np.arccos(np.clip(normals[k] @ asked, -1.0, 1.0))))
    if off > PERPENDICULAR_TOL_DEG:
        return pose, f"no face of the mesh has its outward normal along {show(pose.down)} (the nearest is {off:.1f}° off)"
    return pose.model_copy(update={"down": tuple(float(c) for c in normals[k] + 0.0)}), None


def _pieces(source: str, part: PartFile, mesh, marks) -> Pieces:
    """The part's convex pieces; a mesh file's decomposition cached beside it."""
    from .decompose import convex_pieces  # (here: a part read from the mesh cache needs no trimesh)

    if part.mesh is None:
        return convex_pieces(mesh)
    where = ("mesh", "file")
    shown, _ = resolve_below(source, part.mesh.file, "mesh file")
    mesh_path = Path(shown)
    try:
        return convex_pieces(mesh, cache_dir=mesh_path.parent, name=mesh_path.stem)
    except DecompositionError as e:
        raise CellInputError(message(source, marks.at(where), where, f"mesh {shown!r}: {e}")) from None


# --------------------------------------------------------------------------- layouts


def read_layout(path: PathLike | None = None) -> LayoutSpec:
    """Read a layout file: its schema, its counts and its arm; not yet its geometry or its fixtures' parts.

    A layout is *loaded* once its geometry checks too
    (:func:`cell.task.geometry.layout_checks.load_layout`, which every caller uses).

    Parameters
    ----------
    path : the layout YAML; None for :data:`DEFAULT_LAYOUT`.

    Raises
    ------
    CellInputError — every problem of the file at once.
    """
    from .schema_layout import LayoutFile  # (here: reading a part builds no layout model)

    path = _default(path, DEFAULT_LAYOUT, "layout")
    loaded = load_file(path, LayoutFile)
    spec = LayoutSpec(loaded.data, Path(path), loaded.marks)
    _within_counts(spec)  # before the geometry checks, which look at every nest and every pair of bodies
    from .nominal import arm_model  # (here: a part file needs no arm model, nor the flight inverse it brings)

    arm_model(spec)  # the model's own invariants, reported now rather than at planning time
    warn_layout(spec)  # valid but implausible values: warnings (errors with --strict)
    return spec


def fixture_parts(layout: LayoutSpec) -> tuple[dict[str, PartSpec], list[tuple[FieldPath, str]], list[str]]:
    """The parts of the layout's fixtures, loaded: (fixture name → part, problems at the layout's keys, problems
    of the part files themselves, each in its own file and pointing back at the layout)."""
    source, marks = str(layout.path), layout.marks
    parts: dict[str, PartSpec] = {}
    here_errors: list[tuple[FieldPath, str]] = []
    elsewhere: list[str] = []
    for i, fx in enumerate(layout.data.fixtures):
        here = ("fixtures", i, "part")
        path, why = resolve_reference(source, fx.part, "part file")
        if why:
            here_errors.append((here, why))
            continue
        try:
            parts[fx.name] = load_part(path)
        except CellInputError as e:
            elsewhere.extend(referred(e.errors, source, marks.at(here), here))
    return parts, here_errors, elsewhere


def _within_counts(spec: LayoutSpec) -> None:
    data, source = spec.data, str(spec.path)
    nests = sum(p.nests.count for p in data.pallets)
    if nests > MAX_NESTS:
        where = ("pallets",)
        raise CellInputError(message(source, spec.marks.at(where), where, f"{nests} nests in all pallets "
                                     f"(at most {MAX_NESTS}, the limit for cell files)"))
    bodies = len(data.pallets) + len(data.fixtures) + len(data.obstacles)
    if bodies > MAX_BODIES:
        where = max(("pallets",), ("fixtures",), ("obstacles",), key=lambda k: len(getattr(data, k[0])))
        raise CellInputError(message(source, spec.marks.at(where), where, f"{bodies} pallets, fixtures and obstacles "
                                     f"(at most {MAX_BODIES}, the limit for cell files)"))


def _default(path: PathLike | None, default: Path, kind: str) -> PathLike:
    if path is not None:
        return path
    if not default.is_file():
        raise CellInputError(
            f"{default}: default {kind} file not found (looked in {default.parent}, under {REPO_ROOT}, "
            f"the folder that holds the cell package); give a {kind} file instead"
        )
    return default



# --------------------------------------------------------------------------- a sweep's ranges


def load_ranges(path: PathLike | None = None) -> tuple[Range, ...]:
    """The ranges a sweep draws from: the defaults, changed by ``path`` (None: the defaults)."""
    from .schema_ranges import DEFAULT_RANGES, Range, RangesFile  # (here: a part or a layout file needs none)

    if path is None:
        return DEFAULT_RANGES
    loaded = load_file(path, RangesFile)
    table = loaded.data.ranges
    return tuple(r if getattr(table, r.name) is None else
                 Range(r.name, getattr(table, r.name).low, getattr(table, r.name).high, r.doc, loaded.source, loaded.marks)
                 for r in DEFAULT_RANGES)
