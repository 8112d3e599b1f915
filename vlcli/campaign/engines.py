"""Where the trials run: a local process pool (the default), a Dask LocalCluster
(``local:N``) or a running Dask cluster (``tcp://HOST:8786``). Each gives results as tasks
finish; the scheduling is theirs, none of it is vl's. A Dask task is retried when a worker is
lost (Dask reschedules it) or it raises; the store keeps one row per trial whatever arrives
twice."""

from __future__ import annotations

import logging
import os
import re
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed

from vlcli.errors import InputError, VlError

RETRIES = 2  # a task raising on the engine (not in a flight: run_trial catches those)


def parse_scheduler(text: str | None, workers: int | None) -> Callable[[], "Engine"]:
    """The engine to start (checked now, started when called): ``None`` (a process pool of
    ``workers``, default every core), ``local:N`` or ``tcp://HOST:PORT``."""
    if workers is not None and not 1 <= workers <= 4096:
        raise InputError(f"{workers} is out of range [1, 4096]", field="--workers")
    if text is None:
        return lambda: LocalPool(workers or cores())
    if workers is not None:
        raise InputError("--workers sizes the local pool; with --scheduler local:N give N "
                         "there (a cluster has the workers it has)", field="--workers")
    m = re.fullmatch(r"local:(\d+)", text.strip())
    if m:
        n = int(m.group(1))
        if not 1 <= n <= 4096:
            raise InputError(f"{text!r}: N is out of range [1, 4096]", field="--scheduler")
        return lambda: DaskEngine(n_workers=n)
    if re.fullmatch(r"(tcp|tls)://[^\s/:]+:\d{1,5}", text.strip()):
        return lambda: DaskEngine(address=text.strip())
    raise InputError(f"{text!r} is not local:N or tcp://HOST:PORT (a Dask scheduler)",
                     field="--scheduler")


def cores() -> int:
    """The cores this process may run on (a container's or taskset's share, not the host's)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):
        return os.cpu_count() or 1


class Engine:
    name = "engine"
    workers = 1

    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator[tuple]:
        """``(item, result, None)`` or ``(item, None, error text)`` as each task finishes."""
        raise NotImplementedError

    def close(self) -> None:
        pass


def _ignore_sigint() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the campaign's to handle


class LocalPool(Engine):
    """One process per worker (spawned: a clean interpreter, no threads inherited)."""

    def __init__(self, workers: int):
        import multiprocessing

        self.name = f"local pool ({workers} process{'es' if workers != 1 else ''})"
        self.workers = workers
        self._pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_ignore_sigint)

    def map_unordered(self, fn, items):
        futures = {self._pool.submit(fn, item): item for item in items}
        for future in as_completed(futures):
            exc = future.exception()
            if exc is not None:
                yield futures[future], None, f"{type(exc).__name__}: {exc}"
            else:
                yield futures[future], future.result(), None

    def close(self) -> None:
        processes = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for p in processes:  # a trial in flight is not waited for
            if p.is_alive():
                p.terminate()
        for p in processes:
            p.join(5)


class DaskEngine(Engine):
    def __init__(self, *, address: str | None = None, n_workers: int | None = None):
        from distributed import Client, LocalCluster

        self.cluster = None
        try:
            if address is None:
                # on this machine only; its HTTP server (and a dashboard, when bokeh is
                # installed) on a free port rather than 8787, which another cluster may hold
                self.cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1,
                                            processes=True, host="127.0.0.1",
                                            dashboard_address=":0",
                                            silence_logs=logging.ERROR)
                plural = "s" if n_workers != 1 else ""
                self.name = f"Dask LocalCluster ({n_workers} worker{plural})"
                self.client = Client(self.cluster)
            else:
                self.name = f"Dask cluster at {address}"
                self.client = Client(address, timeout="10s")
        except (OSError, TimeoutError) as exc:
            self.close()
            raise InputError(f"cannot reach the Dask scheduler at {address}: {exc}",
                             field="--scheduler") from None
        try:
            self.workers = self._check_workers(address)
        except BaseException:
            self.close()
            raise

    def _check_workers(self, address) -> int:
        import importlib.metadata

        try:
            self.client.wait_for_workers(1, timeout=30)
        except TimeoutError:
            raise InputError(f"the Dask scheduler at {address} has no workers (start some: "
                             f"dask worker {address})", field="--scheduler") from None
        mine = importlib.metadata.version("vl")
        found = self.client.run(importlib.metadata.version, "vl", on_error="return")
        for worker, version in sorted(found.items()):
            if isinstance(version, BaseException):
                raise InputError(f"worker {worker} cannot import vl ({type(version).__name__}: "
                                 f"{version}): install vl {mine} on every worker",
                                 field="--scheduler")
            if version != mine:
                raise InputError(f"worker {worker} has vl {version}, this is vl {mine}: "
                                 "install the same vl on every worker (a trial's result "
                                 "depends on it)", field="--scheduler")
        return len(found)

    def map_unordered(self, fn, items):
        from distributed import as_completed as dask_completed

        futures = {}
        for item in items:
            future = self.client.submit(fn, item, retries=RETRIES, pure=False)
            futures[future] = item
        try:
            for future in dask_completed(futures):
                if future.status == "error":
                    exc = future.exception()
                    yield futures[future], None, f"{type(exc).__name__}: {exc}"
                else:
                    yield futures[future], future.result(), None
        finally:
            self.client.cancel(list(futures))

    def close(self) -> None:
        for part in (getattr(self, "client", None), self.cluster):
            if part is not None:
                try:
                    part.close()
                except (OSError, RuntimeError, VlError):
                    pass
