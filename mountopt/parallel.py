"""Where batch work runs: in this process, or on a dask.distributed cluster.

The batch studies (Monte Carlo, corners, Sobol, the search's screening, sweeps) cut their
work into tasks that do not depend on where they run: each task's inputs are made in the
parent (or seeded by the task's own index), and results come back in task order. So a run
on a cluster gives the same numbers as a run here, for the same seed.

`--scheduler local:N` starts a `LocalCluster` of N single-threaded worker processes on this
machine; any other value is the address of a running scheduler (`tcp://host:8786`), whose
workers need mountopt installed (`pip install '.[distributed]'` from its folder, the same version).
"""

from __future__ import annotations

import hashlib
import pickle
import threading
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TypeVar

from . import limits
from .errors import InputError

T = TypeVar("T")
R = TypeVar("R")

LOCAL_PREFIX = "local:"
INSTALL_HINT = (
    "pip install 'dask[distributed]' (or: pip install '.[distributed]' in mountopt's folder)"
)


Progress = Callable[[list], Iterable]


class Executor(ABC):
    """Runs a function on each item of a list, and returns the results in the list's order.
    `progress` wraps the items as they finish (a progress bar)."""

    workers: int = 1

    @abstractmethod
    def map(
        self, function: Callable[[T], R], items: Sequence[T], progress: Progress | None = None
    ) -> list[R]: ...

    def describe(self) -> str:
        return "in this process"


class InProcess(Executor):
    """The tasks one after another in this process (each may use threads of its own)."""

    def map(
        self, function: Callable[[T], R], items: Sequence[T], progress: Progress | None = None
    ) -> list[R]:
        return [function(item) for item in (progress or list)(list(items))]


class DaskExecutor(Executor):
    """The tasks on a dask.distributed cluster, through a `distributed.Client`."""

    def __init__(self, client: Any, label: str) -> None:
        self.client, self.label = client, label
        self.workers = max(1, len(client.scheduler_info().get("workers", {})))

    def map(
        self, function: Callable[[T], R], items: Sequence[T], progress: Progress | None = None
    ) -> list[R]:
        if not items:
            return []
        futures = self.client.map(function, list(items), pure=False)
        if progress is not None:  # as they finish; the results still in the items' order
            for _ in progress(_Finishing(futures)):  # type: ignore[arg-type]
                pass
        return self.client.gather(futures)

    def describe(self) -> str:
        return f"on dask ({self.label}, {self.workers} workers)"


class _Finishing:
    """The futures in the order they finish, with a length (a progress bar needs one)."""

    def __init__(self, futures: list) -> None:
        self.futures = futures

    def __len__(self) -> int:
        return len(self.futures)

    def __iter__(self) -> Iterator:
        from distributed import as_completed

        return iter(as_completed(self.futures))


def _distributed():
    try:
        import distributed
    except ImportError:
        raise InputError(
            [f"scheduler: running on a cluster needs dask.distributed: {INSTALL_HINT}"]
        ) from None
    return distributed


def local_workers(scheduler: str) -> int | None:
    """N of `local:N`, or None for the address of a running scheduler."""
    if not scheduler.startswith(LOCAL_PREFIX):
        return None
    text = scheduler.removeprefix(LOCAL_PREFIX)
    if not text.isdigit() or int(text) < 1:
        raise InputError([f"scheduler: expected local:N with N >= 1 workers, got {scheduler!r}"])
    if int(text) > limits.MAX_LOCAL_WORKERS:
        raise InputError(
            [
                f"scheduler: at most {limits.MAX_LOCAL_WORKERS} local workers (see the README, "
                f"Limits), got {int(text):,}"
            ]
        )
    return int(text)


def checked_address(scheduler: str) -> str:
    """A scheduler's address as dask reads it (`tcp://host:8786`, `host:8786`, ...), or an
    InputError that says what is wrong, before anything starts."""
    _distributed()
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, location = parse_address(scheduler)
        if scheme != "inproc":
            parse_host_port(location)
    except ValueError as error:
        raise InputError(
            [
                f"scheduler: expected local:N or a scheduler's address such as "
                f"tcp://host:8786, got {scheduler!r} ({error})"
            ]
        ) from None
    return scheduler


@contextmanager
def scheduler_address(scheduler: str | None) -> Iterator[str | None]:
    """The address of the scheduler to use: None (in this process), the one given, or that of
    a `LocalCluster` of N single-threaded worker processes started for `local:N` (and closed
    on leaving)."""
    if scheduler is None:
        yield None
        return
    workers = local_workers(scheduler)
    if workers is None:
        yield checked_address(scheduler)
        return
    distributed = _distributed()
    with distributed.LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        yield cluster.scheduler_address


CONNECT_SECONDS = 20.0


def _client(address: str, scheduler: str):
    """A client of the scheduler at `address`, or an InputError within CONNECT_SECONDS
    whatever listens there: distributed waits forever on a server that accepts and never
    answers, and reads an HTTP server's reply (the dashboard's port) as a frame of exabytes."""
    distributed = _distributed()
    outcome: dict[str, Any] = {}

    def connect() -> None:
        try:
            outcome["client"] = distributed.Client(address, timeout=f"{CONNECT_SECONDS}s")
        except OSError as error:
            outcome["error"] = f"cannot reach {scheduler}: {error}"
        except Exception as error:  # what answered speaks another protocol
            kind = type(error).__name__
            outcome["error"] = f"{scheduler}: no dask scheduler answers there ({kind} on its reply)"

    thread = threading.Thread(target=connect, daemon=True)
    thread.start()
    thread.join(CONNECT_SECONDS + 1.0)
    if "client" in outcome:
        return _with_workers(outcome["client"], scheduler)
    timed_out = (
        f"{scheduler}: no dask scheduler answered within {CONNECT_SECONDS:g} s (a scheduler "
        "listens on 8786 by default; 8787 is its dashboard)"
    )
    raise InputError([f"scheduler: {outcome.get('error', timed_out)}"])


def _with_workers(client, scheduler: str):
    """The client, once its scheduler has a worker: one without any holds every task forever."""
    try:
        client.wait_for_workers(1, timeout=CONNECT_SECONDS)
    except TimeoutError:
        client.close()
        raise InputError(
            [
                f"scheduler: {scheduler} has no worker after {CONNECT_SECONDS:g} s; start one "
                f"(dask worker {scheduler})"
            ]
        ) from None
    return client


@contextmanager
def executor(scheduler: str | None = None) -> Iterator[Executor]:
    """In this process (None), on N local worker processes (`local:N`), or on the cluster of
    the scheduler at an address. Closes what it started."""
    with scheduler_address(scheduler) as address:
        if address is None:
            yield InProcess()
            return
        client = _client(address, scheduler or address)
        try:
            yield DaskExecutor(client, scheduler or address)
        finally:
            client.close()


# --- what a worker keeps between tasks ---------------------------------------------------

_KEPT: dict[str, Any] = {}
KEEP_LIMIT = 8


def digest(value: Any) -> str:
    """A key for a picklable value: equal values give equal keys in any process."""
    return hashlib.sha256(pickle.dumps(value, protocol=4)).hexdigest()


def kept(key: str, build: Callable[[], T]) -> T:
    """`build()` once per process for `key` (the last few kept): a worker that runs many
    tasks of one study builds its system and setup once."""
    if key not in _KEPT:
        if len(_KEPT) >= KEEP_LIMIT:
            _KEPT.pop(next(iter(_KEPT)))
        _KEPT[key] = build()
    return _KEPT[key]
