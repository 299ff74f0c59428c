"""robustwalk: models, controllers and simulator of the compliant biped MABEL."""

import hashlib as _hashlib
import os as _os
import tempfile as _tempfile
from pathlib import Path as _Path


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
