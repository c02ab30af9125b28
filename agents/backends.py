"""Where the campaign's episodes run: this machine's processes (`local`) or a Ray cluster
(`ray_cluster`). A backend maps a task over items and yields `(index, result)` as each
finishes, so `campaign.run` orders the results and reports progress the same whichever
runs them. Tasks must be picklable (module functions, or partials of them).
"""

from __future__ import annotations

import logging
import socket
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from typing import Any, Protocol, TypeVar

T = TypeVar("T")
R = TypeVar("R")


class Backend(Protocol):
    def __call__(self, task: Callable[[T], R], items: Sequence[T], /
                 ) -> Iterator[tuple[int, R]]: ...


def local(workers: int = 1) -> Backend:
    """In this process (`workers` ≤ 1, in order) or in `workers` processes."""

    def each(task: Callable[[T], R], items: Sequence[T], /) -> Iterator[tuple[int, R]]:
        if workers <= 1:
            yield from enumerate(map(task, items))
            return
        pool = ProcessPoolExecutor(max_workers=workers)
        try:
            futures: dict[Future[R], int] = {pool.submit(task, item): i
                                             for i, item in enumerate(items)}
            for future in as_completed(futures):
                yield futures[future], future.result()
        finally:
            pool.shutdown(cancel_futures=True)

    return each


#: s a cluster address must take a connection in before a run starts (ours)
CONNECT_TIMEOUT = 5.0


def check_address(address: str | None) -> None:
    """Raise ValueError for an address that is not auto, HOST:PORT or ray://HOST:PORT, and
    ConnectionError when nothing takes a connection there: `ray.init` would retry for
    about two minutes first."""
    if address is None or address == "auto":
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not (sep and host and port.isdigit()):
        raise ValueError(f"{address!r}: expected auto, HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT).close()
    except OSError as err:
        raise ConnectionError(f"{address}: nothing takes a connection at {host}:{port} "
                              f"({err})") from None


def ray_cluster(address: str | None = None) -> Backend:
    """Each item a Ray task (one CPU) on the cluster this process has joined, else on
    `address` (`ray.init`'s: None starts a local cluster for the run). The nodes need hprl
    installed and the setup's files at the same paths. Raises here, not mid-run,
    ModuleNotFoundError when Ray is not installed and `check_address`'s errors."""
    import ray

    check_address(address)

    def each(task: Callable[[T], R], items: Sequence[T], /) -> Iterator[tuple[int, R]]:
        started = not ray.is_initialized()
        if started:  # quiet: the run's own output and progress bar stay readable
            ray.init(address=address, logging_level=logging.WARNING, log_to_driver=False)
        remote: Any = ray.remote(_apply)
        shared = ray.put(task)
        pending: dict[Any, int] = {remote.remote(shared, item): i
                                   for i, item in enumerate(items)}
        try:
            while pending:
                [ready], _ = ray.wait(list(pending))
                yield pending.pop(ready), ray.get(ready)
        finally:
            for ref in pending:
                ray.cancel(ref)
            if started:
                ray.shutdown()

    return each


def _apply(task: Callable[[T], R], item: T) -> R:
    """The Ray task: `ray.remote` takes a function, not a partial."""
    return task(item)
