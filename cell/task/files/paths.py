"""References between files: relative to the referring file, and never outside the project.

A job names its layout and parts, a layout its fixtures' parts, by paths
relative to the referring file's folder. The path may not be absolute and
must resolve (symlinks followed) inside the *project folder* — the nearest
folder, from the referring file's own upward, that holds a ``parts``,
``layouts`` or ``tasks`` folder — or inside the referring file's own folder
when there is no such project.
"""

from __future__ import annotations

import os
from pathlib import Path

PROJECT_FOLDERS = ("parts", "layouts", "tasks")


def project_root(folder: Path) -> Path:
    """The project folder of a file in ``folder`` (see the module docstring)."""
    folder = folder.resolve()
    for candidate in (folder, *folder.parents):
        if any((candidate / name).is_dir() for name in PROJECT_FOLDERS):
            return candidate
    return folder


def _written(referrer: str, ref: str) -> str | None:
    """Why ``ref`` cannot be a path at all (None if it can)."""
    if not ref:
        return "must not be empty"
    if any(ord(c) < 32 or ord(c) == 127 for c in ref):
        return f"a path cannot hold control characters (got {ref!r})"
    if Path(ref).is_absolute():
        return f"must be relative to the folder of {referrer!r} (got the absolute path {ref!r})"
    return None


def _kind_of(shown: str, resolved: Path, what: str) -> str | None:
    """Why the file at ``resolved`` cannot be read as ``what`` (None if it is a file)."""
    try:
        if not resolved.exists():
            return f"{what} not found (looked for {shown!r})"
        if not resolved.is_file():
            return f"{shown!r} is not a file"
    except OSError as e:  # a name too long for the file system
        return f"cannot look up {shown!r} ({e.strerror or e})"
    return None


def resolve_reference(referrer: str, ref: str, what: str = "file") -> tuple[str | None, str | None]:
    """Resolve ``ref`` written in the file ``referrer``.

    Returns
    -------
    (path, None) — the path to open, as messages should show it (relative to
    the working directory when ``referrer`` was), or (None, why) — a short
    message for ``file:line:col: field: why``.
    """
    why = _written(referrer, ref)
    if why:
        return None, why
    base = Path(referrer).parent
    shown = os.path.normpath(base / ref)
    try:
        resolved = Path(shown).resolve()
        own = base.resolve()
        root = project_root(base)
        itself = resolved == Path(referrer).resolve()
    except (OSError, RuntimeError) as e:  # symlink loops, permissions, names too long
        return None, f"cannot resolve {shown!r} ({getattr(e, 'strerror', None) or e})"
    if not (resolved.is_relative_to(root) or resolved.is_relative_to(own)):
        return None, f"must stay inside the project folder {str(root)!r} (got {ref!r}, which resolves to {str(resolved)!r})"
    if itself:
        return None, f"refers to {referrer!r} itself (got {ref!r})"
    why = _kind_of(shown, resolved, what)
    return (None, why) if why else (shown, None)


def resolve_below(referrer: str, ref: str, what: str = "file") -> tuple[str | None, str | None]:
    """Like :func:`resolve_reference`, but ``ref`` must lie in the referrer's own folder or below it (a part's mesh)."""
    why = _written(referrer, ref)
    if why:
        return None, why.replace(f"the folder of {referrer!r}", "the part file's folder")
    base = Path(referrer).parent
    shown = str(base / ref)
    try:
        resolved = Path(shown).resolve()
        inside = resolved.is_relative_to(base.resolve())
        itself = resolved == Path(referrer).resolve()
    except (OSError, RuntimeError) as e:  # symlink loops, permissions, names too long
        return None, f"cannot resolve {shown!r} ({getattr(e, 'strerror', None) or e})"
    if not inside:
        return None, f"must lie in the part file's folder or below it (got {ref!r})"
    if itself:
        return None, f"refers to {referrer!r} itself (got {ref!r})"
    why = _kind_of(shown, resolved, what)
    return (None, why) if why else (shown, None)
