"""The BLAS threads of the project's dense linear algebra: one, unless the user says.

On a busy machine a multi-threaded BLAS spins its threads against the other work; the
solver's small dense solves then take many times longer than on one thread. The
functions decorated with :func:`single_threaded` run with at most
``ACTORRL_BLAS_THREADS`` BLAS threads (an environment variable; default 1, ``"all"``
keeps the library's own setting). The BLAS libraries are found once, on first use (a
scan of the loaded libraries costs about 1.5 ms: more than a short run).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from typing import TypeVar

from threadpoolctl import ThreadpoolController

VARIABLE = "ACTORRL_BLAS_THREADS"
F = TypeVar("F", bound=Callable)


def limit() -> int | None:
    """The BLAS thread limit in force: ``None`` keeps the library's own setting."""
    value = os.environ.get(VARIABLE, "1").strip()
    if value == "all":
        return None
    if not value.isdigit() or int(value) < 1:
        raise ValueError(f"{VARIABLE}={value!r}: give a number of threads >= 1, or 'all'")
    return int(value)


@functools.cache
def controller() -> ThreadpoolController:
    """The thread pools of the BLAS libraries loaded (numpy's among them), found once."""
    return ThreadpoolController()


def single_threaded(function: F) -> F:
    """Run ``function`` with the BLAS thread limit of :func:`limit`."""

    @functools.wraps(function)
    def limited(*args, **kwargs):
        threads = limit()
        if threads is None:
            return function(*args, **kwargs)
        with controller().limit(limits=threads, user_api="blas"):
            return function(*args, **kwargs)

    return limited  # type: ignore[return-value]
