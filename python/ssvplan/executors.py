"""Where the task suite's tasks run, and the campaign file they stream into.

- :func:`iter_results` runs ``fn`` over work items on a process pool (``"process"``: this machine's cores)
  or on Dask (``"dask"``: a ``distributed.LocalCluster`` bound to 127.0.0.1, or an existing cluster at
  ``scheduler``), yielding each result as soon as it is done, in finishing order. At most a few items per
  worker are in flight, so a campaign of 10^6 tasks does not hold 10^6 futures.
- :class:`CampaignFile` appends the rows of every finished task to ``tasks.csv`` and flushes, so a
  campaign that stops keeps what it finished; ``resume=True`` reads them back and tells which tasks to
  skip. At the end the file is rewritten sorted (atomically), so the same campaign gives the same file
  whatever the executor or the finishing order.
"""

from __future__ import annotations

import csv
import json
import logging
import operator
import os
import signal
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from itertools import islice
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, Iterator, List, Optional, Sequence

__all__ = ["EXECUTORS", "CampaignFile", "Interrupted", "check_executor", "check_integer", "iter_results",
           "local_cluster", "remove_outputs"]

EXECUTORS = ("process", "dask")
_IN_FLIGHT_PER_WORKER = 4


class Interrupted(KeyboardInterrupt):
    """Ctrl-C of a campaign, with what it kept: the command line prints the message, not a traceback."""


def _ignore_sigint() -> None:
    """Pool workers leave Ctrl-C to the campaign (which then ends them), instead of each printing a
    KeyboardInterrupt traceback of its own."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _end_pool(pool: ProcessPoolExecutor) -> None:
    """Ends a pool at once: queued items are cancelled and the workers (busy with a task) terminated."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(10)


def remove_outputs(directory: Path, names: Iterable[str]) -> None:
    """Removes the files of these names (outputs an earlier run wrote) from `directory`, so that what a run
    leaves is only its own: a report or figure that it did not get to rewrite would describe other data.
    Only the names given, and only regular files; nothing else in the directory is touched."""
    for name in names:
        path = Path(directory) / name
        if path.is_file() and not path.is_symlink():
            path.unlink()


def _run_chunk(fn: Callable[[Any], Any], items: Sequence[Any]) -> List[Any]:
    return [fn(item) for item in items]


def _chunks(items: Iterable[Any], size: int) -> Iterator[List[Any]]:
    it = iter(items)
    while True:
        chunk = list(islice(it, size))
        if not chunk:
            return
        yield chunk


def check_integer(value: Any, name: str, minimum: Optional[int] = None) -> int:
    """`value` as an int (a Python or numpy integer, not a bool), at least `minimum`; else ValueError naming it."""
    if isinstance(value, bool) or type(value).__name__ in ("bool", "bool_") or not hasattr(type(value), "__index__"):
        raise ValueError(f"{name}: expected an integer, got {value!r}")
    number = operator.index(value)
    if minimum is not None and number < minimum:
        raise ValueError(f"{name}: must be >= {minimum}, got {number}")
    return number


def check_executor(executor: str, jobs: int = 1, scheduler: Optional[str] = None) -> None:
    """ValueError naming the argument, before a campaign starts."""
    if executor not in EXECUTORS:
        raise ValueError(f"executor: expected one of {', '.join(EXECUTORS)}, got '{executor}'")
    if jobs < 1:
        raise ValueError(f"jobs: must be >= 1, got {jobs}")
    if scheduler is not None and executor != "dask":
        raise ValueError("scheduler: only with executor 'dask'")


def iter_results(fn: Callable[[Any], Any], work: Iterable[Any], executor: str = "process", jobs: int = 1,
                 scheduler: Optional[str] = None, chunk_size: int = 1) -> Iterator[Any]:
    """``fn(item)`` for every item of `work`, yielded as each finishes (finishing order, not input order).

    `jobs` is the number of worker processes (for ``"dask"`` without `scheduler`: the LocalCluster's
    workers, one thread each); `chunk_size` items go to a worker at once (fewer round trips).
    """
    check_executor(executor, jobs, scheduler)
    if chunk_size < 1:
        raise ValueError(f"chunk_size: must be >= 1, got {chunk_size}")
    chunks = _chunks(work, chunk_size)
    if executor == "process":
        if jobs == 1:
            for chunk in chunks:
                yield from _run_chunk(fn, chunk)
            return
        pool = ProcessPoolExecutor(max_workers=jobs, initializer=_ignore_sigint)
        try:
            pending = {pool.submit(_run_chunk, fn, c) for c in islice(chunks, _IN_FLIGHT_PER_WORKER * jobs)}
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    yield from future.result()
                pending |= {pool.submit(_run_chunk, fn, c) for c in islice(chunks, len(done))}
        except BaseException:  # Ctrl-C, an error, or the caller closing this generator: no worker goes on
            _end_pool(pool)
            raise
        pool.shutdown()
        return
    yield from _iter_dask(fn, chunks, jobs, scheduler)


def local_cluster(workers: int) -> Any:
    """A ``distributed.LocalCluster`` of `workers` single-threaded worker processes. Loopback only: the
    scheduler and the workers listen on 127.0.0.1, on free ports, without a dashboard."""
    from distributed import LocalCluster

    # The scheduler's HTTP server (health and metrics, even without a dashboard) would take port 8787:
    # a free loopback port instead, so that campaigns and clusters side by side do not collide.
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                        scheduler_port=0, dashboard_address=None, silence_logs=logging.WARNING,
                        scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"})


def _iter_dask(fn: Callable[[Any], Any], chunks: Iterator[List[Any]], jobs: int,
               scheduler: Optional[str]) -> Iterator[Any]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise RuntimeError("executor 'dask' needs dask.distributed: pip install 'ssvplan[dask]'") from None
    cluster = None
    if scheduler is None:
        cluster = local_cluster(jobs)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        workers = max(1, len(client.scheduler_info().get("workers", {}))) if scheduler else jobs
        first = [client.submit(_run_chunk, fn, c, pure=False)
                 for c in islice(chunks, _IN_FLIGHT_PER_WORKER * workers)]
        queue = as_completed(first)
        for future in queue:
            results = future.result()
            future.release()
            for chunk in islice(chunks, 1):
                queue.add(client.submit(_run_chunk, fn, chunk, pure=False))
            yield from results
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _parse_cell(value: str) -> Any:
    """A CSV cell back to the value that wrote it (bool, int, float, or the string)."""
    if value in ("True", "False"):
        return value == "True"
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value


class CampaignFile:
    """``tasks.csv`` of a campaign, streamed: one append and flush per finished task.

    `params` (JSON-able) describe the campaign and are kept in ``campaign.json`` beside the file; resuming
    a campaign with other parameters is refused (``count`` may grow: the first tasks of a seed stay the
    same, but it may not shrink). Resuming a file that has rows but no ``campaign.json`` is refused: the rows
    cannot be tied to a campaign. An empty file, or one whose header line was cut short, has no rows.
    Without `resume`, an existing file is replaced. :attr:`done` holds the finished tasks, read or appended.
    """

    def __init__(self, path: Path, fields: Sequence[str], params: Dict[str, Any], task_key: str = "task",
                 rows_per_task: int = 1, resume: bool = False) -> None:
        self.path = Path(path)
        self.fields = list(fields)
        self.task_key = task_key
        self.rows: List[Dict[str, Any]] = []
        self.done: set = set()
        params_path = self.path.with_name("campaign.json")
        if resume and self.path.is_file():
            if params_path.is_file():
                old = json.loads(params_path.read_text())
                for key in params:
                    if key != "count" and old.get(key) != params[key]:
                        raise ValueError(f"--resume: {self.path} is a campaign with {key} = "
                                         f"{old.get(key)!r}, not {params[key]!r}")
                if "count" in params and isinstance(old.get("count"), int) and old["count"] > params["count"]:
                    # Its rows past the new count would stay in the file and in the report's figures.
                    raise ValueError(f"--resume: --count {params['count']} is smaller than the campaign's "
                                     f"{old['count']} in {params_path}; --count may only grow (resume with "
                                     f"--count {old['count']} or more, or start without --resume in a new --out)")
            lines = self._read(rows_per_task)
            if lines and not params_path.is_file():
                raise ValueError(f"--resume: {self.path} has rows but no {params_path.name} beside it, so they cannot "
                                 "be tied to a campaign: start without --resume (into a new --out directory to keep "
                                 f"the file), or restore {params_path}")
        params_path.write_text(json.dumps(params, indent=2) + "\n")
        self._rewrite(self.rows)  # drops a half-written last line and rows of unfinished tasks
        self._file = self.path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=self.fields)

    def _read(self, rows_per_task: int) -> int:
        """Reads the finished tasks' rows; returns the number of lines after the header."""
        by_task: Dict[Any, List[Dict[str, Any]]] = {}
        lines = 0
        with self.path.open(newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header != self.fields:
                rest = next(reader, None)
                if rest is None and (header is None or self._cut_header(header)):
                    return 0  # empty, or the header cut short: the campaign stopped before its first row
                raise ValueError(f"--resume: {self.path} has columns {header}, expected {self.fields}")
            for cells in reader:
                lines += 1
                if len(cells) != len(self.fields):
                    continue  # a line cut short when the campaign stopped
                row = {k: _parse_cell(v) for k, v in zip(self.fields, cells)}
                by_task.setdefault(row[self.task_key], []).append(row)
        for task, rows in by_task.items():
            if len(rows) == rows_per_task:  # a task counts once all its rows are in
                self.done.add(task)
                self.rows.extend(rows)
        return lines

    def _cut_header(self, header: List[str]) -> bool:
        """Whether `header` is the start of this file's header line, cut short."""
        n = len(header)
        return 0 < n <= len(self.fields) and header[:-1] == self.fields[: n - 1] \
            and self.fields[n - 1].startswith(header[-1])

    def _rewrite(self, rows: List[Dict[str, Any]],
                 sort_key: Optional[Callable[[Dict[str, Any]], Any]] = None) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=self.fields)
            writer.writeheader()
            for row in (sorted(rows, key=sort_key) if sort_key else rows):
                writer.writerow({k: row[k] for k in self.fields})
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)

    def append(self, rows: List[Dict[str, Any]]) -> None:
        """The rows of one finished task."""
        for row in rows:
            self._writer.writerow({k: row[k] for k in self.fields})
        self._file.flush()
        self.rows.extend(rows)
        self.done.update(row[self.task_key] for row in rows)

    def finish(self, sort_key: Callable[[Dict[str, Any]], Any]) -> List[Dict[str, Any]]:
        """Closes the stream and rewrites the file sorted by `sort_key`; returns every row."""
        self._file.close()
        self._rewrite(self.rows, sort_key)
        return sorted(self.rows, key=sort_key)

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
