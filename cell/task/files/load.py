"""Load part and layout files into validated, immutable specs; convert them to SI models.

The flow is read → parse (with marks) → validate (pydantic, :mod:`.schema`)
→ resolve (mesh, resting geometry) → convert (:func:`arm_model`,
:func:`throw_model`). Every problem of a file is collected and raised at
once as a :class:`~cell.task.files.errors.CellInputError`, one line each,
``file:line:col: field.path: what is wrong``.

Units: the files carry their units in their keys (mm, deg, deg/s); the specs
keep the file's values; :func:`arm_model` and :func:`throw_model` are where
they become SI (m, rad, rad/s, kg m²).
"""

from __future__ import annotations

import io
import logging
import os
import stat
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Generic, TypeVar

import numpy as np
import trimesh
from pydantic import BaseModel, ValidationError

from cell.limits import MAX_BODIES, MAX_MESH_BYTES, MAX_MESH_FACES, MAX_NESTS, MAX_NUMBER, MAX_YAML_BYTES, MESH_FORMATS, \
    MIN_MESH_EXTENT_M
from cell.model import ArmModel, RestingGeometry, ThrowModel, TorqueSpeedCurve, resting_geometry

from .errors import CellInputError, capped, clip, did_you_mean, message, show, validation_messages
from .marked_yaml import Mark, Marks, Parsed, YamlSyntaxError, parse
from .paths import resolve_below
from .schema import LayoutFile, MeshRef, PartFile, RestingPose

PathLike = str | os.PathLike

# The repository root is the parent of the `cell` package; its data folders
# (parts/, layouts/) sit there in the editable install we use.
REPO_ROOT = Path(__file__).resolve().parents[3]
DEFAULT_LAYOUT = REPO_ROOT / "layouts" / "paper_cell.yaml"
DEFAULT_PART = REPO_ROOT / "parts" / "block.yaml"

_MM = 1e-3  # m per mm
_AXIS = {
    "+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0),
}

M = TypeVar("M", bound=BaseModel)

# trimesh logs without a handler of its own: without this, its warnings about a bad mesh would reach stderr
# through logging's last resort, under the one-line error.
logging.getLogger("trimesh").addHandler(logging.NullHandler())


# --------------------------------------------------------------------------- specs


@dataclass(frozen=True)
class Loaded(Generic[M]):
    """A validated file: its model, where it came from and where each key was written.

    Attributes
    ----------
    data : the validated pydantic model of the file.
    source : str — the path as the user gave it (used in messages).
    marks : line:col of every key, value and item, by field path.
    """

    data: M
    source: str
    marks: Marks = field(repr=False, compare=False)


@dataclass(frozen=True)
class PartSpec:
    """A loaded part file.

    Attributes
    ----------
    data : PartFile — the validated file (units as written).
    path : Path — the file, as given.
    mesh : trimesh.Trimesh — the part's closed mesh in the part frame P, vertices in m.
    resting : pose name → RestingGeometry (kg, kg m², m), in file order.
    marks : line:col of the file's keys (for later messages about this part).
    """

    data: PartFile
    path: Path
    mesh: trimesh.Trimesh = field(repr=False, compare=False)
    resting: Mapping[str, RestingGeometry]
    marks: Marks = field(repr=False, compare=False)

    @property
    def name(self) -> str:
        return self.data.name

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
    """

    data: LayoutFile
    path: Path
    marks: Marks = field(repr=False, compare=False)

    @property
    def name(self) -> str:
        return self.data.name


# --------------------------------------------------------------------------- reading files


def read_bytes(source: str, limit: int, what: str = "file") -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes; CellInputError (one line) otherwise.

    A FIFO would block the open and a device (``/dev/zero``) never end, so
    only regular files are read, and never more than ``limit`` + 1 bytes.
    """
    raw = _read_bounded(source, limit)
    if len(raw) > limit:
        raise CellInputError(f"{source}: {what} too large (more than {_size(limit)}; the limit for cell files, "
                             f"see docs/input_limits.md)")
    return raw


def _read_bounded(source: str, limit: int) -> bytes:
    if not source:
        raise CellInputError("'': no file name given")
    if "\0" in source:
        raise CellInputError(f"{source!r}: a file name cannot hold a NUL character")
    try:
        st = os.stat(source)
        if stat.S_ISDIR(st.st_mode):
            raise CellInputError(f"{source}: is a folder, not a file")
        if not stat.S_ISREG(st.st_mode):
            raise CellInputError(f"{source}: not a regular file (a device, pipe or socket)")
        if st.st_size > limit:
            raise CellInputError(f"{source}: file too large ({_size(st.st_size)}; at most {_size(limit)}, the limit "
                                 f"for cell files, see docs/input_limits.md)")
        with open(source, "rb") as f:
            return f.read(limit + 1)
    except FileNotFoundError:
        raise CellInputError(f"{source}: file not found") from None
    except OSError as e:  # permissions, symlink loops, names too long
        raise CellInputError(f"{source}: cannot read the file ({e.strerror or e})") from None


def _size(n: int) -> str:
    return f"{n / 1024 / 1024:.1f} MiB" if n >= 1024 * 1024 else (f"{n / 1024:.0f} KiB" if n >= 1024 else f"{n} bytes")


def _read_text(source: str) -> str:
    raw = read_bytes(source, MAX_YAML_BYTES)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw.count(b"\n", 0, e.start) + 1
        col = e.start - (raw.rfind(b"\n", 0, e.start) + 1) + 1
        raise CellInputError(f"{source}:{line}:{col}: not UTF-8 text (byte {raw[e.start]:#04x})") from None


def read_document(source: str) -> Parsed:
    """Read and parse one YAML file, within the limits; CellInputError (one line) if it cannot be."""
    text = _read_text(source)
    try:
        return parse(text)
    except YamlSyntaxError as e:
        raise CellInputError(message(source, e.mark, (), e.message)) from None


def load_file(path: PathLike, model: type[M]) -> Loaded[M]:
    """Read, parse and validate one YAML file against ``model``.

    Parameters
    ----------
    path : the file; messages name it as given.
    model : a :mod:`cell.task.files.schema` file model (PartFile, LayoutFile, ...).

    Raises
    ------
    CellInputError — with every problem of the file, sorted by position.
    """
    source = os.fspath(path)
    parsed = read_document(source)
    expected = ", ".join(model.model_fields)
    if parsed.data is None:
        raise CellInputError(message(source, Mark(1, 1), (), f"the file is empty (expected a mapping with keys: {expected})"))
    if not isinstance(parsed.data, dict):
        what = f"the top level must be a mapping of keys (got {show(parsed.data)}; expected keys: {expected})"
        raise CellInputError(message(source, parsed.marks.at(()), (), what))
    _right_kind(source, parsed, model)
    found = [(p.mark, message(source, p.mark, p.path, p.message)) for p in parsed.problems]
    data = None
    try:
        data = model.model_validate(parsed.data)
    except ValidationError as e:
        found += validation_messages(source, e, model, parsed.marks, skip=[p.path for p in parsed.problems if p.dropped])
    if found or data is None:
        found.sort(key=lambda item: item[0])
        raise CellInputError(capped(source, [line for _, line in found]))
    return Loaded(data, source, parsed.marks)


# The key only one kind of file has (as `cell validate` tells them apart).
IDENTIFYING_KEYS = {"part": "resting_poses", "layout": "arm", "job": "layout"}


def _right_kind(source: str, parsed: Parsed, model: type[BaseModel]) -> None:
    """One line for a file of another kind (a job given as --cell), not a screen of unknown and missing keys."""
    from .schema import SCHEMAS

    kind = next((k for k, m in SCHEMAS.items() if m is model), None)
    if kind is None or IDENTIFYING_KEYS[kind] in parsed.data:
        return
    for other, key in IDENTIFYING_KEYS.items():
        if other != kind and key in parsed.data:
            where = (key,)
            raise CellInputError(message(source, parsed.marks.at(where), where, f"unknown key: this is a {other} file, "
                                         f"not a {kind} file (a {kind} file has {IDENTIFYING_KEYS[kind]}:)"))


# --------------------------------------------------------------------------- parts


def R_AP(pose: RestingPose) -> np.ndarray:
    """(3, 3) rotation of the part frame P in the arm frame A for a resting pose.

    Columns are P's axes in (u, v, w): the ``outward`` part axis maps to u,
    the opposite of ``down`` to v, and w = u × v completes a proper rotation.
    """
    a = np.array(_AXIS[pose.outward])
    b = -np.array(_AXIS[pose.down])
    # Rows are the arm's axes u, v, w written in the part frame.
    return np.vstack([a, b, np.cross(a, b)]) + 0.0  # + 0.0: no negative zeros


def _mesh_from_file(source: str, ref: MeshRef, marks: Marks) -> tuple[trimesh.Trimesh | None, str | None]:
    """Load the referenced mesh in m; (mesh, None) or (None, error line)."""
    mark = marks.at(("mesh", "file"))

    def fail(what: str) -> tuple[None, str]:
        return None, message(source, mark, ("mesh", "file"), what)

    shown, why = resolve_below(source, ref.file, "mesh file")
    if why:
        return fail(why)
    kind = Path(shown).suffix.lower().lstrip(".")
    if kind not in MESH_FORMATS:
        return fail(f"mesh {shown!r}: unsupported format {Path(shown).suffix or '(no extension)'!r} "
                    f"(one of {', '.join('.' + f for f in MESH_FORMATS)})")
    try:
        raw = read_bytes(shown, MAX_MESH_BYTES, "mesh file")
    except CellInputError as e:
        return fail(f"mesh {str(e)}")
    faces = _faces_declared(raw, kind)
    if faces > MAX_MESH_FACES:
        return fail(f"mesh {shown!r} has {faces} faces (at most {MAX_MESH_FACES}, the limit for cell files; simplify it)")
    if kind in ("obj", "off"):  # text formats: say so here rather than let trimesh guess an encoding
        try:
            raw.decode("utf-8")
        except UnicodeDecodeError as e:
            line = raw.count(b"\n", 0, e.start) + 1
            return fail(f"mesh {shown!r} is not UTF-8 text (byte {raw[e.start]:#04x} on line {line})")
    try:
        with np.errstate(all="ignore"):
            mesh = trimesh.load_mesh(io.BytesIO(raw), file_type=kind, process=True)
    except Exception as e:  # trimesh raises many kinds (ValueError, KeyError, IndexError, ...) for bad files
        return fail(f"cannot load mesh {shown!r} ({type(e).__name__}: {clip(str(e))})")
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        return fail(f"mesh {shown!r} has no triangles")
    if len(mesh.faces) > MAX_MESH_FACES:
        return fail(f"mesh {shown!r} has {len(mesh.faces)} triangles (at most {MAX_MESH_FACES}, the limit for cell files; simplify it)")
    v = np.asarray(mesh.vertices)
    if not np.isfinite(v).all() or np.abs(v).max() > MAX_NUMBER:
        return fail(f"mesh {shown!r}: vertex coordinates must be finite and at most {MAX_NUMBER:.0e} in magnitude")
    if ref.units == "mm":
        mesh.apply_scale(_MM)
    thinnest = float(np.min(mesh.extents))
    if thinnest < MIN_MESH_EXTENT_M:
        return fail(f"mesh {shown!r} is {thinnest:.3g} m thin (at least {MIN_MESH_EXTENT_M * 1e3:g} mm along each axis, "
                    f"the limit for cell files; are its units right?)")
    with np.errstate(all="ignore"):
        closed = mesh.is_volume and np.isfinite(mesh.volume) and mesh.volume > 0
    if not closed:
        return fail(f"mesh {shown!r} is not a closed volume (expected watertight, consistently wound, positive volume)")
    return mesh, None


def _faces_declared(raw: bytes, kind: str) -> int:
    """A cheap count of the faces a mesh file holds (or says it holds), read before trimesh parses it."""
    if kind == "obj":
        return raw.count(b"\nf ") + raw.count(b"\nf\t") + raw.startswith(b"f ")
    if kind == "stl":
        if len(raw) >= 84 and len(raw) == 84 + 50 * int.from_bytes(raw[80:84], "little"):
            return int.from_bytes(raw[80:84], "little")  # binary: the header's count fits the size
        return raw.count(b"facet")
    header = raw[:4096].decode("latin-1").split()
    if kind == "ply":  # "element face N" in the header
        counts = [header[i + 2] for i in range(len(header) - 2) if header[i] == "element" and header[i + 1] == "face"]
    else:  # off: "OFF nv nf ne"
        counts = header[2:3] if header[:1] == ["OFF"] else header[1:2]
    return max((int(c) for c in counts if c.isdigit()), default=0)


def _mesh_from_shape(part: PartFile) -> trimesh.Trimesh:
    from ..geometry.shapes import shape_mesh

    assert part.shape is not None  # schema: exactly one of mesh / shape
    return shape_mesh(part.shape)


def load_part(path: PathLike | None = None) -> PartSpec:
    """Load a part file: validate it, load its mesh and compute every resting pose's geometry.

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
        mesh, error = _mesh_from_file(source, part.mesh, marks)
        if error:
            raise CellInputError(error)
    else:
        mesh = _mesh_from_shape(part)
    mass = part.mass_kg if part.mass_kg is not None else part.density_kgpm3 * float(mesh.volume)
    resting: dict[str, RestingGeometry] = {}
    errors = []
    for i, pose in enumerate(part.resting_poses):
        try:
            resting[pose.name] = resting_geometry(mesh, mass, R_AP(pose))
        except ValueError as e:
            here = ("resting_poses", i)
            errors.append(message(source, marks.at(here), here, f"{e} (down {pose.down}, outward {pose.outward})"))
    if errors:
        raise CellInputError(errors)
    return PartSpec(part, Path(path), mesh, MappingProxyType(resting), marks)


# --------------------------------------------------------------------------- layouts


def load_layout(path: PathLike | None = None) -> LayoutSpec:
    """Load a layout file.

    Parameters
    ----------
    path : the layout YAML; None for :data:`DEFAULT_LAYOUT`.

    Raises
    ------
    CellInputError — every problem of the file at once.
    """
    path = _default(path, DEFAULT_LAYOUT, "layout")
    loaded = load_file(path, LayoutFile)
    spec = LayoutSpec(loaded.data, Path(path), loaded.marks)
    _within_counts(spec)  # before the geometry checks, which look at every nest and every pair of bodies
    arm_model(spec)  # the model's own invariants, reported now rather than at planning time
    from ..geometry.layout_checks import check_layout

    check_layout(spec)  # names, the arm's swept region, reach (needs geometry)
    return spec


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


def arm_model(layout: LayoutSpec) -> ArmModel:
    """The nominal arm of a layout, in SI.

    The main plate is a homogeneous box whose top surface passes through the
    pivot: its CoM is at arm coordinates (−pivot_offset, −thickness/2) [m],
    its inertia about the pivot about w is m(L² + t²)/12 + m|CoM|², plus the
    reflected ``extra_inertia_kgm2``. The thin plate and the stoppers are not
    given a mass: lump them into ``extra_inertia_kgm2`` if they matter.
    """
    a = layout.data.arm
    L, W, t = a.plate.length_mm * _MM, a.plate.width_mm * _MM, a.plate.thickness_mm * _MM
    m = a.plate.density_kgpm3 * L * W * t  # kg
    com_u, com_v = -a.pivot_offset_mm * _MM + 0.0, -t / 2  # m (+ 0.0: no negative zero)
    inertia = m * (L**2 + t**2) / 12 + m * (com_u**2 + com_v**2) + a.extra_inertia_kgm2
    theta_dot_max = np.deg2rad(a.theta_dot_max_deg_s)
    speeds = tuple(float(f * theta_dot_max) for f, _ in a.torque.speed_curve)
    torques = tuple(float(f * a.torque.peak_Nm) for _, f in a.torque.speed_curve)
    try:
        return ArmModel(
            inertia=float(inertia),
            first_moment_u=float(m * com_u),
            first_moment_v=float(m * com_v),
            theta_min=float(np.deg2rad(a.theta_min_deg)),
            theta_max=float(np.deg2rad(a.theta_max_deg)),
            theta_dot_max=float(theta_dot_max),
            torque_curve=TorqueSpeedCurve(speeds, torques),
            viscous_friction=float(a.viscous_friction_Nms),
            radius_min=a.thrower_plate.radius_min_mm * _MM,
            radius_max=a.thrower_plate.radius_max_mm * _MM,
            plate_thickness=a.thrower_plate.thickness_mm * _MM,
            stopper_height=a.stoppers.height_mm * _MM,
        )
    except ValueError as e:  # the schema should have caught it; never let it escape raw
        raise CellInputError(message(str(layout.path), layout.marks.at(("arm",)), ("arm",), str(e))) from None


def throw_model(layout: LayoutSpec, part: PartSpec, pose: str | None = None) -> ThrowModel:
    """The nominal throwing model of ``part`` resting in ``pose`` (None: its first pose) on the layout's arm."""
    return ThrowModel(part=part.geometry(pose), arm=arm_model(layout), gravity=layout.data.gravity_mps2)


# --------------------------------------------------------------------------- the plant (simulation only)


def plant_spec(layout: LayoutSpec):
    """The layout's plant in SI: the arm as built, gravity, the ``plant:`` section's mismatch and camera.

    Returns a :class:`cell.sim.spec.PlantSpec`. The nominal model never reads it.
    """
    from cell.sim import spec as sim

    a, pl = layout.data.arm, layout.data.plant
    L, W, t = a.plate.length_mm * _MM, a.plate.width_mm * _MM, a.plate.thickness_mm * _MM
    c, cam = pl.contact, pl.camera
    arm = sim.ArmBody(
        plate_length=L,
        plate_width=W,
        plate_thickness=t,
        plate_mass=a.plate.density_kgpm3 * L * W * t,
        pivot_offset=a.pivot_offset_mm * _MM,
        extra_inertia=a.extra_inertia_kgm2,
        theta_min=float(np.deg2rad(a.theta_min_deg)),
        theta_max=float(np.deg2rad(a.theta_max_deg)),
        theta_dot_max=float(np.deg2rad(a.theta_dot_max_deg_s)),
        torque_curve=arm_model(layout).torque_curve,
        thrower_plate_thickness=a.thrower_plate.thickness_mm * _MM,
        stopper_height=a.stoppers.height_mm * _MM,
    )
    return sim.PlantSpec(
        arm=arm,
        gravity=layout.data.gravity_mps2,
        sim=sim.SimSettings(time_step=pl.time_step_ms * 1e-3, solver_iterations=pl.solver_iterations, settle_time=pl.settle_ms * 1e-3),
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
            stiffness=None if c.stiffness_N_per_mm is None else c.stiffness_N_per_mm / _MM,
            damping=c.damping_Ns_per_m,
        ),
        stoppers=sim.Stoppers(
            inner_clearance=pl.stoppers.inner_clearance_mm * _MM,
            outer_clearance=pl.stoppers.outer_clearance_mm * _MM,
            thickness=pl.stoppers.thickness_mm * _MM,
        ),
        release=sim.ReleaseSpec(brake_fraction=pl.release.brake_fraction),
        camera=sim.CameraSpec(
            rate_hz=cam.rate_hz,
            noise=cam.noise_mm * _MM,
            drop_probability=cam.drop_probability,
            window_start=cam.window_start_ms * 1e-3,
            window_end=None if cam.window_end_ms is None else cam.window_end_ms * 1e-3,
            outlier_probability=cam.outlier_probability,
            outlier=cam.outlier_mm * _MM,
        ),
    )


def part_body(part: PartSpec, pose: str | None = None):
    """The part as the plant builds it (a :class:`cell.sim.spec.PartBody`), resting in ``pose``."""
    from cell.sim.spec import PartBody

    rest = part.pose(pose)
    mesh = part.mesh
    props = mesh.mass_properties  # unit density
    markers = part.data.markers
    return PartBody(
        name=part.name,
        pose=rest.name,
        vertices=np.asarray(mesh.vertices, float).copy(),
        faces=np.asarray(mesh.faces, int).copy(),
        mass=part.mass,
        com=np.asarray(props.center_mass, float).copy(),
        inertia=np.asarray(props.inertia, float) * (part.mass / float(props.volume)),
        R_AP=R_AP(rest),
        resting=part.geometry(rest.name),
        markers=None if markers is None else np.array([m.position_mm for m in markers], float) * _MM,
        marker_names=() if markers is None else tuple(m.name for m in markers),
    )
