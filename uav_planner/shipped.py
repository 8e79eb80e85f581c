"""Shipped data: the bundled missions, the benchmark maps and the heatmap weights.

The repository's top-level ``missions/`` and ``models/`` folders install as the data packages
``uav_planner._missions`` and ``uav_planner._models`` (pyproject.toml's ``package-dir``), so a
wheel carries them. They are found with :mod:`importlib.resources`, as pyroboplan finds its
models; in a source checkout (an editable install, or the tree on ``sys.path``) the folders beside
the package are used, so that the checkout's data wins over that of another install.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Literal

Folder = Literal["missions", "models"]
"""A shipped folder of the repository."""

_PACKAGES: dict[str, str] = {"missions": "uav_planner._missions", "models": "uav_planner._models"}
"""The data package each shipped folder installs as."""


def shipped_path(folder: Folder, *parts: str) -> Path:
    """Path of a shipped file or folder (it may be missing).

    Parameters
    ----------
    folder
        The repository folder: ``"missions"`` (the demo ``.plan`` files and ``bench/*.json``) or
        ``"models"`` (weights and the model card).
    *parts
        Path components below it, e.g. ``("bench",)`` or ``("default.plan",)``.

    Returns
    -------
    Path
        In a source checkout, ``<repository>/<folder>/<parts>``; otherwise the file inside the
        installed data package.

    Raises
    ------
    ValueError
        ``folder`` is not a shipped folder.
    """
    if folder not in _PACKAGES:
        raise ValueError(f"unknown shipped folder {folder!r} (known: {', '.join(_PACKAGES)})")
    root = Path(__file__).resolve().parents[1]
    if (root / "pyproject.toml").is_file() and (root / folder).is_dir():
        return root.joinpath(folder, *parts)
    try:
        # One component at a time: Python 3.11's namespace-package paths join one name per call.
        found = resources.files(_PACKAGES[folder])
        for part in parts:
            found = found.joinpath(part)
    except ModuleNotFoundError:
        return root.joinpath(folder, *parts)
    return Path(str(found))
