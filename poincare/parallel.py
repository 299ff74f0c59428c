"""Where joblib runs the rollouts: loky on this machine's cores (the default), a dask cluster,
or ray (SPEC, Conventions: parallel work goes through joblib so that one ``parallel_config``
scales it past one machine).

:func:`backend` is a context manager: inside it every ``joblib.Parallel`` without an explicit
backend, :func:`poincare.rollouts.collect`'s included, runs on the named backend; it yields the
``n_jobs`` to pass to them. The data do not depend on the backend or the worker count:
``collect`` seeds rollout i by ``SeedSequence(seed).spawn(n)[i]`` and keeps the results in
rollout order (tested with loky at 1 and 2 jobs and a dask LocalCluster).

* ``loky``: nothing to set up; ``n_jobs`` is passed through (-1: every core).
* ``dask``: ``distributed.Client(scheduler)`` when an address is given (the cluster's workers
  must be able to import this package), else a ``LocalCluster`` on this machine with
  ``n_jobs`` single-threaded worker processes (-1: one per core) and no dashboard; closed on
  exit. Yields -1: joblib then uses every worker thread of the cluster.
* ``ray``: ``ray.util.joblib.register_ray()``; ray starts or joins its cluster as
  ``ray.init`` does by default (``RAY_ADDRESS``). Yields ``n_jobs``.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

#: the backends :func:`backend` knows
BACKENDS = ("loky", "dask", "ray")
#: seconds to wait for a dask scheduler given by address before calling it unreachable
CONNECT_TIMEOUT = 10.0


class BackendError(ValueError):
    """The backend cannot be used (unknown, not installed, scheduler unreachable); the
    message is one line fit for the command line."""


def add_backend_arguments(parser, work: str) -> None:
    """``--backend`` and ``--scheduler`` on a command's ``argparse`` parser, the same on every
    command that scales out (``work`` names what runs there, for the help)."""
    parser.add_argument("--backend", choices=BACKENDS, default="loky",
                        help=f"joblib backend of {work}")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="dask only: the scheduler to connect to (default: a LocalCluster "
                             "on this machine)")


def _workers(n_jobs: int) -> int:
    cores = os.cpu_count() or 1
    return cores if n_jobs is None or n_jobs < 0 else max(1, int(n_jobs))


def check_backend(name: str, scheduler: str | None = None) -> None:
    """Raise :class:`BackendError` if ``name`` is unknown, its package is missing, or a
    scheduler is given for a backend other than dask (cheap: imports, no cluster)."""
    if name not in BACKENDS:
        raise BackendError(f"unknown backend {name!r}; choose one of {', '.join(BACKENDS)}")
    if scheduler is not None and name != "dask":
        raise BackendError(f"a scheduler address is for the dask backend only, not {name}")
    if name == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise BackendError("the dask backend needs dask.distributed: "
                               "pip install 'dask[distributed]'") from None
    elif name == "ray":
        try:
            import ray.util.joblib  # noqa: F401
        except ImportError:
            raise BackendError("the ray backend needs ray, which is not installed: "
                               "pip install ray") from None


@contextlib.contextmanager
def backend(name: str = "loky", scheduler: str | None = None,
            n_jobs: int = -1) -> Iterator[int]:
    """Run the joblib work inside the ``with`` block on backend ``name``; yields the n_jobs
    to pass to joblib (see the module docstring). Raises :class:`BackendError` before any
    work when the backend cannot be used."""
    check_backend(name, scheduler)
    if name == "loky":
        yield n_jobs
        return
    from joblib import parallel_config

    if name == "ray":
        from ray.util.joblib import register_ray

        register_ray()
        with parallel_config(backend="ray"):
            yield n_jobs
        return

    from distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        if scheduler is not None:
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as exc:
                raise BackendError(f"cannot reach the dask scheduler at {scheduler}: "
                                   f"{' '.join(str(exc).split()) or type(exc).__name__}") from None
        else:
            cluster = stack.enter_context(LocalCluster(
                n_workers=_workers(n_jobs), threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address=None))
            client = Client(cluster)
        stack.enter_context(client)
        stack.enter_context(parallel_config(backend="dask"))
        yield -1
