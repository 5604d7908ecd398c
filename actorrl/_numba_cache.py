"""Point numba's on-disk cache at a folder keyed by a hash of this package's source.

numba invalidates a cached function only when its own file changes, not when a compiled
function it calls (in another module) does. Keying the folder by the whole package's
source makes any edit or upgrade start from a clean cache. A user-set
``NUMBA_CACHE_DIR`` is respected.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba


def configure() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    package = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(path.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    numba.config.CACHE_DIR = str(base / "actorrl" / f"numba-{digest.hexdigest()[:16]}")
