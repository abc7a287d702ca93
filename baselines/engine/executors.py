"""Where the experiment engine's tasks run: this process, a local pool, or Ray.

Each executor takes tasks one at a time (up to its ``capacity`` in flight) and
hands back their results as they finish; :func:`baselines.engine.grid.run` decides
what to submit. They know nothing of tasks but that ``fn(task)`` runs one.

Pool workers die with their driver: each one arms Linux's parent-death signal
(``prctl(PR_SET_PDEATHSIG, SIGKILL)``) and runs a watchdog thread that exits
when its parent changes (where there is no such signal), and
:func:`refuse_if_orphaned` lets a worker check, right before it renames a file
into place, that its driver still runs.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, Generic, Protocol, TypeVar

from baselines.progress import plain_torchrl_logs

T = TypeVar("T")
R = TypeVar("R")
T_contra = TypeVar("T_contra", contravariant=True)
R_co = TypeVar("R_co", covariant=True)


class DriverGone(RuntimeError):
    """A pool worker's driver died: what the worker was doing is not wanted."""


# -- workers that die with their driver ----------------------------------------

# The pool worker's driver: set once per worker process by its initializer
# (None in the driver itself and on Ray workers, which write no files).
_DRIVER_PID: int | None = None
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
WATCH_SECONDS = 0.5


def _worker_init(driver_pid: int) -> None:
    """Pool initializer: tie the worker's life to the driver's."""
    global _DRIVER_PID
    _DRIVER_PID = driver_pid
    if sys.platform.startswith("linux"):
        # The kernel kills us when the thread that started us ends - by SIGKILL
        # too, which no handler sees. The pool starts its workers from the
        # thread that submits, which lives as long as the run.
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != driver_pid:  # it died before the signal was armed
        os._exit(1)
    # Where there is no such signal (macOS), a watchdog notices within a beat.
    watch = threading.Thread(
        target=_watch_driver, args=(driver_pid,), name="segswarm-driver-watch"
    )
    watch.daemon = True
    watch.start()
    # torchrl colours its log lines whatever the stream; a worker whose output
    # goes to a log file gets plain ones (torchrl only where it is installed).
    with contextlib.suppress(ImportError):
        import torchrl  # noqa: F401 - installs the handler plain_torchrl_logs edits

        plain_torchrl_logs()


def _watch_driver(driver_pid: int) -> None:
    while True:
        time.sleep(WATCH_SECONDS)
        if os.getppid() != driver_pid:
            os._exit(1)  # nobody waits for our result: stop now, write nothing


def driver_alive() -> bool:
    """False in a pool worker whose driver has died."""
    return _DRIVER_PID is None or os.getppid() == _DRIVER_PID


def refuse_if_orphaned() -> None:
    """Raise :class:`DriverGone` in a pool worker whose driver has died."""
    if not driver_alive():
        raise DriverGone(f"driver {_DRIVER_PID} is gone: nothing of this task is kept")


# -- executors -----------------------------------------------------------------


class Executor(Protocol[T_contra, R_co]):
    """Where tasks run: a few at a time, results as they finish."""

    capacity: int

    @property
    def in_flight(self) -> int:
        """Tasks submitted whose result has not been returned."""
        ...

    def submit(self, task: T_contra) -> None:
        """Start ``task``."""
        ...

    def next_result(self, timeout: float) -> R_co | None:
        """A finished task's result, or ``None`` after ``timeout`` seconds."""
        ...

    def close(self, abort: bool) -> None:
        """Stop; ``abort``: now, dropping the tasks in flight."""
        ...


class InlineExecutor(Generic[T, R]):
    """Runs each task in this process when its result is asked for."""

    capacity = 1

    def __init__(self, fn: Callable[[T], R]) -> None:
        self.fn = fn
        self._queue: list[T] = []

    @property
    def in_flight(self) -> int:
        """Tasks submitted, not run yet."""
        return len(self._queue)

    def submit(self, task: T) -> None:
        """Queue ``task``."""
        self._queue.append(task)

    def next_result(self, timeout: float) -> R | None:
        """Run the oldest queued task (however long it takes)."""
        return self.fn(self._queue.pop(0))

    def close(self, abort: bool) -> None:
        """Nothing runs in the background."""
        self._queue.clear()


class PoolExecutor(Generic[T, R]):
    """A local process pool of spawned workers that die with this process."""

    def __init__(self, fn: Callable[[T], R], workers: int) -> None:
        self.fn = fn
        self.capacity = workers
        # spawn, not fork: torch's thread pools do not survive a fork safely.
        self._pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_worker_init,
            initargs=(os.getpid(),),
        )
        self._pending: set[Future[R]] = set()

    @property
    def in_flight(self) -> int:
        """Tasks submitted to the pool, not returned yet."""
        return len(self._pending)

    def submit(self, task: T) -> None:
        """Send ``task`` to the pool."""
        self._pending.add(self._pool.submit(self.fn, task))

    def next_result(self, timeout: float) -> R | None:
        """The first result to finish within ``timeout``."""
        finished, _ = wait(self._pending, timeout, return_when=FIRST_COMPLETED)
        if not finished:
            return None
        fut = finished.pop()
        self._pending.discard(fut)
        return fut.result()

    def close(self, abort: bool) -> None:
        """Shut the pool down; ``abort``: stop the workers now."""
        if not abort:
            self._pool.shutdown()
            return
        procs = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.terminate()  # no public API stops a running task


# Retries of a Ray task whose worker process (or node) died: Ray reruns it from
# the start, and the driver gets one result, so nothing is lost or written twice.
RAY_MAX_RETRIES = 3


def ray_runtime_env() -> dict[str, Any]:
    """The runtime env of a Ray job of ours: this driver's code, shipped.

    ``segswarm`` and ``baselines`` are uploaded from wherever this process
    imports them (Ray ``py_modules``), so every node runs the driver's code -
    the same rows, the same ``env_version`` - and needs only the dependencies.
    """
    import baselines
    import segswarm

    return {
        "py_modules": [
            str(Path(module.__file__ or "").parent) for module in (segswarm, baselines)
        ],
        # Compiled caches are this machine's (numba's are per CPU): not shipped.
        "excludes": ["__pycache__"],
    }


class RayExecutor(Generic[T, R]):
    """A Ray cluster, one CPU per task, as many in flight as it has CPUs.

    ``ship(task)`` is what is sent: a task as a worker without this disk needs
    it (the engine puts the saved learner inside); results come back to the
    driver, which writes every file.

    ``address`` is Ray's: ``"auto"`` reads ``RAY_ADDRESS``, else finds the
    cluster ``ray start`` runs on this machine (or any Ray running here, even
    another program's ``ray.init``); ``"local"`` starts a private
    one for this run (stopped at :meth:`close`); ``"HOST:PORT"`` is a head
    node. A Ray session this process already has (``ray.init`` called by the
    caller) is used as it is, and left running.

    A task whose worker dies (killed, out of memory, its node lost) is rerun by
    Ray up to ``max_retries`` times; an error raised by the task itself is not
    retried (it is deterministic: it would fail again).
    """

    def __init__(
        self,
        fn: Callable[[T], R],
        address: str,
        ship: Callable[[T], T],
        max_retries: int = RAY_MAX_RETRIES,
    ) -> None:
        try:
            import ray
        except ImportError as err:
            raise SystemExit(
                "--ray needs Ray on this machine and the cluster: "
                "pip install 'segswarm[ray]' (or 'ray>=2.9')"
            ) from err
        if max_retries < 0:
            raise ValueError(f"max_retries must be >= 0: {max_retries!r}")
        self._ray: Any = ray
        self._ship = ship
        self.max_retries = max_retries
        self._owns = not ray.is_initialized()
        if self._owns:
            options: dict[str, Any] = {"runtime_env": ray_runtime_env()}
            if address == "local":
                options["include_dashboard"] = False
            try:
                ray.init(address=address, **options)
            except ConnectionError as err:
                raise SystemExit(
                    f"--ray {address}: no Ray cluster found ({err}); start one "
                    "with 'ray start --head', set RAY_ADDRESS, or use --ray local"
                ) from None
        self._remote = ray.remote(num_cpus=1, max_retries=max_retries)(fn)
        self.capacity = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._pending: dict[Any, T] = {}

    @property
    def in_flight(self) -> int:
        """Tasks sent to the cluster, not returned yet."""
        return len(self._pending)

    def submit(self, task: T) -> None:
        """Send ``ship(task)`` to the cluster."""
        self._pending[self._remote.remote(self._ship(task))] = task

    def next_result(self, timeout: float) -> R | None:
        """The first result to finish within ``timeout``.

        Raises:
            RuntimeError: A task whose worker died more than ``max_retries``
                times (the cause chained); the run stops, its rows so far kept.
        """
        refs = list(self._pending)
        finished, _ = self._ray.wait(refs, num_returns=1, timeout=timeout)
        if not finished:
            return None
        task = self._pending.pop(finished[0])
        try:
            result: R = self._ray.get(finished[0])
        except self._ray.exceptions.RayTaskError:
            raise  # the task's own error, as raised on the worker
        except self._ray.exceptions.RayError as err:
            name = getattr(task, "ident", task)  # a Task: (policy, train, repetition)
            raise RuntimeError(
                f"a Ray task failed {self.max_retries + 1} times "
                f"(its worker or node died): {name!r}"
            ) from err
        return result

    def close(self, abort: bool) -> None:
        """Stop; ``abort``: kill the tasks still running. A private Ray stops."""
        if abort:
            for ref in self._pending:
                with contextlib.suppress(Exception):
                    self._ray.cancel(ref, force=True)
        self._pending.clear()
        if self._owns:
            self._ray.shutdown()
