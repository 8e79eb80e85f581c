"""Atomic file writes: nothing is left half-written if the program stops midway.

Every file the package writes goes through here. The data goes to a temporary file in the
target's folder, named ``.NAME.tmp-XXXXXXXX`` so that the leftover of a killed write is obvious;
it is flushed to disk (``fsync``), given the mode a user expects (the umask's default for a new
file, the old file's mode when overwriting) and renamed over the target, and the folder is
flushed so the rename survives a power cut. On any exception the temporary file is removed. A
target that is a symbolic link is written through: the file it points to is replaced.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

TEMP_MARK = ".tmp-"
"""What a temporary file's name carries after the target's name: ``.NAME.tmp-XXXXXXXX``."""

_NAME_MAX = 255
"""Longest file name (bytes) on the file systems we write to."""


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically.

    Parameters
    ----------
    path
        The file to create or replace; missing parent folders are created.
    text
        Its content.

    Raises
    ------
    OSError
        The file cannot be written; the target is unchanged and no temporary file is left.
    """
    write_bytes(path, text.encode("utf-8"))


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically.

    Parameters
    ----------
    path
        The file to create or replace; missing parent folders are created.
    data
        Its content.

    Raises
    ------
    OSError
        The file cannot be written; the target is unchanged and no temporary file is left.
    """
    with replacing(path) as tmp, open(tmp, "wb") as f:
        f.write(data)


@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """Give a temporary path to write; on a clean exit it replaces ``path`` atomically.

    For writers that need a file name rather than bytes (a rerun recording, a library's
    ``save(filename)``). The writer must have closed the file when the block ends.

    Parameters
    ----------
    path
        The file to create or replace; missing parent folders are created.

    Yields
    ------
    Path
        An empty temporary file beside the target.

    Raises
    ------
    OSError
        The file cannot be written; the target is unchanged and no temporary file is left.
    """
    tmp = temporary(path)
    try:
        yield tmp
        commit(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def temporary(path: str | Path) -> Path:
    """Create an empty temporary file ``.NAME.tmp-XXXXXXXX`` in the folder of ``path``'s target.

    Pair it with :func:`commit` (or :func:`discard`), or use :func:`replacing`.

    Parameters
    ----------
    path
        The file that will be written; missing parent folders are created.

    Returns
    -------
    Path
        The temporary file (mode 0600 until committed).

    Raises
    ------
    OSError
        The folder cannot be created or written.
    """
    target = _target(Path(path))
    target.parent.mkdir(parents=True, exist_ok=True)
    # Room for the dot, the mark and mkstemp's 8 random characters within a 255-byte name.
    room = _NAME_MAX - 1 - len(TEMP_MARK) - 8
    stem = os.fsencode(target.name)[:room].decode("utf-8", "ignore")
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{stem}{TEMP_MARK}")
    os.close(fd)
    return Path(tmp)


def commit(tmp: Path, path: str | Path) -> None:
    """Flush ``tmp`` to disk, give it the expected mode and rename it over ``path``'s target.

    Parameters
    ----------
    tmp
        A closed temporary file from :func:`temporary`.
    path
        The file it replaces.

    Raises
    ------
    OSError
        The data cannot be flushed or renamed; ``tmp`` is left for the caller to remove.
    """
    target = _target(Path(path))
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.chmod(tmp, _mode_for(target))
    os.replace(tmp, target)
    _fsync_folder(target.parent)


def unwritable(path: str | Path) -> str | None:
    """Why ``path`` cannot be written by :func:`write_bytes`, checked before any work is done.

    Parameters
    ----------
    path
        A file to be written.

    Returns
    -------
    str or None
        The reason (``"is a folder"``, ``"... is not a folder"``, ``"the name is 300 bytes long
        (the most is 255)"``, ``"no permission to write in ..."``), or ``None`` if it can be.
    """
    for part in Path(path).parts:  # first: a long name makes every system call fail
        if len(os.fsencode(part)) > _NAME_MAX:
            return f"the name {part[:20]}… is {len(os.fsencode(part))} bytes long (the most is 255)"
    target = _target(Path(path))
    if target.is_dir():
        return "is a folder"
    if target.exists() and not os.access(target, os.W_OK):
        return "no permission to overwrite it"
    folder = target.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        return f"{folder} is not a folder"
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"no permission to write in {folder}"
    return None


def discard(tmp: Path) -> None:
    """Remove a temporary file that will not be committed (no error if it is gone)."""
    tmp.unlink(missing_ok=True)


def _target(path: Path) -> Path:
    """The file a write to ``path`` replaces: the end of its symbolic links, else itself."""
    return Path(os.path.realpath(path)) if path.is_symlink() else path


def _mode_for(target: Path) -> int:
    """The existing file's permission bits, else those of a new file under the umask."""
    try:
        return stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        return 0o666 & ~_umask()


def _umask() -> int:
    """The process's umask, read without changing it where the system allows."""
    with contextlib.suppress(OSError, ValueError, StopIteration):
        with open("/proc/self/status", encoding="ascii") as f:
            line = next(v for v in f if v.startswith("Umask:"))
        return int(line.split()[1], 8)
    mask = os.umask(0o022)  # no read-only query elsewhere: set and restore at once
    os.umask(mask)
    return mask


def _fsync_folder(folder: Path) -> None:
    """Flush a folder's entries so that a rename in it is on disk (where folders can be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        with contextlib.suppress(OSError):
            os.fsync(fd)
    finally:
        os.close(fd)
