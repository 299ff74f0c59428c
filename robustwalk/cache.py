"""Where robustwalk keeps what it computed once, and the identity of the code that computed it.

Two things are cached across processes: the compiled numba kernels (``robustwalk.jitcache``)
and the outer loop's rollouts (``poincare.rollouts``). Both must be thrown away exactly when
the code that produced them changes, and only then. The identity used for that is
:func:`source_hash`: a hash of a module's source and of the source of every module of ours it
imports, transitively, read from the files (AST), so an edit anywhere in what a function can
reach invalidates it and an edit elsewhere does not.

The import graph is read statically: an ``import`` or ``from ... import`` anywhere in a module
(at module level or inside a function) counts. A package's ``__init__`` counts only when a
name is taken from it that is not a submodule (``from robustwalk import layout`` depends on
``robustwalk/layout.py``, not on ``robustwalk/__init__.py``).

This module imports nothing of ours and no third-party package.
"""

from __future__ import annotations

import ast
import hashlib
import os
from functools import lru_cache
from pathlib import Path

#: the packages whose sources make up the code identity (siblings in one directory, as in the
#: repository and in site-packages)
PACKAGES = ("robustwalk", "poincare", "lmi")
#: the directory holding the packages
SOURCE_ROOT = Path(__file__).resolve().parents[1]
#: environment variable that moves every cache of robustwalk
CACHE_ENV = "ROBUSTWALK_CACHE_DIR"


def cache_root() -> Path:
    """The directory robustwalk caches in: $ROBUSTWALK_CACHE_DIR, else
    $XDG_CACHE_HOME/robustwalk, else ~/.cache/robustwalk (not created here)."""
    explicit = os.environ.get(CACHE_ENV)
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "robustwalk"


def is_ours(module: str) -> bool:
    """Is ``module`` (dotted name) a module of one of :data:`PACKAGES` with a source file?"""
    return module.split(".")[0] in PACKAGES and module_file(module) is not None


@lru_cache(maxsize=None)
def module_file(module: str) -> Path | None:
    """The source file of one of our modules (``a.b`` -> a/b.py or a/b/__init__.py)."""
    if module.split(".")[0] not in PACKAGES:
        return None
    base = SOURCE_ROOT.joinpath(*module.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _resolve(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    parts = module.split(".") if is_package else module.split(".")[:-1]
    parts = parts[:len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


@lru_cache(maxsize=None)
def direct_imports(module: str) -> frozenset[str]:
    """The modules of ours that ``module``'s source imports (see the module docstring)."""
    path = module_file(module)
    if path is None:
        return frozenset()
    found = set()
    is_package = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_bytes(), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            origin = _resolve(node, module, is_package)
            for alias in node.names:
                sub = f"{origin}.{alias.name}"
                found.add(sub if module_file(sub) is not None else origin)
    found.discard(module)
    return frozenset(m for m in found if module_file(m) is not None)


def module_closure(*modules: str) -> tuple[str, ...]:
    """``modules`` and every module of ours they import, transitively, sorted."""
    seen, todo = set(), [m for m in modules if module_file(m) is not None]
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            todo.extend(direct_imports(name) - seen)
    return tuple(sorted(seen))


@lru_cache(maxsize=None)
def _file_digest(path: Path, mtime_ns: int, size: int) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def source_hash(*modules: str) -> str:
    """sha256 over the sources of :func:`module_closure` of ``modules`` (names and contents):
    the identity of the code those modules can run."""
    h = hashlib.sha256()
    for name in module_closure(*modules):
        path = module_file(name)
        st = path.stat()
        h.update(name.encode())
        h.update(_file_digest(path, st.st_mtime_ns, st.st_size).encode())
    return h.hexdigest()
