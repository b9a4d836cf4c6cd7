"""The part's mesh, in the part frame P and in metres: read from a mesh file, or generated from a shape.

The mesh (trimesh) is what mass properties, the resting geometry and the
plant use. A mesh file is checked before trimesh parses it (size, declared
faces, text encoding) and after (triangles, finite vertices, thickness, a
closed volume); a generated shape (box, H, T) is extruded from its outline.
The H and T outlines lie in the part's x–z plane and are extruded along y,
centred on the bounding box (see :mod:`.schema_shapes`).
"""

from __future__ import annotations

import io
import logging
from pathlib import Path

import numpy as np
import trimesh

from cell.limits import MAX_MESH_BYTES, MAX_MESH_FACES, MAX_NUMBER, MESH_FORMATS, MIN_MESH_EXTENT_M

from .errors import CellInputError, clip, message
from .marked_yaml import Marks
from .paths import resolve_below
from .read import read_bytes
from .schema import MeshRef, Shape
from .schema_shapes import HShape, TShape
from .units import MM

# trimesh logs without a handler of its own: without this, its warnings about a bad mesh would reach stderr
# through logging's last resort, under the one-line error.
logging.getLogger("trimesh").addHandler(logging.NullHandler())


def mesh_from_file(source: str, ref: MeshRef, marks: Marks) -> tuple[trimesh.Trimesh | None, str | None]:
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
        mesh.apply_scale(MM)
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
    if kind == "glb":
        return _glb_faces(raw)
    header = raw[:4096].decode("latin-1").split()
    if kind == "ply":  # "element face N" in the header
        counts = [header[i + 2] for i in range(len(header) - 2) if header[i] == "element" and header[i + 1] == "face"]
    else:  # off: "OFF nv nf ne"
        counts = header[2:3] if header[:1] == ["OFF"] else header[1:2]
    return max((int(c) for c in counts if c.isdigit()), default=0)


def _glb_faces(raw: bytes) -> int:
    """The triangles a binary glTF's JSON chunk declares (its index, else position, accessors' counts / 3)."""
    import json

    try:
        length = int.from_bytes(raw[12:16], "little")
        if raw[:4] != b"glTF" or raw[16:20] != b"JSON" or length > len(raw):
            return 0
        doc = json.loads(raw[20:20 + length])
        accessors = doc.get("accessors", [])
        total = 0
        for mesh in doc.get("meshes", []):
            for prim in mesh.get("primitives", []):
                index = prim.get("indices", prim.get("attributes", {}).get("POSITION"))
                total += int(accessors[index]["count"]) // 3 if isinstance(index, int) and index < len(accessors) else 0
        return total
    except (ValueError, TypeError, KeyError, IndexError, AttributeError):
        return 0  # trimesh says what is wrong with it


def letter_outline(letter: HShape | TShape) -> np.ndarray:
    """(n, 2) outline of the letter in (x, z) [mm], counter-clockwise, no repeated point."""
    if isinstance(letter, HShape):
        w, h, bar = letter.width_mm / 2, letter.height_mm / 2, letter.bar_mm / 2
        i = w - letter.leg_mm
        pts = [(-w, -h), (-i, -h), (-i, -bar), (i, -bar), (i, -h), (w, -h),
               (w, h), (i, h), (i, bar), (-i, bar), (-i, h), (-w, h)]
    else:
        w, h, s = letter.width_mm / 2, letter.height_mm / 2, letter.stem_mm / 2
        z = h - letter.bar_mm
        pts = [(-s, -h), (s, -h), (s, z), (w, z), (w, h), (-w, h), (-w, z), (-s, z)]
    return np.array(pts, float)


def triangulate(polygon: np.ndarray) -> list[tuple[int, int, int]]:
    """Ear-clipping triangulation of a simple counter-clockwise polygon (n, 2); triangles are CCW index triples."""
    idx = list(range(len(polygon)))
    tris: list[tuple[int, int, int]] = []

    def cross(o, a, b) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    guard = 0
    while len(idx) > 3:
        guard += 1
        if guard > 10 * len(polygon) ** 2:
            raise ValueError("polygon is not simple")
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = polygon[i0], polygon[i1], polygon[i2]
            if cross(a, b, c) <= 1e-12:
                continue  # reflex or degenerate corner
            inside = any(
                cross(a, b, polygon[j]) >= 0 and cross(b, c, polygon[j]) >= 0 and cross(c, a, polygon[j]) >= 0
                for j in idx if j not in (i0, i1, i2)
            )
            if not inside:
                tris.append((i0, i1, i2))
                del idx[k]
                break
    tris.append((idx[0], idx[1], idx[2]))
    return tris


def extrude(outline_xz: np.ndarray, thickness: float) -> trimesh.Trimesh:
    """A closed prism: the CCW (x, z) outline [m] extruded along y over [−thickness/2, thickness/2]."""
    n = len(outline_xz)
    half = thickness / 2
    front = np.column_stack([outline_xz[:, 0], np.full(n, -half), outline_xz[:, 1]])  # y = −t/2
    back = front + np.array([0.0, thickness, 0.0])  # y = +t/2
    vertices = np.vstack([front, back])
    faces = []
    for a, b, c in triangulate(outline_xz):
        # CCW in (x, z) has its normal along x × z = −y: right for the y = −t/2 cap, reversed for y = +t/2.
        faces.append((a, b, c))
        faces.append((n + a, n + c, n + b))
    for i in range(n):
        j = (i + 1) % n
        # the outline runs CCW in (x, z): its outward side is to the right of each edge
        faces.append((i, n + i, n + j))
        faces.append((i, n + j, j))
    mesh = trimesh.Trimesh(vertices=vertices, faces=np.array(faces), process=True)
    if not mesh.is_volume:  # a bug, not bad input: the outline comes from a validated shape
        raise RuntimeError("extruded outline is not a closed volume")
    return mesh


def shape_mesh(shape: Shape) -> trimesh.Trimesh:
    """The watertight mesh of a generated shape [m], in the part frame P."""
    if shape.box_mm is not None:
        return trimesh.creation.box(extents=np.asarray(shape.box_mm) * MM)
    letter = shape.h if shape.h is not None else shape.t
    assert letter is not None  # the schema demands exactly one kind
    return extrude(letter_outline(letter) * MM, letter.thickness_mm * MM)
