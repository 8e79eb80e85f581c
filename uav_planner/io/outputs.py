"""Output files refused before any work: unwritable, a folder, or one of the command's inputs."""

from __future__ import annotations

import os
from pathlib import Path


def _same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file: the same inode if both exist, else the same path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


def check_outputs(inputs: dict[str, str | None], outputs: dict[str, str | None]) -> None:
    """Refuse, before any work, output files that cannot be written or would destroy an input.

    Parameters
    ----------
    inputs
        What the command reads, by the name a user knows it by (``"the mission"``, ``"--weights"``).
    outputs
        The files it writes, by option (``"--out"``); ``None`` where not given.

    Raises
    ------
    OutputError
        An output is a folder, cannot be created (a parent is a file, a name over 255 bytes, no
        permission), or is an input or another output of the same command (symbolic and hard
        links included).
    """
    from ..errors import OutputError
    from .atomic import unwritable

    seen: list[tuple[str, Path]] = [(name, Path(v)) for name, v in inputs.items() if v]
    n_inputs = len(seen)
    for flag, value in outputs.items():
        if not value:
            continue
        path = Path(value)
        if (why := unwritable(path)) is not None:
            raise OutputError(path, f"{flag} cannot be written: {why}")
        for k, (name, other) in enumerate(seen):
            if _same_file(path, other):
                what = "input" if k < n_inputs else "output"
                raise OutputError(
                    path, f"{flag} would overwrite {name} (the {what}); name another file"
                )
        seen.append((flag, path))


def check_folder(flag: str, folder: str | None, first_file: str) -> None:
    """Refuse an output folder that is a file or cannot be written (``first_file`` goes in it)."""
    from ..errors import OutputError

    if folder and Path(folder).exists() and not Path(folder).is_dir():
        raise OutputError(folder, f"{flag} cannot be written: it is a file, not a folder")
    if folder:
        check_outputs({}, {flag: str(Path(folder) / first_file)})
