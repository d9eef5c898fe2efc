"""The one switch between the numba-compiled planners and the same code as plain Python.

The planner kernels (:mod:`sttlog.angles`, :mod:`sttlog.planning.arcs`,
:mod:`sttlog.planning.fast`) are scalar functions compiled by numba (``cache=True``).
Importing numba and loading its cached code costs a few tenths of a second of start-up,
far more than one fast plan takes as plain Python (about 10 ms). So a command that plans a
single case (``sttlog plan``) calls :func:`use_python` before it imports the planners;
batches, benchmarks, the rigorous solver and the analysis keep the compiled code.
``STTLOG_NO_JIT=1`` forces plain Python everywhere (a debugging switch). Both run the same
source, with IEEE double arithmetic (no fastmath), so they give the same plans.

Loading a kernel from the cache without numba's full target
-----------------------------------------------------------
numba's cache refreshes its CPU target context before it loads a cached kernel
(``Cache.load_overload``): that imports and installs every lowering and typing registry
numba has (numpy's linear algebra, random generators, typed containers, ...; and
``numba.np.arraymath`` imports ``scipy.linalg`` at import to look for BLAS). It is needed
to *compile*, not to *load* machine code that is already compiled: that needs numba's
runtime (NRT, for the arrays the kernels allocate) and the C helpers, which the target
context installs when it is created. On a quiet machine the refresh is about 0.3 s of the
0.55 s a new process spends before its first compiled plan.

So every kernel made by :func:`njit` with ``cache=True`` gets a cache whose
``load_overload`` initialises only the runtime and then loads (:class:`_KernelCache`,
made on first use). A cache miss is unchanged: numba's compiler refreshes the target
context itself before it compiles, and saves to the same cache. Other numba functions of
the process (none in sttlog) keep numba's own cache. If numba's cache classes change shape
(another numba version), the kernels keep numba's cache (:func:`_light_cache` checks).

A cached kernel is stale when a kernel it calls, in another module, has changed: numba
keys a kernel's cache entry on its own bytecode and file only, and keeps serving the
callee's old machine code inlined into the caller (a one-hour log's covariances differed
in their last digits from a fresh compile, after ``hac._box_smooth`` was rewritten). So
every kernel's cache key also holds :func:`kernel_sources_digest`, a hash of the source
of every sttlog module that defines kernels: editing one compiles every kernel again,
once. An installed sttlog, whose files do not change, loads its cache as before.

``import numba`` imports scipy only to check its version (numba/__init__.py); numba needs
scipy for linear algebra, which no kernel uses, and loads it then by itself (when a
compile refreshes the target). :func:`_import_numba` imports numba with scipy hidden, so
a command that only plans (``sttlog plan-mission``) loads no scipy; a later
``import scipy`` in the same process is unaffected.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import sys
from collections.abc import Iterator
from functools import cache
from pathlib import Path
from typing import Any

_python = bool(os.environ.get("STTLOG_NO_JIT"))
_kernel_cache_cls: Any = None
#: Every kernel made by :func:`njit` with ``cache=True`` so far (see :func:`load_cached`).
_cached_kernels: list[Any] = []


def use_python() -> None:
    """Run the planner kernels as plain Python (call before importing the planners)."""
    global _python
    _python = True


def compiled() -> bool:
    """Whether the planner kernels are compiled by numba."""
    return not _python


def available_workers() -> int:
    """Cores this process may run on (``os.sched_getaffinity``; ``os.cpu_count`` where
    there is no affinity), at least 1, and at most ``NUMBA_NUM_THREADS`` where that is set
    (a fleet worker sets it to 1: one task per core, pipelines/fleet.py): the size of the
    thread pools that run the kernels compiled with ``nogil=True`` side by side."""
    try:
        cores = max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        cores = max(1, os.cpu_count() or 1)
    limit = os.environ.get("NUMBA_NUM_THREADS", "").strip()
    if limit.isdigit() and int(limit) >= 1:
        cores = min(cores, int(limit))
    return cores


@contextlib.contextmanager
def module_hidden(name: str) -> Iterator[None]:
    """``import name`` fails inside the block (unless it is imported already), so that an
    optional import of a library (numba's of scipy, pandas' of pyarrow) is skipped; after
    the block the module imports as usual."""
    hide = name not in sys.modules
    if hide:
        sys.modules[name] = None  # type: ignore[assignment]  # "import name" fails
    try:
        yield
    finally:
        if hide and name in sys.modules and sys.modules[name] is None:
            del sys.modules[name]


def _import_numba() -> None:
    """Import numba without its import of scipy (module docstring)."""
    if "numba" in sys.modules:
        return
    with module_hidden("scipy"):
        import numba  # noqa: F401


def sources_digest(root: Path) -> str:
    """sha256 of the text of every module under ``root`` that defines a kernel (its source
    holds ``njit(``), with their paths relative to ``root``."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        if b"njit(" in text:
            h.update(path.relative_to(root).as_posix().encode() + b"\0" + text + b"\0")
    return h.hexdigest()


@cache
def kernel_sources_digest() -> str:
    """:func:`sources_digest` of the sttlog package, once per process (module docstring:
    a stale cached caller of a changed kernel)."""
    return sources_digest(Path(__file__).resolve().parent)


def _kernel_cache() -> Any:
    """The cache class of the kernels: numba's FunctionCache, loading without the full
    target refresh (module docstring); None where numba's classes differ."""
    global _kernel_cache_cls
    if _kernel_cache_cls is None:
        from numba.core.caching import FunctionCache
        from numba.core.runtime import rtsys

        if not all(hasattr(FunctionCache, a) for a in ("load_overload", "_load_overload",
                                                       "_guard_against_spurious_io_errors")):
            _kernel_cache_cls = False
            return None

        class _KernelCache(FunctionCache):
            """numba's cache of one kernel; a load initialises only numba's runtime."""

            def load_overload(self, sig: Any, target_context: Any) -> Any:
                rtsys.initialize(target_context)
                # a kernel whose code calls numba's numpy overloads rebuilds their module,
                # numba.np.arraymath, which imports scipy.linalg to look for BLAS (module
                # docstring): scipy hidden, it finds none, which only np.cov/np.corrcoef
                # inside a kernel would use (no kernel does: a structure test checks that
                # no kernel calls BLAS); a later compile of np.dot would import it itself
                with module_hidden("scipy"), self._guard_against_spurious_io_errors():
                    return self._load_overload(sig, target_context)

            def _index_key(self, sig: Any, codegen: Any) -> Any:
                # numba's key (signature, CPU, the kernel's own bytecode), and the source
                # of every kernel it may call (module docstring)
                return (*super()._index_key(sig, codegen), kernel_sources_digest())

        _kernel_cache_cls = _KernelCache
    return _kernel_cache_cls or None


def _light_cache(dispatcher: Any) -> Any:
    """Give a numba dispatcher with ``cache=True`` the :func:`_kernel_cache` class."""
    cls = _kernel_cache()
    cache = getattr(dispatcher, "_cache", None)
    if cls is not None and cache is not None and type(cache) is cls.__mro__[1]:
        cache.__class__ = cls
    return dispatcher


def njit(**options: Any) -> Any:
    """``numba.njit(**options)``, or the identity when the kernels run as plain Python.

    With ``cache=True`` the kernel loads from the cache without numba's full target
    refresh (module docstring). Typed ``Any`` as numba's own decorator is: a compiled
    function's call signature is numba's dispatch, not the Python one.
    """
    if _python:
        return lambda f: f
    _import_numba()
    from numba import njit as numba_njit

    decorate = numba_njit(**options)
    if not options.get("cache"):
        return decorate

    def cached(f: Any) -> Any:
        dispatcher = _light_cache(decorate(f))
        _cached_kernels.append(dispatcher)
        return dispatcher

    return cached


def load_cached(modules: tuple[str, ...] = ()) -> int:
    """Load now every compiled version in numba's cache of every kernel made by
    :func:`njit` with ``cache=True`` in the modules imported so far, without calling them;
    with ``modules`` (names or package prefixes, e.g. ``("sttlog.planning",)``) only those
    modules' kernels.

    A kernel's first call loads its machine code from the cache (or compiles it); this does
    those loads up front, e.g. when a fleet worker starts (pipelines/fleet_warm.py), so
    that its first log does not pay them. Only versions whose cache entry matches the
    kernel's current code and this machine are loaded (a stale entry would be compiled
    anew, which is the first call's business). Any failure of a kernel is skipped: the
    kernel then loads, or compiles, at its first call as it would have.

    Returns
    -------
    int
        Compiled versions loaded (0 when the kernels run as plain Python).
    """
    if _python:
        return 0
    loaded = 0
    for dispatcher in tuple(_cached_kernels):
        module = getattr(dispatcher.py_func, "__module__", "") or ""
        if modules and not any(module == m or module.startswith(m + ".") for m in modules):
            continue
        try:
            cache = dispatcher._cache
            index = cache._cache_file._load_index()
            codegen = dispatcher.targetctx.codegen()
            for key in index:
                sig = key[0]
                if tuple(sig) in dispatcher.overloads or key != cache._index_key(sig,
                                                                                codegen):
                    continue
                dispatcher.compile(sig)
                loaded += 1
        except Exception:  # an optimisation only: the first call loads it instead
            continue
    return loaded


def light_loaded(dispatcher: Any) -> bool:
    """Whether a kernel made by :func:`njit` loads from the cache the light way."""
    return type(getattr(dispatcher, "_cache", None)).__name__ == "_KernelCache"
