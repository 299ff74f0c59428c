"""robustwalk: models, controllers and simulator of the compliant biped MABEL."""

import os as _os
import signal as _signal
import sys as _sys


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


#: numba's own cache locators, in numba's order; ours goes before them
_NUMBA_LOCATORS = ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator",
                   "IPythonCacheLocator", "ZipCacheLocator")
_OUR_LOCATOR = "robustwalk.jitcache.SourceClosureLocator"


def _numba_locator_setting(existing: str = "") -> str:
    """NUMBA_CACHE_LOCATOR_CLASSES with our locator first (``robustwalk.jitcache``): before
    the ones already set, else before numba's defaults."""
    rest = [c.strip() for c in existing.split(",") if c.strip() and c.strip() != _OUR_LOCATOR]
    return ",".join([_OUR_LOCATOR, *(rest or _NUMBA_LOCATORS)])


# numba reads its configuration from the environment when it is first imported (and the
# processes a batch starts inherit the environment); if a program imported numba before this
# package, its configuration is set directly: numba consults it when each of our functions is
# decorated, which happens after this point.
_os.environ["NUMBA_CACHE_LOCATOR_CLASSES"] = _numba_locator_setting(
    _os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES", ""))
if "numba.core.config" in _sys.modules:
    _sys.modules["numba.core.config"].CACHE_LOCATOR_CLASSES = \
        _os.environ["NUMBA_CACHE_LOCATOR_CLASSES"]
