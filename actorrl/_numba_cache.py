"""Point numba's on-disk cache at a folder keyed by a hash of this package's source.

numba invalidates a cached function only when its own file changes, not when a compiled
function it calls (in another module) does. Keying the folder by the whole package's
source makes any edit or upgrade start from a clean cache. A user-set
``NUMBA_CACHE_DIR`` is respected.

numba itself is not imported here (``import actorrl`` stays cheap): the folder goes into
``NUMBA_CACHE_DIR`` for the numba imported later (and for worker processes, which
inherit it), or straight into ``numba.config`` if numba is already loaded.
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
from pathlib import Path

VARIABLE = "NUMBA_CACHE_DIR"
PACKAGE = Path(__file__).resolve().parent


@functools.cache
def digest() -> str:
    """The first 16 hex digits of the SHA-256 of every source file of the package."""
    sha = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*.py")):
        sha.update(path.relative_to(PACKAGE).as_posix().encode())
        sha.update(path.read_bytes())
    return sha.hexdigest()[:16]


def default_directory() -> Path:
    """``$XDG_CACHE_HOME/actorrl/numba-<digest>`` (default ``~/.cache/actorrl/...``)."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "actorrl" / f"numba-{digest()}"


def directory() -> Path:
    """The cache folder numba uses for this package."""
    numba = sys.modules.get("numba")
    if numba is not None and numba.config.CACHE_DIR:
        return Path(numba.config.CACHE_DIR)
    return Path(os.environ.get(VARIABLE) or default_directory())


def configure() -> None:
    """Make numba cache this package's kernels in :func:`default_directory` unless
    ``NUMBA_CACHE_DIR`` is set."""
    if os.environ.get(VARIABLE):
        return
    folder = str(default_directory())
    numba = sys.modules.get("numba")
    if numba is not None:
        numba.config.CACHE_DIR = folder
    else:
        os.environ[VARIABLE] = folder
