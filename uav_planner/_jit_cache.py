"""Keep numba's on-disk cache of the package's JIT-compiled kernels consistent with the sources.

numba checks a cached function against the file that defines it, not against the files of the
functions it calls: after an edit of ``geometry/kernels.py`` alone, the engine's cached kernel
(in ``planning/engine.py``, unchanged) still holds the old kernels' code and can crash the
process. So a digest of every source file with JIT-compiled code is kept beside the cache; when
it differs, the package's whole cache is dropped and numba compiles afresh (seconds, once).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

_ROOT = Path(__file__).resolve().parent
_MARKER = _ROOT / "__pycache__" / "numba-sources.sha256"


def sources_digest(root: Path = _ROOT) -> str:
    """Hex sha256 over the path and content of every ``.py`` file under ``root`` that uses numba."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        if b"@njit" in text:
            h.update(path.relative_to(root).as_posix().encode() + b"\0" + text + b"\0")
    return h.hexdigest()


def drop_stale_cache(root: Path = _ROOT) -> bool:
    """Delete the numba cache files under ``root`` when its JIT sources changed since last time.

    Returns whether anything was dropped. A read-only install is left alone (numba then keeps
    its cache elsewhere, and a reinstall changes every file's stamp anyway).
    """
    marker = root / "__pycache__" / _MARKER.name
    digest = sources_digest(root)
    try:
        if marker.read_text() == digest:
            return False
    except OSError:
        pass
    try:
        for f in [*root.rglob("*.nbi"), *root.rglob("*.nbc")]:
            f.unlink(missing_ok=True)
        marker.parent.mkdir(exist_ok=True)
        marker.write_text(digest)
    except OSError:
        return False
    return True
