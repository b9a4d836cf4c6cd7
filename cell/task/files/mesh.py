"""The part's mesh, in the part frame P and in metres: read from a mesh file, or generated from a shape.

The mesh (trimesh) is what mass properties, the resting geometry and the
plant use. A mesh file is checked before trimesh parses it (size; the faces
and vertices it holds, read from its header — a PLY's however long, a binary
STL's against the file's size — or counted line by line; text encoding) and
after (triangles, finite vertices, thickness, a closed volume, one connected
body: two disjoint cubes are not one rigid part); a generated shape (box, H, T)
is extruded from its outline. trimesh runs as a protected stretch
(:func:`cell.signals.protected`): it catches ``BaseException`` in places, and
would swallow a Ctrl-C.
The H and T outlines lie in the part's x–z plane and are extruded along y,
centred on the bounding box (see :mod:`.schema_shapes`).
"""

from __future__ import annotations

import io
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cell.limits import MAX_MESH_BYTES, MAX_MESH_FACES, MAX_MESH_VERTICES, MAX_NUMBER, MESH_FORMATS, MIN_MESH_EXTENT_M
from cell.signals import protected

from .errors import CellInputError, clip, message
from .marked_yaml import Marks
from .paths import resolve_below
from .read import read_bytes
from .schema import MeshRef, Shape
from .schema_shapes import HShape, TShape
from .units import MM

if TYPE_CHECKING:  # imported where a mesh is parsed or built: a part whose mesh is cached needs no trimesh
    import trimesh

# trimesh logs without a handler of its own: without this, its warnings about a bad mesh would reach stderr
# through logging's last resort, under the one-line error.
logging.getLogger("trimesh").addHandler(logging.NullHandler())


@dataclass(frozen=True)
class MeshFile:
    """A mesh file's bytes that passed the checks made before parsing: ``shown`` its path as messages name it,
    ``kind`` its format (``obj``, ``stl``, …)."""

    shown: str
    kind: str
    raw: bytes


def read_mesh_file(source: str, ref: MeshRef, marks: Marks) -> tuple[MeshFile | None, str | None]:
    """The referenced mesh file's bytes, checked before any parsing (path, format, size, declared counts,
    encoding); (file, None) or (None, error line)."""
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
    try:
        faces, vertices = declared_counts(raw, kind)
    except ValueError as e:
        return fail(f"mesh {shown!r} {e}")
    if faces > MAX_MESH_FACES:
        return fail(f"mesh {shown!r} has {faces} faces (at most {MAX_MESH_FACES}, the limit for cell files; simplify it)")
    if vertices > MAX_MESH_VERTICES:
        return fail(f"mesh {shown!r} has {vertices} vertices (at most {MAX_MESH_VERTICES}, the limit for cell files; "
                    f"simplify it)")
    if kind in ("obj", "off"):  # text formats: say so here rather than let trimesh guess an encoding
        try:
            raw.decode("utf-8")
        except UnicodeDecodeError as e:
            line = raw.count(b"\n", 0, e.start) + 1
            return fail(f"mesh {shown!r} is not UTF-8 text (byte {raw[e.start]:#04x} on line {line})")
    return MeshFile(shown, kind, raw), None


def parse_mesh_file(file: MeshFile, source: str, ref: MeshRef, marks: Marks) -> tuple[trimesh.Trimesh | None, str | None]:
    """Parse a mesh file read by :func:`read_mesh_file` and check it (see :func:`_checked`), in m; (mesh, None) or
    (None, error line)."""
    import trimesh

    shown = file.shown

    def fail(what: str) -> tuple[None, str]:
        return None, message(source, marks.at(("mesh", "file")), ("mesh", "file"), what)

    try:
        with protected(), np.errstate(all="ignore"):
            mesh = trimesh.load_mesh(io.BytesIO(file.raw), file_type=file.kind, process=True)
    except Exception as e:  # trimesh raises many kinds (ValueError, KeyError, IndexError, ...) for bad files
        return fail(f"cannot load mesh {shown!r} ({type(e).__name__}: {clip(str(e))})")
    with protected():
        return _checked(mesh, ref, shown, fail)


def mesh_from_file(source: str, ref: MeshRef, marks: Marks) -> tuple[trimesh.Trimesh | None, str | None]:
    """Load the referenced mesh in m; (mesh, None) or (None, error line)."""
    file, error = read_mesh_file(source, ref, marks)
    if error:
        return None, error
    return parse_mesh_file(file, source, ref, marks)


def _checked(mesh, ref: MeshRef, shown: str, fail):
    """The loaded mesh in m, or the error line: triangles, finite, thick enough, closed, one body."""
    import trimesh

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
    bodies = mesh.body_count
    if bodies > 1:
        return fail(f"mesh {shown!r} is {bodies} separate bodies, not one (a part is one rigid, connected body: join "
                    f"them, or make each a part of its own)")
    return mesh, None


def declared_counts(raw: bytes, kind: str) -> tuple[int, int]:
    """(faces, vertices) a mesh file holds or says it holds, read before trimesh parses it; ValueError (a phrase
    after the mesh's name) for a header that cannot be right.

    OBJ: its ``f`` and ``v`` lines, counted. STL: a binary one's count, which must fit the file's size
    (84 + 50 bytes a triangle), else ASCII text with ``endfacet`` per triangle. PLY: the ``element face`` and
    ``element vertex`` lines of its header, however long the header is. OFF: the counts line after ``OFF``.
    """
    if kind == "obj":
        def lines(tag: bytes) -> int:
            return raw.count(b"\n" + tag + b" ") + raw.count(b"\n" + tag + b"\t") + raw.startswith(tag + b" ")

        return lines(b"f"), lines(b"v")
    if kind == "stl":
        return _stl_counts(raw)
    if kind == "glb":
        return _glb_counts(raw)
    if kind == "ply":
        return _ply_counts(raw)
    return _off_counts(raw)


def _stl_counts(raw: bytes) -> tuple[int, int]:
    if len(raw) >= 84:
        n = int.from_bytes(raw[80:84], "little")
        if len(raw) == 84 + 50 * n:  # binary: the header's count fits the size
            return n, 3 * n
    text = raw.lstrip()[:5].lower() == b"solid" and b"\0" not in raw[:1024]
    if not text:
        if len(raw) < 84:
            raise ValueError(f"is not an STL: {len(raw)} bytes, fewer than a binary STL's 84-byte header, and not text")
        n = int.from_bytes(raw[80:84], "little")
        raise ValueError(f"is a binary STL whose header says {n} triangles (84 + 50 × {n} = {84 + 50 * n} bytes), but "
                         f"the file has {len(raw)} bytes: it is cut short or not an STL")
    n = raw.count(b"endfacet")
    return n, 3 * n


def _ply_counts(raw: bytes) -> tuple[int, int]:
    end = raw.find(b"end_header")
    if not raw.startswith(b"ply") or end < 0:
        raise ValueError("is not a PLY file (it must start with 'ply' and have an 'end_header' line)")
    counts = {"face": 0, "vertex": 0}
    for line in raw[:end].decode("latin-1").splitlines():
        words = line.split()
        if len(words) == 3 and words[0] == "element" and words[1] in counts:
            if not words[2].isdigit():
                raise ValueError(f"declares {words[2][:20]!r} {words[1]}s (not a count)")
            counts[words[1]] = max(counts[words[1]], int(words[2]))
    return counts["face"], counts["vertex"]


def _off_counts(raw: bytes) -> tuple[int, int]:
    words: list[str] = []
    for line in raw[:1 << 16].decode("latin-1").splitlines():  # the counts come first, after comments
        words += line.split("#", 1)[0].split()
        if len(words) >= 4:
            break
    if words[:1] == ["OFF"]:
        words = words[1:]
    elif words and words[0].startswith("OFF"):  # "OFF" glued to the counts
        words[0] = words[0][3:]
    counts = [int(w) for w in words[:2] if w.isdigit()]
    return (counts[1], counts[0]) if len(counts) == 2 else (0, 0)


def _glb_counts(raw: bytes) -> tuple[int, int]:
    """(triangles, vertices) a binary glTF's JSON chunk declares: its index (else position) accessors' counts / 3,
    and its position accessors' counts."""
    import json

    try:
        length = int.from_bytes(raw[12:16], "little")
        if raw[:4] != b"glTF" or raw[16:20] != b"JSON" or length > len(raw):
            return 0, 0
        doc = json.loads(raw[20:20 + length])
        accessors = doc.get("accessors", [])

        def count(index) -> int:
            return int(accessors[index]["count"]) if isinstance(index, int) and 0 <= index < len(accessors) else 0

        faces = vertices = 0
        for mesh in doc.get("meshes", []):
            for prim in mesh.get("primitives", []):
                position = prim.get("attributes", {}).get("POSITION")
                faces += count(prim.get("indices", position)) // 3
                vertices += count(position)
        return faces, vertices
    except (ValueError, TypeError, KeyError, IndexError, AttributeError):
        return 0, 0  # trimesh says what is wrong with it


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
    import trimesh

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
    import trimesh

    if shape.box_mm is not None:
        return trimesh.creation.box(extents=np.asarray(shape.box_mm) * MM)
    letter = shape.h if shape.h is not None else shape.t
    assert letter is not None  # the schema demands exactly one kind
    return extrude(letter_outline(letter) * MM, letter.thickness_mm * MM)
