"""numba's on-disk cache for our kernels, keyed by the code each kernel can reach.

numba's ``cache=True`` checks only the source file that defines a function: a compiled caller
keeps its copy of a callee from another file after that file changes. Its cache locator is
pluggable (``NUMBA_CACHE_LOCATOR_CLASSES``, numba >= 0.62), so ours puts every kernel of ours
under ``robustwalk.cache.cache_root()/numba`` with a source stamp that is
``robustwalk.cache.source_hash`` of the kernel's module (its file and every module of ours it
imports, transitively), plus any modules named in the function's ``__robustwalk_depends__``
(the controller kernel bound into a compiled sample loop, ``_fastloop.stretches_for``). So
kernels are compiled once per installation, loaded by every later process and worker, and an
edit recompiles exactly the kernels whose code it can reach. Functions not ours are left to
numba's own locators. Commands call :func:`announce_compilation` so that a first run says why
it is silent for a minute.

``robustwalk/__init__`` names :class:`SourceClosureLocator` in NUMBA_CACHE_LOCATOR_CLASSES
(ahead of numba's own locators) without importing numba; numba imports this module when it
first sets up a cache.
"""

from __future__ import annotations

from numba.core import caching, event

from robustwalk.cache import PACKAGES, cache_root, is_ours, source_hash

#: the attribute of a function to be compiled that names further modules its code reaches
DEPENDS_ATTRIBUTE = "__robustwalk_depends__"


def kernel_cache_dir():
    """Where the compiled kernels are cached."""
    return cache_root() / "numba"


class SourceClosureLocator(caching._CacheLocator):
    """A numba cache locator for functions defined in our packages: the cache directory is
    :func:`kernel_cache_dir` (one subdirectory per source directory, as numba's own), the
    source stamp the hash of every source file the function can reach."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        modules = (py_func.__module__, *getattr(py_func, DEPENDS_ATTRIBUTE, ()))
        self._stamp = source_hash(*modules)
        self._cache_path = str(kernel_cache_dir() / self.get_suitable_cache_subpath(py_file))

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return self._stamp

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        modules = (getattr(py_func, "__module__", None) or "",
                   *getattr(py_func, DEPENDS_ATTRIBUTE, ()))
        if not all(is_ours(m) for m in modules):
            return None
        self = cls(py_func, py_file)
        try:
            self.ensure_cache_path()
        except OSError:  # not writable: numba's next locator, or no cache
            return None
        return self


#: what a command prints on stderr before numba first compiles the package's kernels
COMPILE_NOTICE = ("compiling the numba kernels once for this installation, about {seconds} s "
                  "(later runs and workers load them from {cache})")
#: roughly what compiling every kernel takes on one core of a 2-core x86 machine (s)
COMPILE_SECONDS = 80
_notice = {"installed": False}


def _first_compilation(dispatcher) -> bool:
    """Is numba about to compile one of our functions that its cache does not hold for the
    present code?"""
    func = getattr(dispatcher, "py_func", None)
    if func is None or str(getattr(func, "__module__", "")).split(".")[0] not in PACKAGES:
        return False
    try:  # numba's cache index of the function, empty when absent or stale
        return not dispatcher._cache._cache_file._load_index()
    except AttributeError:  # no cache, or a numba that hides it: say it anyway
        return True


def _notice_listener():
    """The numba event listener behind :func:`announce_compilation`."""

    class CompileNotice(event.Listener):
        """Writes :data:`COMPILE_NOTICE` once, on the first compilation of one of our
        functions that numba's cache does not hold, to ``stream`` (stderr as it is then)."""

        def __init__(self, stream=None):
            self.stream = stream
            self.shown = False

        def on_start(self, ev):
            if not self.shown and _first_compilation((ev.data or {}).get("dispatcher")):
                self.shown = True
                import sys

                from tqdm import tqdm  # writes above any progress bar that is showing

                tqdm.write(COMPILE_NOTICE.format(seconds=COMPILE_SECONDS,
                                                 cache=kernel_cache_dir()),
                           file=self.stream if self.stream is not None else sys.stderr)

        def on_end(self, ev):
            pass

    return CompileNotice


def announce_compilation() -> None:
    """Have :data:`COMPILE_NOTICE` printed on stderr once, when numba starts to compile a
    function of ours that its cache does not hold yet (numba's ``numba:compile`` event fires on
    every compilation; cache loads do not fire it), so that a first run does not sit silent for
    its minute. For commands: the library itself prints nothing."""
    if _notice["installed"]:
        return

    event.register("numba:compile", _notice_listener()())
    _notice["installed"] = True
