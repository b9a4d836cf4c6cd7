"""The mesh cache: what loading a part derives from its mesh, on disk, so that an unchanged mesh needs no trimesh.

Parsing and checking a mesh (:mod:`.mesh`), its mass properties and hull (:class:`~.mesh_data.MeshData`) and its
convex pieces (:mod:`.decompose`) need trimesh, whose import (it imports scipy.spatial and scipy.optimize) is
most of the start-up of ``cell validate`` and ``cell plan``. Each depends only on the mesh's bytes (or the
generated shape), its units and the code that derives them, so a part whose mesh passed its checks once is
read back from one entry, ``mesh-<key>.json``, in the compile cache's folder: ``$CELL_CACHE_DIR`` if set,
else ``.cell-cache/`` of the part's project folder (the folder holding ``parts``/``layouts``/``tasks``), which
the compile cache also trims.

The key digests the mesh file's bytes, its format and units (or the shape as validated), trimesh's version and
the source of the modules that derive the entry. Nothing read is trusted: an entry is a header line (format,
key, the SHA-256 of the payload) and a payload line of JSON, decoded into arrays that are checked again
(shapes, finite values, face indices in range, a positive volume, pieces of at least four points). An entry
that cannot be read, does not match its name, fails its digest or does not decode is ignored with one warning
and overwritten; a missing one is a plain miss; a mesh that fails its checks is never stored (its error is
found again, with the file's name, every time). A folder that cannot be written only warns.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np

from .mesh_data import Hull, MassProperties, MeshData
from .paths import project_root
from .pieces import Pieces
from .pieces_error import PiecesError

FORMAT = "cell.mesh/1"
FOLDER = ".cell-cache"
# The modules whose code decides what an entry holds (with cell.limits): a change to any of them is a new key.
_DERIVED_BY = ("mesh.py", "mesh_data.py", "mesh_cache.py", "box_union.py", "decompose.py", "pieces.py",
               "pieces_error.py")


class MeshCacheWarning(UserWarning):
    """A mesh cache entry was ignored, or the cache could not be written."""


@lru_cache(maxsize=1)
def _code_digest() -> str:
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in [here / name for name in _DERIVED_BY] + [here.parents[1] / "limits.py"]:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    h.update(_trimesh_version().encode())
    return h.hexdigest()


def _trimesh_version() -> str:
    """trimesh's version, from its installed metadata's folder name (importlib.metadata would cost ~40 ms)."""
    from importlib.util import find_spec

    spec = find_spec("trimesh")
    if spec is not None and spec.origin:
        site = Path(spec.origin).resolve().parents[1]
        try:
            names = [n for n in os.listdir(site) if n.startswith("trimesh-") and n.endswith(".dist-info")]
        except OSError:
            names = []
        if len(names) == 1:
            return names[0]
    from importlib.metadata import version

    return version("trimesh")


def key_of(*parts: bytes | str) -> str:
    """The key of an entry: a digest of what defines the mesh (bytes, format, units; or the shape) and the code."""
    h = hashlib.sha256(_code_digest().encode())
    for part in parts:
        data = part.encode() if isinstance(part, str) else part
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()[:40]


def folder_for(part_path: Path) -> Path:
    """Where a part's entries live: ``$CELL_CACHE_DIR``, else ``.cell-cache/`` in the part's project folder."""
    env = os.environ.get("CELL_CACHE_DIR")
    return Path(env) if env else project_root(Path(part_path).parent) / FOLDER


def _path(folder: Path, key: str) -> Path:
    return Path(folder) / f"mesh-{key}.json"


# --------------------------------------------------------------------------- reading


def read(folder: Path, key: str) -> tuple[MeshData, Pieces] | None:
    """The entry stored under ``key``, or None (a miss; an entry that is not whole and right also warns)."""
    path = _path(folder, key)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as e:
        return _ignored(path, f"cannot read it ({e.strerror or e})")
    head, _, payload = raw.partition(b"\n")
    try:
        header = json.loads(head)
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            return _ignored(path, "not an entry of this format")
        if header.get("key") != key:
            return _ignored(path, "written for another key")
        if hashlib.sha256(payload).hexdigest() != header.get("sha256"):
            return _ignored(path, "its contents do not match their digest (corrupt)")
        entry = _decode(json.loads(payload))
    except (ValueError, TypeError, KeyError, AttributeError, IndexError, RecursionError) as e:
        return _ignored(path, f"it does not decode ({type(e).__name__}: {e})")
    try:
        os.utime(path)  # recently used: the last to go when the compile cache trims the folder
    except OSError:
        pass
    return entry


def _ignored(path: Path, why: str) -> None:
    warnings.warn(f"ignoring the mesh cache entry {path}: {why}", MeshCacheWarning, stacklevel=3)
    return None


def _array(value, shape: tuple, dtype=float) -> np.ndarray:
    """``value`` as an array of ``shape`` (None: any length on that axis), every element finite."""
    a = np.array(value, dtype=dtype)
    if a.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, a.shape)):
        raise ValueError(f"an array of shape {a.shape}, not {shape}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise ValueError("a coordinate that is not finite")
    return a


def _decode(data: dict) -> tuple[MeshData, Pieces]:
    vertices = _array(data["vertices"], (None, 3))
    faces = _array(data["faces"], (None, 3), np.int64)
    if len(vertices) < 4 or len(faces) < 4 or faces.min() < 0 or faces.max() >= len(vertices):
        raise ValueError("faces that do not index the vertices")
    mass = MassProperties(float(data["volume"]), _array(data["center_mass"], (3,)), _array(data["inertia"], (3, 3)))
    if not (np.isfinite(mass.volume) and mass.volume > 0):
        raise ValueError(f"volume {mass.volume!r}")
    hull = Hull(_array(data["hull_vertices"], (None, 3)), _array(data["hull_normals"], (None, 3)))
    if len(hull.vertices) < 4 or len(hull.face_normals) < 4:
        raise ValueError("a hull with fewer than four vertices or faces")
    p = data["pieces"]
    vertices_p = tuple(_array(v, (None, 3)) for v in p["vertices"])
    if not vertices_p or any(len(v) < 4 for v in vertices_p):
        raise ValueError("a convex piece with fewer than four points")
    if p["method"] not in ("boxes", "hull", "coacd"):
        raise ValueError(f"pieces made by {p['method']!r}")
    if p["method"] == "coacd" and p["coacd"] != _coacd_version():
        raise ValueError(f"pieces made by CoACD {p['coacd']}, not the installed {_coacd_version()}")
    error = PiecesError(*(float(p["error"][k]) for k in ("volume_excess", "hausdorff_m", "uncovered_m", "spacing_m")))
    threshold = None if p["threshold"] is None else float(p["threshold"])
    pieces = Pieces(vertices_p, p["method"], error, threshold, cached=p["method"] == "coacd")
    return MeshData(vertices, faces, mass, hull), pieces


def _coacd_version() -> str:
    from importlib.metadata import version

    return version("coacd")


# --------------------------------------------------------------------------- writing


def write(folder: Path, key: str, mesh: MeshData, pieces: Pieces) -> None:
    """Store the entry atomically (a temporary file renamed into place); a folder that cannot be written only warns."""
    import tempfile

    payload = json.dumps({  # repr floats: an exact round trip
        "vertices": mesh.vertices.tolist(), "faces": mesh.faces.tolist(), "volume": mesh.mass.volume,
        "center_mass": mesh.mass.center_mass.tolist(), "inertia": mesh.mass.inertia.tolist(),
        "hull_vertices": mesh.hull.vertices.tolist(), "hull_normals": mesh.hull.face_normals.tolist(),
        "pieces": {"vertices": [np.asarray(v, float).tolist() for v in pieces.vertices], "method": pieces.method,
                   "error": pieces.error.as_dict(), "threshold": pieces.threshold,
                   "coacd": _coacd_version() if pieces.method == "coacd" else None},
    }, allow_nan=False, separators=(",", ":")).encode()
    header = json.dumps({"format": FORMAT, "key": key, "sha256": hashlib.sha256(payload).hexdigest()}).encode()
    folder = Path(folder)
    path = _path(folder, key)
    try:
        _prepare(folder)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=".json")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(header + b"\n" + payload)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # as any file the user writes (mkstemp makes it private)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as e:
        warnings.warn(f"mesh cache: cannot write {path} ({e.strerror or e})", MeshCacheWarning, stacklevel=2)


def _prepare(folder: Path) -> None:
    """The folder, with the compile cache's ``.gitignore`` and ``CACHEDIR.TAG`` (neither git nor backups take it)."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in ((".gitignore", "# the compile cache of cell: never committed\n*\n"),
                       ("CACHEDIR.TAG", "Signature: 8a477f597d28d172789f06886806bc55\n"
                                        "# the compile cache of cell (https://bford.info/cachedir/)\n")):
        if not (folder / name).exists():
            (folder / name).write_text(text)
