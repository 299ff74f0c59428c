"""robustwalk: models, controllers and simulator of the compliant biped MABEL."""

import hashlib as _hashlib
import os as _os
import signal as _signal
import sys as _sys
import tempfile as _tempfile
from pathlib import Path as _Path


def _interrupted_while_starting(signum, frame):
    """Ctrl-C while a command is still importing, before its ``run_cli`` takes SIGINT over:
    one line and exit 130 as at any other time (nothing has been written yet)."""
    argv = getattr(_sys, "orig_argv", [])
    module = next((a for m, a in zip(argv, argv[1:]) if m == "-m"), "robustwalk")
    _sys.stderr.write(f"python -m {module}: interrupted\n")
    _os._exit(130)


# Only while ``python -m robustwalk...`` locates its module (Python sets argv[0] to "-m" then):
# a program or notebook that imports the package keeps Python's own Ctrl-C.
if _sys.argv[:1] == ["-m"] and _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
    _signal.signal(_signal.SIGINT, _interrupted_while_starting)


def _numba_cache_dir() -> str:
    """numba's ``cache=True`` re-checks only the file that defines a function, so a compiled
    caller keeps its copy of code from other files after those change. Keying the cache
    directory by a hash of every source file of the package means edited code is never run
    from a stale cache (one recompilation after each edit)."""
    root = _Path(__file__).resolve().parent
    h = _hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return _os.path.join(_tempfile.gettempdir(), f"robustwalk-numba-{h.hexdigest()[:16]}")


# numba reads NUMBA_CACHE_DIR when it is first imported; if a program imported numba before
# this package, set its configuration directly (it is consulted when each function of ours is
# decorated, which happens after this point).
_os.environ.setdefault("NUMBA_CACHE_DIR", _numba_cache_dir())
if "numba" in __import__("sys").modules:
    import numba as _numba

    if not _numba.config.CACHE_DIR:
        _numba.config.CACHE_DIR = _os.environ["NUMBA_CACHE_DIR"]


#: what a command prints on stderr before numba first compiles the package's kernels
COMPILE_NOTICE = ("compiling the numba kernels once, about 40 s (later runs load them from "
                  "{cache})")
_notice = {"installed": False}


def _first_compilation(dispatcher) -> bool:
    """Is numba about to compile one of our functions that has never been cached? (Kernels
    that take another compiled function as an argument are compiled again in every process,
    a few seconds, and are not what the notice is about.)"""
    func = getattr(dispatcher, "py_func", None)
    if func is None or not str(getattr(func, "__module__", "")).startswith(__name__):
        return False
    try:  # numba's cache index of the function; if this numba hides it, say it anyway
        index = dispatcher._cache._cache_file._index_path
    except AttributeError:
        return True
    return not _os.path.exists(index)


def _notice_listener():
    """The numba event listener behind :func:`announce_compilation` (a class made on first
    use, so that importing the package does not import numba)."""
    from numba.core import event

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

                tqdm.write(COMPILE_NOTICE.format(cache=_os.environ.get("NUMBA_CACHE_DIR", "")),
                           file=self.stream if self.stream is not None else sys.stderr)

        def on_end(self, ev):
            pass

    return CompileNotice


def announce_compilation() -> None:
    """Have :data:`COMPILE_NOTICE` printed on stderr once, when numba starts to compile a
    function of ours that its cache does not hold yet (numba's ``numba:compile`` event fires on
    every compilation; cache loads do not fire it), so that a first run does not sit silent for
    its 40 s. For commands: the library itself prints nothing."""
    if _notice["installed"]:
        return
    from numba.core import event

    event.register("numba:compile", _notice_listener()())
    _notice["installed"] = True
