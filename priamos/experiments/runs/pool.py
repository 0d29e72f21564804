"""Seeded jobs in worker processes: the one pool `replicate`, `compare` and `sweep` share.

Workers are spawned (not forked: torch and MuJoCo hold threads and state a fork would copy), run
one thread each (small tensors; one thread keeps sums in one order, so a job's result does not
depend on the number of workers), and ignore Ctrl-C, which a terminal sends to the whole process
group: the main process stops the pool at once and says what was kept. A worker whose main
process is gone (killed with SIGKILL, which no handler sees) exits within a second: a thread
watches its parent.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Hashable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

import torch

PARENT_CHECK_S = 0.5  # how often a worker looks whether its main process still lives


_barrier: Any = None  # in a worker: all the pool's workers meet here once, when warmed up


def worker_init(parent: int | None = None, barrier: Any = None) -> None:
    """One thread per worker; Ctrl-C is the main process's to handle; exit with the parent."""
    global _barrier
    _barrier = barrier
    torch.set_num_threads(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    watch_parent(os.getppid() if parent is None else parent)


def watch_parent(parent: int) -> threading.Thread:
    """A daemon thread that ends this process at once when `parent` is no longer its parent
    (an orphan is adopted by init or a subreaper, so its parent pid changes)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_CHECK_S)
        os._exit(1)  # nothing to hand back: the results' receiver is gone

    thread = threading.Thread(target=watch, name="watch-parent", daemon=True)
    thread.start()
    return thread


class WorkerPool:
    """`workers` spawned processes that stay up between batches of jobs (`with WorkerPool(2)
    as pool: pool.warm(); pool.jobs(...)`), so that start-up is paid once and can be timed
    apart from the work."""

    def __init__(self, workers: int) -> None:
        context = multiprocessing.get_context("spawn")
        self.workers = workers
        self.executor = ProcessPoolExecutor(
            workers,
            mp_context=context,
            initializer=worker_init,
            initargs=(os.getpid(), context.Barrier(workers)),
        )

    def warm(self, fn: Callable[..., Any], *args: Any) -> float:
        """Start every worker and run `fn(*args)` once in each (the first run of a task pays
        for lazy imports and model compilation); returns the seconds that took. Each worker
        waits for the others after its run, so that no worker takes two."""
        start = time.perf_counter()
        warm_ups = [self.executor.submit(_warm_up, fn, args) for _ in range(self.workers)]
        for future in warm_ups:
            future.result()
        return time.perf_counter() - start

    def jobs(
        self, fn: Callable[..., Any], jobs: Mapping[Hashable, tuple]
    ) -> Iterator[tuple[Hashable, Future]]:
        """Run `fn(*args)` for each job; yield `(key, future)` as each finishes (completion
        order). Closing the iterator early (an interrupt, or an error of the consumer)
        terminates the workers at once: jobs in flight are dropped, not waited for."""
        pending = {self.executor.submit(fn, *args): key for key, args in jobs.items()}
        try:
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    yield pending.pop(future), future
        except BaseException:  # GeneratorExit included: the consumer stopped early
            self.terminate()
            raise

    def terminate(self) -> None:
        for process in list((getattr(self.executor, "_processes", None) or {}).values()):
            process.terminate()
        self.executor.shutdown(wait=False, cancel_futures=True)

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.executor.shutdown()
        else:
            self.terminate()


def _warm_up(fn: Callable[..., Any], args: tuple) -> int:
    fn(*args)
    _barrier.wait(timeout=600)
    return os.getpid()


def iter_pool(
    fn: Callable[..., Any], jobs: Mapping[Hashable, tuple], workers: int
) -> Iterator[tuple[Hashable, Future]]:
    """`fn(*args)` for each job in a pool of `workers` started for them; `(key, future)` as
    each finishes. Closing the iterator early stops the workers at once."""
    with WorkerPool(workers) as pool:
        yield from pool.jobs(fn, jobs)


def run_pool(
    fn: Callable[..., Any],
    jobs: Mapping[Hashable, tuple],
    workers: int,
    on_done: Callable[[Hashable, Future], None],
) -> None:
    """`iter_pool` with a callback: `on_done(key, future)` as each job finishes (in the main
    process); an interrupt or an error raised by `on_done` stops the workers at once."""
    jobs_done = iter_pool(fn, jobs, workers)
    try:
        for key, future in jobs_done:
            on_done(key, future)
    finally:
        jobs_done.close()
