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


def resolve_reference(referrer: str, ref: str, what: str = "file") -> tuple[str | None, str | None]:
    """Resolve ``ref`` written in the file ``referrer``.

    Returns
    -------
    (path, None) — the path to open, as messages should show it (relative to
    the working directory when ``referrer`` was), or (None, why) — a short
    message for ``file:line:col: field: why``.
    """
    given = Path(ref)
    if given.is_absolute():
        return None, f"must be relative to the folder of {referrer!r} (got the absolute path {ref!r})"
    base = Path(referrer).parent
    shown = os.path.normpath(base / given)
    try:
        resolved = Path(shown).resolve()
        own = base.resolve()
        root = project_root(base)
    except (OSError, RuntimeError) as e:  # symlink loops, permissions
        return None, f"cannot resolve {shown!r} ({e})"
    if not (resolved.is_relative_to(root) or resolved.is_relative_to(own)):
        return None, f"must stay inside the project folder {str(root)!r} (got {ref!r}, which resolves to {str(resolved)!r})"
    if not resolved.exists():
        return None, f"{what} not found (looked for {shown!r})"
    if not resolved.is_file():
        return None, f"{shown!r} is not a file"
    return shown, None
