"""The files `cell` writes (run logs, sweep results, report figures): created exclusively, never silently replaced.

:func:`create` makes a new file with ``O_CREAT | O_EXCL``: of two commands writing to one name, the second is
refused at once, whichever of them checked first — not after a long compile, and never by finding its file
replaced by the other's. The new file is locked (``flock``) for as long as it is open. With ``force`` an
existing *regular* file is removed first — unless another command holds its lock, still writing it — (a device
such as ``/dev/full``, a FIFO, a socket or a folder never is) and the new one is still created exclusively, so
two forced writers cannot share one file either. :func:`publish` moves a finished temporary file into place
without replacing what is there (a hard link, then the temporary removed), or replacing it only with ``force``.

:func:`write_failure` tells a failing machine (a full disk, a quota, a file-size limit, an I/O error, a
read-only file system: exit 1)
from a bad name (exit 2). Nothing here imports anything of ``cell``.
"""

from __future__ import annotations

import errno
import fcntl
import os
import stat
from pathlib import Path

# The machine failed the write, not the user's choice of name: a full disk, a quota, a size limit, a device error, a
# file system mounted read-only.
WRITE_FAILURES = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EROFS})


class OutputExistsError(FileExistsError):
    """The output exists and overwriting it was not allowed (or it is not a regular file that may be replaced)."""


def write_failure(err: OSError) -> bool:
    """True when ``err`` is the machine failing a write (disk full, quota, size limit, I/O error)."""
    return err.errno in WRITE_FAILURES


def create(path, force: bool = False, what: str = "file") -> int:
    """A new file at ``path``, opened for writing (an fd); nothing else can have created it in between.

    Raises
    ------
    OutputExistsError — ``path`` exists (without ``force``), or is a folder, device, FIFO or socket.
    OSError — the file cannot be made (its folder is missing or read-only, the disk is full, ...),
        with ``filename`` set to ``path``.
    """
    path = Path(path)
    if refuse_early(path, force, what):
        try:
            os.unlink(path)  # a symlink: the link goes, never what it points at
        except FileNotFoundError:
            pass
        except OSError as e:
            raise OSError(e.errno, e.strerror, str(path)) from None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o644)
    except FileExistsError:
        raise OutputExistsError(f"{path}: the {what} appeared while this command started (another command writing "
                                f"it?); use another name") from None
    except OSError as e:
        raise OSError(e.errno, e.strerror, str(path)) from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # ours until it is closed (a forced writer checks it)
    except OSError:
        pass  # a file system without locks: exclusive creation still holds
    return fd


def refuse_early(path, force: bool = False, what: str = "file") -> bool:
    """Whether ``path`` exists (and may be replaced: ``force``, a regular file no one is writing); OutputExistsError
    if it may not be. :func:`create` checks this again, exclusively: call it first only to refuse at once, before
    a command's imports and loading (a second sweep onto one results file stops in a fraction of a second).

    Raises
    ------
    OutputExistsError — as :func:`create`. OSError — ``path`` cannot be looked at (``filename`` set).
    """
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return False
    except OSError as e:  # a name too long, a folder we may not look into
        raise OSError(e.errno, e.strerror, str(path)) from None
    if stat.S_ISDIR(st.st_mode) or (stat.S_ISLNK(st.st_mode) and path.is_dir()):
        raise OutputExistsError(f"{path}: is a folder, not a file")
    if not force:
        raise OutputExistsError(f"{path}: the {what} exists (use --force to overwrite it)")
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode)):
        raise OutputExistsError(f"{path}: not a regular file (a device, pipe or socket): it cannot be the {what}")
    if stat.S_ISREG(st.st_mode) and _locked(path):
        raise OutputExistsError(f"{path}: another command is writing this {what} right now (even --force does not "
                                f"take it from it); wait for it, or use another name")
    return True


def _locked(path: Path) -> bool:
    """Whether another process holds the lock of the file at ``path`` (it is writing it)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except BlockingIOError:
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def publish(temporary, path, force: bool = False, what: str = "file") -> None:
    """Move the finished ``temporary`` to ``path``: without replacing anything there, or with ``force`` replacing it.

    Both must be on one file system (put the temporary beside ``path``). OutputExistsError if ``path`` exists
    without ``force``; the temporary is then left for the caller to remove.
    """
    if force:
        os.replace(temporary, path)
        return
    try:
        os.link(temporary, path)  # fails if path exists: unlike rename, never replaces
    except FileExistsError:
        raise OutputExistsError(f"{path}: the {what} appeared while this command worked (another command writing "
                                f"it?); use --force to overwrite it") from None
    os.unlink(temporary)
