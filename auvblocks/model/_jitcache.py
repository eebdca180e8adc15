"""Keep numba's on-disk cache of the package's kernels consistent with their sources.

numba caches each compiled function keyed on its own source file only. A compiled
function that calls kernels from other files (the compiled loop's evaluator calls
every block's kernels, which call the physics kernels) keeps running the old
callees after those files change, e.g. after an upgrade. So the cache is treated
as one unit: a fingerprint of every source file of the package is kept beside
it, and when it no longer matches, the package's cached machine code is removed
before anything loads it (it is then compiled afresh, once).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]
_MARKER = "auvblocks-kernel-sources.sha256"


def sources_fingerprint(package: Path = PACKAGE) -> str:
    """SHA-256 over the package's sources that numba compiles (paths and contents).

    A file counts when it imports numba or uses the package's ``jit`` decorator.

    Parameters
    ----------
    package : Path
        The package folder.

    Returns
    -------
    str
    """
    h = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" not in text and b"jit" not in text:
            continue
        h.update(str(path.relative_to(package)).encode())
        h.update(text)
    return h.hexdigest()


def purge_stale_cache(package: Path = PACKAGE) -> bool:
    """Remove the package's numba cache files if the sources changed since they were made.

    Parameters
    ----------
    package : Path
        The package folder.

    Returns
    -------
    bool
        True if cache files were removed.
    """
    marker = package / "__pycache__" / _MARKER
    fingerprint = sources_fingerprint(package)
    try:
        if marker.read_text() == fingerprint:
            return False
    except OSError:
        pass
    removed = False
    for pattern in ("*.nbi", "*.nbc"):
        for path in package.rglob(f"__pycache__/{pattern}"):
            try:
                path.unlink()
                removed = True
            except OSError:
                pass
    try:
        marker.parent.mkdir(exist_ok=True)
        marker.write_text(fingerprint)
    except OSError:  # a read-only installation: numba then caches elsewhere or not at all
        pass
    return removed
