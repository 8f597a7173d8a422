"""The experiment runner: tasks in worker processes, each finished run one row on disk at once.

Every experiment of this package (the planner suites; the formation experiments and policy
evaluation reuse it unchanged) is a list of independent *tasks*, each with a stable *key*,
and a *worker* function that turns one task into one :class:`~uav_env.experiments.store.Row`.
The runner and its files (:mod:`uav_env.experiments.store`) own everything else.

**The table of record** (:class:`~uav_env.experiments.store.RecordTable`): an append-only
CSV file with a fixed header, key columns and an optional JSON-lines log of per-run arrays
(e.g. a path). Each finished run is appended and flushed at once (its arrays first), so an
experiment killed at any moment keeps every run that finished; a half-written last line is
dropped on read and cut off before the next append. Values are written with ``str()``
(floats exactly, booleans as ``True``/``False``) and read back as strings: the rows
:func:`run_tasks` returns are in that form whether they ran now or were read back. Tables,
plots and summaries are derived from the table and can be rebuilt at any time.

**The run folder** (:func:`~uav_env.experiments.store.start_run`): before the first run, the
experiment's *definition* (a YAML-able mapping of everything that decides the results:
configuration, scene digest, seeds …) and the code version
(:func:`~uav_env.experiments.store.code_version`: package version and git commit) go to
``run.yaml``. A fresh start deletes the experiment's outputs (other files stay);
``resume=True`` keeps them and refuses a definition that differs from the stored one,
naming every differing key. A different code version is allowed and recorded per session
(resuming after a fix is the point).

**Running** (:func:`run_tasks`): tasks whose key is in the table are skipped; the others run
in ``processes`` spawned worker processes (or in this process with ``processes ≤ 1``), and
rows are stored as they finish. Per run:

- the worker raises: :class:`RuntimeError` naming the run, with the worker's traceback as a
  note; the rows other workers have already sent are stored first, runs still going are
  abandoned, the table keeps the rest. A Python exception is a bug to fix (then resume),
  not a result, so it is never a row;
- the worker process dies (a segfault in a native library, the out-of-memory killer) or the
  run exceeds ``run_timeout`` (its process is killed): the row ``failed(task, reason)`` is
  stored and the other runs go on. Both need worker processes: with a ``run_timeout`` the
  runs always go to at least one;
- Ctrl-C (``KeyboardInterrupt``; a command line turns SIGTERM into one too): no run starts,
  the running ones are cancelled (their workers killed, nothing stored for them) and
  :class:`Interrupted`, a ``KeyboardInterrupt``, is raised with the rows kept. Workers ignore
  SIGINT and SIGTERM (a terminal's Ctrl-C reaches the whole process group; the parent
  decides) and, on Linux, die with the parent even when it is killed with SIGKILL.

A minimal runner (the worker must be a module-level function: spawned workers import it)::

    table = RecordTable(out / "runs.csv", ("name", "seed", "score", "failure"),
                        key=("name", "seed"), arrays_path=out / "arrays.jsonl")
    start_run(out, {"seeds": 10, "config": to_dict(cfg)}, resume=resume,
              outputs=("runs.csv", "arrays.jsonl"))
    rows = run_tasks(
        tasks, evaluate_one, key=lambda t: (t.name, str(t.seed)),
        failed=lambda t, why: Row({"name": t.name, "seed": t.seed, "score": math.nan,
                                   "failure": why}),
        table=table, processes=2, run_timeout=600.0,
    )

:mod:`uav_env.experiments.planner_worker` and :mod:`uav_env.experiments.planning` are the
planner suites' use of it. Workers are spawned, so a script that calls :func:`run_tasks`
must guard its entry point with ``if __name__ == "__main__":`` (every worker re-imports it;
without the guard the run stops with an error saying so). Worker processes are daemonic: a
worker cannot start processes of its own.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import multiprocessing
import os
import signal
import sys
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar

from uav_env.experiments.store import Key, RecordTable, Row
from uav_env.sim.native import QUIET_ENV, silence_stderr_at_exit

T = TypeVar("T")
ProgressCallback = Callable[[int, int], None]  # (runs done, runs in total)

#: the signals a worker ignores; its parent decides when it stops
_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_POLL_S = 1.0  # longest wait without looking at the workers, s


class Interrupted(KeyboardInterrupt):
    """Raised by :func:`run_tasks` on Ctrl-C once its workers are gone.

    Attributes:
        kept: rows in the table (or, without a table, runs finished) when it stopped.
        total: runs of the experiment.
    """

    def __init__(self, kept: int, total: int) -> None:
        super().__init__(f"stopped: {kept}/{total} runs kept")
        self.kept = kept
        self.total = total


# ----------------------------------------------------------------------------------- running


def check_processes(processes: int) -> None:
    """Raise ``ValueError`` unless ``processes`` is an integer ≥ 0."""
    if isinstance(processes, bool) or not isinstance(processes, int) or processes < 0:
        raise ValueError(f"processes: must be an integer ≥ 0, got {processes!r}")


def check_run_timeout(run_timeout: float | None) -> None:
    """Raise ``ValueError`` unless ``run_timeout`` is ``None`` or a finite number > 0."""
    if run_timeout is not None and not (
        isinstance(run_timeout, int | float)
        and not isinstance(run_timeout, bool)
        and math.isfinite(run_timeout)
        and run_timeout > 0
    ):
        raise ValueError(f"run_timeout: must be a number of seconds > 0, got {run_timeout!r}")


def run_tasks(
    tasks: Sequence[T],
    worker: Callable[[T], Row],
    *,
    key: Callable[[T], Key],
    failed: Callable[[T, str], Row],
    describe: Callable[[T], str] | None = None,
    table: RecordTable | None = None,
    processes: int = 2,
    run_timeout: float | None = None,
    fresh_processes: bool = False,
    initializer: Callable[..., None] | None = None,
    initargs: tuple[Any, ...] = (),
    progress: ProgressCallback | None = None,
) -> list[Row]:
    """Run the tasks not yet in ``table``; every row in task order (the table's first).

    Args:
        tasks: the experiment's tasks (picklable), distinct keys.
        worker: task → row; a module-level function (spawned workers import it by name).
        key: task → its key, the row's key columns as strings (:meth:`RecordTable.key_of`).
        failed: (task, reason) → the row recorded for a run whose worker died or timed out.
        describe: task → how messages name the run (default: its key).
        table: the table of record (``None``: rows are only returned).
        processes: worker processes (≤ 1: in this process, unless a worker process is
            needed for ``run_timeout`` or ``fresh_processes``).
        run_timeout: a run's wall-time limit, s, from when its worker gets it.
        fresh_processes: one worker process per run (e.g. a library whose process-global
            state can be set once).
        initializer: called as ``initializer(*initargs)`` once in each worker process (and
            once here when running in this process).
        initargs: its arguments (picklable).
        progress: called as ``progress(done, total)`` after every row (and once at the start
            with the rows already in the table, if any).

    Returns:
        One row per task, in task order, values as strings (see :class:`RecordTable`).

    Raises:
        ValueError: bad ``processes`` or ``run_timeout``, repeated keys, a table row that is
            not a task's, or anything :meth:`RecordTable.read` rejects.
        RuntimeError: a run raised (named with ``describe``), or a worker process died
            while starting (e.g. a script without the ``__main__`` guard).
        Interrupted: Ctrl-C; the workers are gone, the table keeps every finished run.
    """
    check_processes(processes)
    check_run_timeout(run_timeout)
    keys = [key(t) for t in tasks]
    position = {k: i for i, k in enumerate(keys)}
    if len(position) != len(keys):
        raise ValueError("tasks: repeated keys")
    name = describe if describe is not None else (lambda t: " ".join(key(t)))
    rows: list[Row | None] = [None] * len(tasks)
    if table is not None:
        for row in table.read():
            k = table.key_of(row.values)
            if k not in position:
                raise ValueError(f"{table.path}: run {k} is not a run of this experiment")
            rows[position[k]] = row
    todo = [i for i, r in enumerate(rows) if r is None]
    total = len(tasks)
    kept = total - len(todo)
    if kept and progress is not None:
        progress(kept, total)
    if not todo:
        return [r for r in rows if r is not None]
    with contextlib.ExitStack() as stack:
        store = stack.enter_context(table.appending()) if table is not None else _as_stored

        def record(i: int, row: Row) -> None:
            nonlocal kept
            if table is not None and table.key_of(row.values) != keys[i]:
                raise RuntimeError(f"run {name(tasks[i])}: its row has the key of another run")
            rows[i] = store(row)
            kept += 1
            if progress is not None:
                progress(kept, total)

        try:
            if processes <= 1 and run_timeout is None and not fresh_processes:
                if initializer is not None:
                    initializer(*initargs)
                for i in todo:
                    try:
                        row = worker(tasks[i])
                    except Exception as exc:
                        message = f"run {name(tasks[i])}: {type(exc).__name__}: {exc}"
                        raise RuntimeError(message) from exc
                    record(i, row)
            else:
                pool = _Pool(worker, initializer, initargs, fresh_processes)
                stack.callback(pool.close)
                for i, outcome in pool.run(tasks, todo, max(1, processes), run_timeout):
                    if isinstance(outcome, Row):
                        record(i, outcome)
                    elif isinstance(outcome, _Failure):
                        record(i, failed(tasks[i], outcome.reason))
                    else:
                        err = RuntimeError(f"run {name(tasks[i])}: {outcome.message}")
                        err.add_note(outcome.traceback)
                        raise err
        except KeyboardInterrupt:
            stack.close()  # the workers go before the exception does
            done = len(table.read()) if table is not None else sum(r is not None for r in rows)
            raise Interrupted(done, total) from None
    return [r for r in rows if r is not None]


def _as_stored(row: Row) -> Row:
    """Without a table: the row as a table would store it (values as strings)."""
    return Row({c: str(v) for c, v in row.values.items()}, dict(row.arrays))


@dataclass(frozen=True)
class _Failure:
    reason: str


@dataclass(frozen=True)
class _Error:
    message: str
    traceback: str


class _Worker:
    """One spawned worker process and the parent's end of its pipe."""

    def __init__(self, ctx: Any, args: tuple[Any, ...]) -> None:
        self.conn, self._child = ctx.Pipe()
        self.process = ctx.Process(target=_worker_main, args=(self._child, os.getpid(), *args))
        self.process.daemon = True
        self.ready = False
        self.index: int | None = None
        self.deadline = math.inf

    def start(self) -> None:
        with _stop_signals_blocked():  # so the child starts with them blocked (inherited)
            self.process.start()
        self._child.close()

    def close(self, *, kill: bool) -> None:
        self._child.close()
        if self.process.pid is None:  # never started
            self.conn.close()
            return
        if kill:
            self.process.kill()
        else:
            with contextlib.suppress(OSError):
                self.conn.send(None)
        self.process.join(None if kill else 5.0)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()

    def death(self) -> str:
        code = self.process.exitcode
        if code is not None and code < 0:
            return f"worker died ({signal.Signals(-code).name})"
        return f"worker exited with code {code} during the run"


class _Pool:
    """Worker processes fed one task at a time, watched for results, deaths and timeouts."""

    def __init__(
        self,
        worker: Callable[[Any], Row],
        initializer: Callable[..., None] | None,
        initargs: tuple[Any, ...],
        fresh: bool,
    ) -> None:
        self.ctx = multiprocessing.get_context("spawn")
        self.args = (worker, initializer, initargs, fresh)
        self.fresh = fresh
        self.workers: list[_Worker] = []

    def run(
        self, tasks: Sequence[Any], todo: Sequence[int], processes: int, timeout: float | None
    ) -> Iterator[tuple[int, Row | _Failure | _Error]]:
        """Yield (task index, outcome) as runs finish."""
        queue = deque(todo)
        while queue or any(w.index is not None for w in self.workers):
            waiting = sum(w.index is None for w in self.workers)
            while len(self.workers) < processes and waiting < len(queue):
                worker = _Worker(self.ctx, self.args)
                self.workers.append(worker)  # before it starts: close() must see it
                worker.start()
                waiting += 1
            for w in self.workers:
                if w.ready and w.index is None and queue:
                    w.index = queue.popleft()
                    w.conn.send(tasks[w.index])
                    w.deadline = time.monotonic() + timeout if timeout is not None else math.inf
            soonest = min(w.deadline for w in self.workers) - time.monotonic()
            wait(
                [w.conn for w in self.workers] + [w.process.sentinel for w in self.workers],
                min(max(soonest, 0.0), _POLL_S),
            )
            for w in list(self.workers):
                for index, outcome in self._collect(w, timeout):
                    if isinstance(outcome, _Error):  # the run stops: keep what has arrived
                        yield from self._arrived(w, timeout)
                    yield index, outcome

    def _arrived(
        self, erring: _Worker, timeout: float | None
    ) -> Iterator[tuple[int, Row | _Failure]]:
        """The outcomes the workers other than ``erring`` have already sent (rows, deaths,
        timeouts), without waiting: a run that finished while another raised is stored
        whichever worker is looked at first."""
        for w in list(self.workers):
            if w is erring:
                continue
            with contextlib.suppress(RuntimeError):  # one that failed to start: the error wins
                for index, outcome in self._collect(w, timeout):
                    if not isinstance(outcome, _Error):
                        yield index, outcome

    def _collect(
        self, w: _Worker, timeout: float | None
    ) -> Iterator[tuple[int, Row | _Failure | _Error]]:
        while True:  # every message first: a worker may send its result and exit
            try:
                if not w.conn.poll():
                    break
                kind, *payload = w.conn.recv()
            except (EOFError, OSError):
                break
            if kind == "ready":
                w.ready = True
            elif kind == "init_error":
                raise RuntimeError(f"a worker process failed to start: {payload[0]}")
            else:
                index, w.index, w.deadline = w.index, None, math.inf
                assert index is not None
                yield index, payload[0] if kind == "ok" else _Error(*payload)
                if self.fresh:
                    self._drop(w, kill=False)
                    return
        if not w.process.is_alive():
            self._drop(w, kill=True)
            if not w.ready:
                raise RuntimeError(
                    "a worker process died while starting (a script that runs an experiment "
                    "must guard its entry point with `if __name__ == '__main__':`, because "
                    "workers are spawned and re-import it)"
                )
            if w.index is not None:
                yield w.index, _Failure(w.death())
        elif w.index is not None and time.monotonic() > w.deadline:
            self._drop(w, kill=True)
            yield w.index, _Failure(f"timed out after {timeout:g} s")

    def _drop(self, w: _Worker, *, kill: bool) -> None:
        self.workers.remove(w)
        w.close(kill=kill)

    def close(self) -> None:
        """Stop every worker: idle ones are asked to exit, busy ones are killed."""
        for w in self.workers:
            w.close(kill=w.index is not None or not w.ready)
        self.workers.clear()


@contextlib.contextmanager
def _stop_signals_blocked() -> Iterator[None]:
    if not hasattr(signal, "pthread_sigmask"):  # Windows
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _worker_main(
    conn: Connection,
    parent: int,
    worker: Callable[[Any], Row],
    initializer: Callable[..., None] | None,
    initargs: tuple[Any, ...],
    one_task: bool,
) -> None:
    """A worker process: ignore stop signals, die with the parent, run tasks until told."""
    for s in _STOP_SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
        if os.getppid() != parent:  # the parent died before prctl
            return
    if os.environ.get(QUIET_ENV) == "1":  # a quiet command line: no report at exit either
        silence_stderr_at_exit()
    try:
        if initializer is not None:
            initializer(*initargs)
    except Exception as exc:
        conn.send(("init_error", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready",))
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        try:
            reply: tuple[Any, ...] = ("ok", worker(task))
        except Exception as exc:
            reply = ("error", f"{type(exc).__name__}: {exc}", traceback.format_exc())
        try:
            conn.send(reply)
        except (BrokenPipeError, OSError):
            return
        if one_task:
            return


__all__ = [
    "Interrupted",
    "ProgressCallback",
    "check_processes",
    "check_run_timeout",
    "run_tasks",
]
