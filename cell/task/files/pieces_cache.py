"""The cache of convex decompositions, beside the mesh: ``<mesh folder>/.cell-cache/<stem>.<digest>.pieces.json``.

A decomposition takes CoACD 0.5–5 s; its result depends only on the mesh as
loaded (vertices in m, faces: :func:`~.pieces.mesh_digest`), CoACD's version
and the bounds, all of which are in the file and its name. A cache file is a
convenience, never source data: it is not committed (``.gitignore``), it is
written atomically (a temporary file renamed into place, so a reader never
sees half a file and concurrent writers leave one whole file), a folder that
cannot be written is left alone (the decomposition is recomputed next time),
and a file is used only if it is whole and right: valid JSON of this format,
the same key, every coordinate finite, every piece a solid, and its pieces
still containing the mesh and within the bounds when measured again. Anything
else is ignored and overwritten.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import trimesh

from .pieces import COACD_THRESHOLDS, HAUSDORFF_MAX_M, MAX_PIECES, UNCOVERED_MAX_M, Pieces, within_bounds
from .pieces_error import PiecesError, measure

FORMAT = "cell.pieces"
VERSION = 1
FOLDER = ".cell-cache"


def _key() -> dict:
    from importlib.metadata import version

    return {"coacd": version("coacd"), "thresholds": list(COACD_THRESHOLDS), "hausdorff_max_m": HAUSDORFF_MAX_M,
            "uncovered_max_m": UNCOVERED_MAX_M, "max_pieces": MAX_PIECES}


def path_of(cache_dir: Path, name: str, digest: str) -> Path:
    return Path(cache_dir) / FOLDER / f"{name}.{digest[:16]}.pieces.json"


def read(cache_dir: Path, name: str, digest: str, mesh: trimesh.Trimesh):
    """The cached :class:`~.pieces.Pieces` of ``mesh``, or None (no file, or one that is not whole and right)."""
    path = path_of(cache_dir, name, digest)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    try:
        if (data["format"], data["version"], data["digest"], data["key"]) != (FORMAT, VERSION, digest, _key()):
            return None
        vertices = tuple(np.array(p, dtype=float) for p in data["pieces"])
        threshold = float(data["threshold"])
    except (KeyError, TypeError, ValueError):
        return None
    if not vertices or any(v.ndim != 2 or v.shape[1] != 3 or len(v) < 4 or not np.isfinite(v).all() for v in vertices):
        return None
    try:
        error = measure(mesh, vertices)  # measured again: a file that was edited by hand is not trusted
    except Exception:  # qhull refuses a flat or degenerate piece
        return None
    if not within_bounds(error):
        return None
    return Pieces(vertices, "coacd", error, threshold, cached=True)


def write(cache_dir: Path, name: str, digest: str, pieces) -> Path | None:
    """Write the decomposition atomically; None (and nothing written) when the folder cannot be written."""
    path = path_of(cache_dir, name, digest)
    data = {
        "format": FORMAT, "version": VERSION, "digest": digest, "key": _key(), "threshold": pieces.threshold,
        "error": pieces.error.as_dict(),
        "pieces": [np.asarray(v, float).tolist() for v in pieces.vertices],  # repr floats: an exact round trip
    }
    try:
        path.parent.mkdir(exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(data, f)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would hide the cache from the project's other users
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError:
        return None
    return path


__all__ = ["PiecesError", "path_of", "read", "write"]
