"""Where a campaign's runs are flown: in this process, on a local Dask cluster, or on an existing one.

- :func:`run_in_process`: one run after the other in the calling process (``--workers 1``); a stop
  request ends the run in flight as ``interrupted`` (the runner polls it every step).
- :func:`run_on_cluster`: work is submitted to a ``distributed.Client`` as futures, each a batch of
  consecutive runs (:func:`~aftc_flight.campaign.runs.run_batch`), collected with ``as_completed``.
  Only a few batches are in flight at a time (two per worker thread, plus one), so a stop cancels
  little and a killed client loses at most those. A batch's size is chosen from the runs already
  finished so that a task lasts about ``target_task_s`` (one run per task until the first comes back,
  never more than a fair share of what is left, so the last tasks end together).
- A worker that dies takes its batch with it; the scheduler gives the batch to another worker until it
  has killed ``allowed-failures + 1`` workers (:func:`local_cluster` sets ``allowed-failures`` to 1: a
  second death ends it with ``KilledWorker``; and ``worker-saturation`` to 1.0, so a worker holds only
  the task it flies and its death blames no other). A batch of several runs that ends so is split into
  single runs; a single run that ends so is recorded ``error`` with the reason.
- :func:`local_cluster`: a ``LocalCluster`` of ``n`` worker processes, one thread each, forked from a
  forkserver that has imported the plant runners once and flown two steps of each controller
  (:func:`start_forkserver`); each worker watches this process and exits when it is gone, so no worker
  outlives a killed campaign. :class:`LocalClusterStart` starts one in a background thread while the
  scenarios load.
- :func:`connect`: a client to ``--scheduler ADDRESS``, or to the address in Dask's configuration
  (``scheduler-address``, e.g. ``DASK_SCHEDULER_ADDRESS``).
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
import uuid
from collections import deque
from typing import Any, Callable, Iterator, Sequence

from aftc_flight.runtime import STATUS_ERROR

from .runs import RunSpec, make_record, run_batch, run_one

__all__ = ["run_in_process", "run_on_cluster", "local_cluster", "LocalClusterStart", "connect", "configured_scheduler",
           "start_forkserver", "ClusterError", "PRELOAD_MODULES"]

#: modules the forkserver imports once, so forked workers start with them loaded
PRELOAD_MODULES = ("aftc_flight.campaign.runs", "aftc_flight.plants", "aftc_flight.flight.runner",
                   "aftc_flight.fast.loop", "pemfc_lfc.lfc_runner", "pemfc_lfc.pemfc_runner", "distributed")


class ClusterError(Exception):
    """The cluster could not be reached or started (one line for the user)."""


# ------------------------------------------------------------------------------------------ in-process


def run_in_process(specs: Sequence[RunSpec], on_result: Callable[[dict[str, Any]], None],
                   should_stop: Callable[[], bool]) -> None:
    """Fly ``specs`` in order in this process, calling ``on_result`` after each; stop when asked."""
    for spec in specs:
        if should_stop():
            return
        on_result(run_one(spec, should_stop))


# ------------------------------------------------------------------------------------------ clusters


def start_forkserver(warm: Sequence[tuple[str, str, str]] = ()) -> bool:
    """Start the multiprocessing forkserver with :data:`PRELOAD_MODULES` (in the background: it imports
    them while this process goes on) and, when ``warm`` names ``(plant, controller, engine)`` items,
    :mod:`aftc_flight.campaign.warmup`, which flies two steps of each so that the kernels and the
    aircraft are loaded before any worker is forked. False where there is no forkserver (not POSIX).
    Only the first call of a process starts it (later calls change nothing)."""
    import multiprocessing as mp

    if "forkserver" not in mp.get_all_start_methods():
        return False
    from multiprocessing import forkserver

    from .warmup import WARM_ENV, warm_spec

    ctx = mp.get_context("forkserver")
    preload = list(PRELOAD_MODULES) + (["aftc_flight.campaign.warmup"] if warm else [])
    ctx.set_forkserver_preload(preload)
    old = os.environ.get(WARM_ENV)
    if warm:  # the forkserver inherits this process's environment when it starts
        os.environ[WARM_ENV] = warm_spec(warm)
    try:
        forkserver.ensure_running()
    finally:
        if old is None:
            os.environ.pop(WARM_ENV, None)
        else:
            os.environ[WARM_ENV] = old
    return True


def _quiet_distributed() -> None:
    for name in ("distributed", "distributed.nanny", "distributed.scheduler", "distributed.worker",
                 "distributed.core", "distributed.client", "distributed.comm"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


def _watch_parent(pid: int) -> None:
    """In a worker: exit at once when process ``pid`` (the campaign) is gone."""
    def loop() -> None:
        while True:
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                os._exit(0)
            except PermissionError:
                pass
            time.sleep(0.5)

    threading.Thread(target=loop, name="aftc-campaign-parent-watch", daemon=True).start()


class _ParentWatch:
    """Worker plugin: each (re)started worker of a local cluster exits when the campaign process dies."""

    name = "aftc-campaign-parent-watch"

    def __init__(self, pid: int) -> None:
        self.pid = pid

    def setup(self, worker: Any) -> None:
        _watch_parent(self.pid)

    def teardown(self, worker: Any) -> None:
        pass

    def transition(self, *args: Any, **kwargs: Any) -> None:
        pass


@contextlib.contextmanager
def local_cluster(n_workers: int) -> Iterator[Any]:
    """A client on a new ``LocalCluster`` of ``n_workers`` processes with one thread each (closed on exit)."""
    import dask
    import distributed  # noqa: F401  (its configuration defaults before any dask.config.set)

    _quiet_distributed()
    method = "forkserver" if start_forkserver() else "spawn"
    with dask.config.set({"distributed.worker.multiprocessing-method": method,
                          "distributed.scheduler.allowed-failures": 1,
                          # one task at a time on a worker: a worker's death blames only the run it flew
                          "distributed.scheduler.worker-saturation": 1.0,
                          "distributed.worker.daemon": True,
                          # the processes share the cores with the runs: no statistical profiler sampling
                          # the run's stack every 10 ms, no host monitor every 0.5 s, no event-loop health
                          # check every 20 ms (nobody looks at a dashboard here)
                          "distributed.worker.profile.enabled": False,
                          "distributed.admin.system-monitor.interval": "30s",
                          "distributed.admin.tick.interval": "1s",
                          "distributed.admin.tick.limit": "1h"}):
        from distributed import Client, LocalCluster, WorkerPlugin

        plugin = type("ParentWatch", (_ParentWatch, WorkerPlugin), {})(os.getpid())
        try:
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": False},
                                   silence_logs=logging.CRITICAL, host="127.0.0.1",
                                   memory_limit=0)  # no memory manager polling each worker 10 times a second
        except Exception as exc:
            raise ClusterError(f"could not start {n_workers} local workers: {type(exc).__name__}: {exc}") from None
        try:
            client = Client(cluster)
            client.register_plugin(plugin, name=_ParentWatch.name)
            try:
                yield client
            finally:
                with contextlib.suppress(Exception):
                    client.close(timeout=5)
        finally:
            with contextlib.suppress(Exception):
                cluster.close(timeout=10)


class LocalClusterStart:
    """:func:`local_cluster` started in a background thread, so that the scheduler and the workers come
    up while this process still loads and validates the scenarios; :meth:`client` waits for it.
    :meth:`close` (also at the end of :meth:`client`) shuts it down; call it when the campaign ends
    before flying (bad input)."""

    def __init__(self, n_workers: int) -> None:
        self.n_workers = n_workers
        self._cm: Any = None
        self._client: Any = None
        self._error: BaseException | None = None
        self._done = threading.Event()
        self._lock = threading.Lock()
        threading.Thread(target=self._start, name="aftc-campaign-cluster-start", daemon=True).start()

    def _start(self) -> None:
        try:
            cm = local_cluster(self.n_workers)
            self._client = cm.__enter__()
            self._cm = cm
        except BaseException as exc:  # reported by client()
            self._error = exc
        finally:
            self._done.set()

    @contextlib.contextmanager
    def client(self) -> Iterator[Any]:
        """The cluster's client once it is up (:class:`ClusterError` if it could not start)."""
        self._done.wait()
        try:
            if self._error is not None:
                if isinstance(self._error, ClusterError):
                    raise self._error
                raise ClusterError(f"could not start {self.n_workers} local workers: "
                                   f"{type(self._error).__name__}: {self._error}")
            yield self._client
        finally:
            self.close()

    def close(self) -> None:
        self._done.wait()
        with self._lock:
            cm, self._cm = self._cm, None
        if cm is not None:
            with contextlib.suppress(Exception):
                cm.__exit__(None, None, None)


def configured_scheduler() -> str | None:
    """The scheduler address in Dask's configuration (``scheduler-address``; env DASK_SCHEDULER_ADDRESS)."""
    import dask

    addr = dask.config.get("scheduler-address", None) or dask.config.get("scheduler_address", None)
    return str(addr) if addr else None


@contextlib.contextmanager
def connect(address: str, timeout_s: float = 15.0) -> Iterator[Any]:
    """A client of the scheduler at ``address`` (closed on exit; the cluster is left running)."""
    _quiet_distributed()
    from distributed import Client

    try:
        client = Client(address, timeout=timeout_s)
    except Exception as exc:
        raise ClusterError(f"cannot reach the Dask scheduler at {address}: {type(exc).__name__}: {exc}") from None
    try:
        yield client
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=5)


def _threads(client: Any) -> int:
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:
        return 1


def _allowed_failures(client: Any) -> int:
    """The scheduler's ``allowed-failures``: how many workers a task may kill before it is given up (+1)."""
    try:
        return int(client.run_on_scheduler(_scheduler_allowed_failures))
    except Exception:
        import dask

        return int(dask.config.get("distributed.scheduler.allowed-failures", 3))


def _scheduler_allowed_failures(dask_scheduler: Any) -> int:
    return int(dask_scheduler.allowed_failures)


def _times(n: int) -> str:
    return {1: "once", 2: "twice"}.get(n, f"{n} times")


def run_on_cluster(specs: Sequence[RunSpec], client: Any, on_result: Callable[[dict[str, Any]], None],
                   should_stop: Callable[[], bool], *, target_task_s: float = 0.3, max_batch: int = 32,
                   on_note: Callable[[str], None] | None = None) -> None:
    """Fly ``specs`` on ``client``'s cluster, calling ``on_result(record)`` here as each batch completes
    (see the module docstring); returns when all are done or, after a stop request, once the futures in
    flight are cancelled."""
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    tag = uuid.uuid4().hex[:10]
    pending: deque[tuple[RunSpec, bool]] = deque((s, False) for s in specs)  # (run, to be flown alone)
    futures: dict[Any, tuple[RunSpec, ...]] = {}
    ac = as_completed()
    run_s: list[float] = []
    lost: dict[int, int] = {}
    n_sub = 0
    threads = [_threads(client), time.monotonic()]  # the cluster's thread count, asked again every second

    def n_threads() -> int:
        if time.monotonic() - threads[1] > 1.0:
            threads[:] = [_threads(client), time.monotonic()]
        return int(threads[0])

    def batch_size() -> int:
        if not run_s:
            return 1
        per = sorted(run_s)[len(run_s) // 2]
        fair = max(1, len(pending) // (2 * n_threads()))
        return max(1, min(max_batch, fair, int(target_task_s / max(per, 1e-4))))

    def submit() -> None:
        nonlocal n_sub
        spec, alone = pending.popleft()
        batch = [spec]
        if not alone:
            size = batch_size()
            while pending and len(batch) < size and not pending[0][1]:
                batch.append(pending.popleft()[0])
        n_sub += 1
        fut = client.submit(run_batch, tuple(batch), pure=False, key=f"aftc-campaign-{tag}-{n_sub}")
        futures[fut] = tuple(batch)
        ac.add(fut)

    try:
        while (pending or futures) and not should_stop():
            cap = 2 * n_threads() + 1
            while pending and len(futures) < cap:
                submit()
            ready = ac.next_batch(block=False) if ac.has_ready() else []
            if not ready:  # the scheduler holds the next tasks: a worker never waits for this loop
                time.sleep(0.04)
                continue
            for fut in ready:
                batch = futures.pop(fut, None)
                if batch is None:
                    continue
                if fut.status not in ("finished", "error", "cancelled"):
                    # done, then its result was lost with a worker that died: the scheduler flies it again
                    futures[fut] = batch
                    ac.add(fut)
                    continue
                if fut.status == "finished":
                    try:
                        recs = fut.result(timeout=60)
                    except Exception:  # lost between the check and the fetch: wait for it again
                        futures[fut] = batch
                        ac.add(fut)
                        continue
                    for rec in recs:
                        if isinstance(rec.get("wall_time_s"), (int, float)):
                            run_s.append(float(rec["wall_time_s"]))
                        on_result(rec)
                elif fut.status == "cancelled":  # not by us: the scheduler lost it; try again (twice at most)
                    key = batch[0].index
                    lost[key] = lost.get(key, 0) + 1
                    if lost[key] <= 2:
                        pending.extendleft((s, len(batch) == 1) for s in reversed(batch))
                    else:
                        for s in batch:
                            on_result(make_record(s, STATUS_ERROR, "the cluster lost this run three times"))
                else:
                    exc = fut.exception()
                    if isinstance(exc, KilledWorker) and len(batch) > 1:
                        if on_note is not None:
                            on_note(f"aftc-flight: campaign: a batch of {len(batch)} runs killed its worker "
                                    f"{_times(_allowed_failures(client) + 1)}; flying them one by one")
                        pending.extendleft((s, True) for s in reversed(batch))
                    elif isinstance(exc, KilledWorker):
                        deaths = _times(_allowed_failures(client) + 1)
                        on_result(make_record(batch[0], STATUS_ERROR,
                                              f"the run killed its worker {deaths}, not retried (KilledWorker: {exc})"))
                    else:
                        for s in batch:
                            on_result(make_record(s, STATUS_ERROR, f"worker raised {type(exc).__name__}: {exc}"))
    finally:
        if futures:
            with contextlib.suppress(Exception):
                client.cancel(list(futures), force=True)
