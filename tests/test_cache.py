"""What the caches are keyed by (``robustwalk.cache``, ``robustwalk.jitcache``): the sources a
piece of code can reach, so an edit invalidates exactly what depends on it; and a warm cache
that a second process loads without compiling."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from robustwalk import cache

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """A small package tree standing in for ours: b imports a (relative, inside a function),
    c imports nothing, pkg/__init__ defines a name d takes from it."""
    pkg = tmp_path / "robustwalk"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("VALUE = 1\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("X = 1\n")
    (pkg / "b.py").write_text("def f():\n    from . import a\n    return a.X\n")
    (pkg / "c.py").write_text("import numpy\n")
    (pkg / "sub" / "d.py").write_text("from robustwalk import VALUE\nfrom ..b import f\n")
    monkeypatch.setattr(cache, "SOURCE_ROOT", tmp_path)
    for fn in (cache.module_file, cache.direct_imports):
        fn.cache_clear()
    yield pkg
    for fn in (cache.module_file, cache.direct_imports):
        fn.cache_clear()


def test_the_closure_follows_every_import_form(tree):
    assert cache.module_closure("robustwalk.b") == ("robustwalk.a", "robustwalk.b")
    assert cache.module_closure("robustwalk.c") == ("robustwalk.c",)
    # a name taken from a package's __init__ makes the __init__ a dependency
    assert cache.module_closure("robustwalk.sub.d") == (
        "robustwalk", "robustwalk.a", "robustwalk.b", "robustwalk.sub.d")


def test_an_edit_changes_the_hash_of_what_depends_on_it_only(tree):
    before = {m: cache.source_hash(m) for m in ("robustwalk.a", "robustwalk.b", "robustwalk.c")}
    (tree / "a.py").write_text("X = 2  # edited\n")
    os.utime(tree / "a.py", ns=(1, 1))  # a new mtime even on a coarse clock
    after = {m: cache.source_hash(m) for m in before}
    assert after["robustwalk.a"] != before["robustwalk.a"]
    assert after["robustwalk.b"] != before["robustwalk.b"]  # b imports a
    assert after["robustwalk.c"] == before["robustwalk.c"]


def test_the_real_closures_hold_what_the_kernels_and_rollouts_run():
    loop = cache.module_closure("robustwalk._fastloop")
    assert {"robustwalk.models.detailed", "robustwalk.models.design", "robustwalk.terrain",
            "robustwalk.layout", "robustwalk.models._generated"} <= set(loop)
    # the controller interface, and the package it is in (whose names load lazily), but no
    # controller: editing one recompiles no period kernel
    assert {m for m in loop if m.startswith("robustwalk.controllers")} <= {
        "robustwalk.controllers", "robustwalk.controllers.interface"}
    rollouts = cache.module_closure("poincare.rollouts")
    assert {"robustwalk.simulator", "robustwalk.models.detailed", "robustwalk.controllers.outputs",
            "robustwalk.controllers.outer", "robustwalk.gait.start"} <= set(rollouts)
    assert "robustwalk.walk" not in rollouts and "studies" not in rollouts


def test_the_rollout_key_is_keyed_by_the_simulating_code(monkeypatch):
    from poincare import rollouts

    kw = dict(model="design", rollout_lambda=0.02, u_box=0.05, delay=0.15)
    key = rollouts.cache_key(10, 0, **kw)
    assert rollouts.cache_key(10, 0, **kw) == key
    real = cache.source_hash
    monkeypatch.setattr(rollouts, "source_hash", lambda *m: real(*m)[::-1])  # "edited" code
    assert rollouts.cache_key(10, 0, **kw) != key


def test_our_kernels_use_our_locator_and_a_stretch_depends_on_its_kernel():
    from robustwalk import _fastloop as F
    from robustwalk.controllers.outputs import vc_kernel
    from robustwalk.jitcache import SourceClosureLocator, kernel_cache_dir

    assert isinstance(F.has_fallen._cache._impl.locator, SourceClosureLocator)
    _, detailed = F.stretches_for(vc_kernel)
    locator = detailed._cache._impl.locator
    assert isinstance(locator, SourceClosureLocator)
    assert locator.get_source_stamp() == cache.source_hash("robustwalk._fastloop",
                                                           "robustwalk.controllers.outputs")
    assert Path(locator.get_cache_path()).is_relative_to(kernel_cache_dir())
    assert F.stretches_for(vc_kernel)[1] is detailed  # one dispatcher per kernel


def test_a_kernel_from_outside_our_packages_is_compiled_without_a_cache():
    import numba
    import numpy as np

    from robustwalk import _fastloop as F

    @numba.njit
    def zero_torques(t, step_time, q, dq, switches, params, state):
        return np.zeros(4)

    design, detailed = F.stretches_for(zero_torques)
    assert type(design._cache).__name__ == type(detailed._cache).__name__ == "NullCache"


@pytest.mark.slow
def test_a_second_process_walks_without_compiling():
    """With this session's kernels in the cache (the suite compiles them in-process first), a
    fresh interpreter's one-step detailed walk loads every kernel: numba's compile event never
    fires for a function of ours."""
    from robustwalk.bench import warm_start_probe_source

    script = warm_start_probe_source(count_compilations=True)
    subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=600, cwd=ROOT)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=600,
                          cwd=ROOT)
    assert done.returncode == 0, done.stderr.decode()[-2000:]
    report = json.loads(done.stdout.decode().strip().splitlines()[-1])
    assert report["outcome"] == "completed" and report["compiled"] == []
