"""robustwalk: models, controllers and simulator of the compliant biped MABEL."""

import os as _os
import sys as _sys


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
