"""Where jobs run: this process, a local process pool, or a Ray cluster; results come back in job order.

The one interface between "a list of seeded jobs" and "their results, in order" is
:meth:`Backend.map`. A :class:`Work` says what every job does: ``setup(*args)`` runs once in each
worker process (it builds the env, loads the policy …) and ``run(state, job)`` runs one job. Both
are module-level functions (importable by reference on every worker) and ``args`` is plain data
(task YAML text, a policy file's bytes), so nothing assumes a shared filesystem. Every job is
seeded from its own fields, so which worker runs it, in what order, and how often it is retried
never changes its result: any backend and any worker count give the same list.

Backends:

* :class:`LocalBackend` — ``workers`` processes of a ``spawn`` process pool (1: this process). A
  worker process that dies (killed, out of memory, a crash in the simulator) breaks the pool; the
  jobs it and its siblings were running go to a fresh pool, each at most ``retries`` times.
* :class:`RayBackend` — Ray tasks, one CPU each, on a running cluster (``address``, e.g. ``"auto"``)
  or on a local Ray instance started with ``workers`` CPUs. Ray re-runs a task whose worker process
  died, at most ``retries`` times. Ray is an optional dependency, imported only here, only when a
  Ray backend is made.

``map(…, meanwhile=steps)`` also runs ``steps`` (an iterator: a piece of work per item, e.g. the
learner's episodes) in this process while the jobs run, one step between looks at the workers, so
that finished workers get their next job without waiting for all of it. Its results are its own
business; an exception in it stops the jobs, as one in a job does.

On Ctrl-C, :meth:`Backend.map` stops the workers and raises the KeyboardInterrupt with a
``partial`` attribute: the results finished so far, in job order.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import sys
import uuid
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

BACKENDS = ("local", "ray")
RAY_INSTALL_HINT = 'pip install "stiffrl[ray]"'
DEFAULT_RETRIES = 2
"""Times a job is re-run after its worker process died (so at most 3 attempts)."""
KEPT_POOLS = 2
"""Worker pools a :class:`LocalBackend` context keeps (the least recently used beyond: shut down)."""


class BackendError(RuntimeError):
    """A backend that cannot run: Ray missing or unreachable, or a job whose worker kept dying.

    ``str()`` is one line for the user.
    """


class WorkerLost(BackendError):
    """A job whose worker process died more often than the backend retries."""


@dataclass(frozen=True)
class Work:
    """What every job of one :meth:`Backend.map` call does.

    Attributes:
        setup: ``setup(*args) → state``, once per worker process; if the state has ``close()``, it
            is called when the worker is done with it.
        run: ``run(state, job) → result`` for one job.
        args: the arguments of ``setup``: plain, picklable data shipped to every worker.
        label: what a job is, for messages ("episode", "training run").
        steps: optional: ``steps(state, job)``, ``run`` in pieces: a generator that yields between
            them and returns the same result. With it, a :class:`LocalBackend` of W workers runs
            W − 1 processes and this process is the W-th: it runs jobs itself, a piece at a time,
            between the other work it has (``meanwhile``) and its looks at the workers — W busy
            processes on W cores, not W + 1.
    """

    setup: Callable[..., Any]
    run: Callable[[Any, Any], Any]
    args: tuple[Any, ...] = ()
    label: str = "job"
    steps: Callable[[Any, Any], Iterator[Any]] | None = None


def default_workers() -> int:
    """The number of CPUs this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _hashable(work: Work) -> bool:
    try:
        hash(work)
    except TypeError:
        return False
    return True


def _close(state: Any) -> None:
    close = getattr(state, "close", None)
    if callable(close):
        close()


class Backend(ABC):
    """Runs the jobs of a :class:`Work` and returns their results in job order.

    A backend may be used as a context manager to keep its resources (a Ray connection) across
    several :meth:`map` calls, e.g. the evaluations of a training run.

    Attributes:
        name: "local" or "ray".
        workers: jobs run at once (for a Ray cluster: its CPUs, known once connected).
        retries: re-runs of a job whose worker process died.
        lost_workers: worker deaths seen so far (each retried its jobs).
    """

    name: str = ""

    def __init__(self, workers: int = 1, retries: int = DEFAULT_RETRIES) -> None:
        if workers < 1:
            raise ValueError(f"workers must be ≥ 1, got {workers}")
        if retries < 0:
            raise ValueError(f"retries must be ≥ 0, got {retries}")
        self.workers = workers
        self.retries = retries
        self.lost_workers = 0

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def describe(self) -> str:
        """E.g. "2 local processes" or "Ray (local instance, 2 CPUs)"."""
        return f"{self.workers} {self.name} workers"

    @abstractmethod
    def map(
        self,
        work: Work,
        jobs: Sequence[Any],
        on_result: Callable[[Any], None] | None = None,
        meanwhile: Iterator[Any] | None = None,
    ) -> list[Any]:
        """Run ``jobs``; return their results in the order of ``jobs``.

        Args:
            work: what each job does.
            jobs: the jobs (picklable).
            on_result: called in this process with each result as it arrives (any order), e.g. to
                advance a progress bar or save what is finished.
            meanwhile: steps of other work for this process while the jobs run (see the module
                docstring); exhausted before ``map`` returns.

        Raises:
            KeyboardInterrupt: with ``partial``, the results finished so far, in job order.
            BackendError: a job whose worker process died more than ``retries`` times.
        """

    def stream(self, work: Work) -> Stream:
        """Jobs of ``work`` submitted ahead of the call that waits for them (:class:`Stream`).

        This one runs a batch's jobs only when it is gathered (one :meth:`map` per gather); a
        :class:`LocalBackend` on several processes starts them as soon as they are submitted.
        """
        return _MapStream(self, work)


class Stream(ABC):
    """Batches of one :class:`Work`'s jobs: :meth:`submit` a batch, later :meth:`gather` it.

    Work submitted may run while earlier batches are gathered, so that workers need not wait
    for the caller between batches (training rounds whose jobs are known before the round
    before has finished). Every job's result depends on the job alone, as with :meth:`Backend.map`.
    """

    @abstractmethod
    def submit(self, jobs: Sequence[Any], on_result: Callable[[Any], None] | None = None) -> list[int]:
        """Queue ``jobs`` (after those submitted before); return their keys for :meth:`gather`.
        ``on_result`` is called with each result in this process: as it arrives, in whichever
        gather that is (a stream that runs a batch when gathered: once the batch is in)."""

    @abstractmethod
    def gather(self, keys: Sequence[int], meanwhile: Iterator[Any] | None = None) -> list[Any]:
        """Wait for the jobs ``keys`` and return their results in that order; run ``meanwhile``
        (this process's other work, which may :meth:`submit` more) to its end first or beside.

        Raises:
            KeyboardInterrupt: with ``partial``, the results of ``keys`` finished so far.
            BackendError: a job whose worker process died more than ``retries`` times.
        """

    def close(self) -> None:  # noqa: B027 - nothing to give back by default
        """Stop what runs and give the workers back."""


class _MapStream(Stream):
    """A stream that runs a batch when it is gathered, as one :meth:`Backend.map` of its jobs."""

    def __init__(self, backend: Backend, work: Work) -> None:
        self._backend, self._work = backend, work
        self._jobs: dict[int, tuple[Any, Callable[[Any], None] | None]] = {}
        self._next = 0

    def submit(self, jobs: Sequence[Any], on_result: Callable[[Any], None] | None = None) -> list[int]:
        keys = list(range(self._next, self._next + len(jobs)))
        self._next += len(jobs)
        self._jobs.update({k: (job, on_result) for k, job in zip(keys, jobs, strict=True)})
        return keys

    def gather(self, keys: Sequence[int], meanwhile: Iterator[Any] | None = None) -> list[Any]:
        _check_keys(keys, self._jobs)
        batch = [self._jobs.pop(k) for k in keys]
        results = self._backend.map(self._work, [job for job, _ in batch], meanwhile=meanwhile)
        for (_, on_result), result in zip(batch, results, strict=True):
            if on_result is not None:  # here: once the batch is in
                on_result(result)
        return results


def _check_keys(keys: Sequence[int], known: Any) -> None:
    unknown = [k for k in keys if k not in known]
    if unknown:
        raise ValueError(f"gather: keys {unknown} were never submitted or were gathered already")


def _drain(steps: Iterator[Any] | None) -> None:
    for _ in steps or ():
        pass


def _interrupted(exc: KeyboardInterrupt, done: dict[int, Any]) -> KeyboardInterrupt:
    exc.partial = [done[k] for k in sorted(done)]  # type: ignore[attr-defined]
    return exc


def _gave_up(work: Work, k: int, times: int) -> WorkerLost:
    return WorkerLost(
        f"{work.label} {k}: its worker process died {times} times; giving up "
        "(out of memory? see the worker's log)"
    )


# ------------------------------------------------------------------------------------ local
_STATE: dict[str, Any] = {}
_END = object()
_NOT_SET = object()


def _setup_worker(work: Work) -> Any:
    """``work.setup`` in a worker process, then one core for torch in it (torch would use them all;
    one thread is also what ``train`` uses, so Q-values match bit for bit)."""
    state = work.setup(*work.args)
    torch = sys.modules.get("torch")  # imported by the setup if the jobs need it
    if torch is not None:
        torch.set_num_threads(1)
    return state


def _pool_init(work: Work) -> None:
    # Ctrl-C reaches the whole process group; only the parent decides what to do with it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _STATE["work"] = work
    _STATE["state"] = _setup_worker(work)


def _pool_run(job: Any) -> Any:
    return _STATE["work"].run(_STATE["state"], job)


def _kill_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now, its running jobs included (``shutdown`` alone waits for them)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(Exception):
            p.kill()
    for p in procs:
        with contextlib.suppress(Exception):
            p.join(timeout=5)


class _OwnSlot:
    """This process as one of a :class:`LocalBackend`'s workers (a :class:`Work` with ``steps``):
    the work's state, set up here on first use, and the job it is running, a piece per call."""

    def __init__(self, work: Work) -> None:
        self._work = work
        self._state: Any = _NOT_SET
        self._job: tuple[int, Iterator[Any]] | None = None

    @property
    def busy(self) -> bool:
        return self._job is not None

    def start(self, k: int, job: Any) -> None:
        if self._state is _NOT_SET:
            self._state = self._work.setup(*self._work.args)
        assert self._work.steps is not None
        self._job = (k, iter(self._work.steps(self._state, job)))

    def step(self) -> tuple[int, Any] | None:
        """A piece of the job in hand; ``(k, result)`` once it is done."""
        assert self._job is not None
        k, steps = self._job
        try:
            next(steps)
        except StopIteration as stop:
            self._job = None
            return k, stop.value
        except BaseException:
            self._job = None
            raise
        return None

    def close(self) -> None:
        """Stop the job in hand; close the state."""
        if self._job is not None:
            close = getattr(self._job[1], "close", None)
            if callable(close):
                close()
            self._job = None
        if self._state is not _NOT_SET:
            _close(self._state)
            self._state = _NOT_SET


class _PoolStream(Stream):
    """A :class:`LocalBackend`'s stream on a process pool (and this process, for a stepped work).

    Jobs go to the pool's processes in the order submitted, at most one per process in flight (so
    that when the pool breaks, the jobs lost are exactly those that were running); they are
    dispatched whenever this stream gets control: in :meth:`submit` and in every :meth:`gather`,
    between the steps of its ``meanwhile`` and of the job this process runs.
    """

    def __init__(self, backend: LocalBackend, work: Work) -> None:
        self._backend, self._work = backend, work
        self._slots = backend._slots(work)
        self._pool: ProcessPoolExecutor | None = None
        self._own = _OwnSlot(work) if work.steps is not None else None
        self._jobs: dict[int, Any] = {}
        self._callbacks: dict[int, Callable[[Any], None]] = {}
        self._pending: deque[int] = deque()
        self._running: dict[Future[Any], int] = {}
        self._done: dict[int, Any] = {}
        self._deaths: dict[int, int] = {}
        self._next = 0
        self.failed = False  # a job, the other work or Ctrl-C raised: closed, not to be kept
        self.closed = False

    def submit(self, jobs: Sequence[Any], on_result: Callable[[Any], None] | None = None) -> list[int]:
        keys = list(range(self._next, self._next + len(jobs)))
        self._next += len(jobs)
        for k, job in zip(keys, jobs, strict=True):
            self._jobs[k] = job
            if on_result is not None:
                self._callbacks[k] = on_result
        self._pending.extend(keys)
        self._guarded(self._dispatch)
        return keys

    def gather(self, keys: Sequence[int], meanwhile: Iterator[Any] | None = None) -> list[Any]:
        want = list(keys)
        _check_keys(want, self._jobs.keys() | self._done.keys())
        try:
            self._guarded(lambda: self._run(want, meanwhile))
        except KeyboardInterrupt as exc:
            raise _interrupted(exc, {k: self._done[k] for k in want if k in self._done}) from None
        return [self._done.pop(k) for k in want]

    def close(self) -> None:
        self.closed = True
        if self._pool is not None:
            pool, self._pool = self._pool, None
            if self._running or self.failed:
                _kill_pool(pool)
            else:
                pool.shutdown(wait=True)  # idle workers: let them exit on their own
        self._running.clear()
        if self._own is not None:
            self._own.close()

    # ------------------------------------------------------------------ internals
    def _guarded(self, what: Callable[[], None]) -> None:
        """Run ``what``; on any exception (a job's, the other work's, Ctrl-C) the stream is done."""
        try:
            what()
        except BaseException:
            self.failed = True
            self.close()
            raise

    def _dispatch(self) -> None:
        while self._pending and len(self._running) < self._slots:
            if self._pool is None:
                self._pool = self._backend._new_pool(self._work, self._slots)
            k = self._pending.popleft()
            self._running[self._pool.submit(_pool_run, self._jobs[k])] = k

    def _finish(self, k: int, result: Any) -> None:
        del self._jobs[k]
        self._done[k] = result
        cb = self._callbacks.pop(k, None)
        if cb is not None:
            cb(result)

    def _collect(self, finished: set[Future[Any]]) -> None:
        broken = False
        for fut in finished:
            if isinstance(fut.exception(), BrokenProcessPool):
                broken = True
                continue
            self._finish(self._running.pop(fut), fut.result())  # a job's own exception propagates
        if broken:
            self._backend.lost_workers += 1
            lost = sorted(self._running.values())
            for k in lost:
                self._deaths[k] = self._deaths.get(k, 0) + 1
                if self._deaths[k] > self._backend.retries:
                    raise _gave_up(self._work, k, self._deaths[k])
            self._pending.extendleft(reversed(lost))
            self._running.clear()
            assert self._pool is not None
            pool, self._pool = self._pool, None
            _kill_pool(pool)

    def _run(self, want: list[int], meanwhile: Iterator[Any] | None) -> None:
        steps = meanwhile  # None once exhausted
        own = self._own
        while steps is not None or any(k not in self._done for k in want):
            self._dispatch()
            if steps is not None:  # a step of this process's other work, then a look
                if next(steps, _END) is _END:
                    steps = None
                self._collect({f for f in self._running if f.done()})
            elif own is not None and (own.busy or self._pending):  # a piece of a job here
                if not own.busy:
                    k = self._pending.popleft()
                    own.start(k, self._jobs[k])
                result = own.step()
                if result is not None:
                    self._finish(*result)
                self._collect({f for f in self._running if f.done()})
            else:
                assert self._running, "a job to wait for is neither pending, running nor here"
                finished, _ = wait(self._running, return_when=FIRST_COMPLETED)
                self._collect(finished)
        self._dispatch()  # what was submitted meanwhile starts now, not at the next gather


class LocalBackend(Backend):
    """``workers`` processes on this machine (``spawn``; 1: in this process, no pool).

    For a :class:`Work` with ``steps``, this process is one of the ``workers``: a pool of
    ``workers − 1`` processes, and this process runs jobs too, a piece at a time, between its other
    work (the learner's steps of a training run) and its looks at the pool.
    """

    name = "local"

    def __init__(self, workers: int = 1, retries: int = DEFAULT_RETRIES) -> None:
        super().__init__(workers, retries)
        #: while used as a context manager: each Work's stream (its worker pool, and this process's
        #: state of a stepped work), kept across map calls (rounds of training actors would
        #: otherwise pay the spawn and the env build every round)
        self._kept: dict[Work, _PoolStream] | None = None

    def __enter__(self) -> LocalBackend:
        self._kept = {}
        return self

    def __exit__(self, *exc: object) -> None:
        kept, self._kept = self._kept or {}, None
        for stream in kept.values():
            stream.close()

    def describe(self) -> str:
        return "this process" if self.workers == 1 else f"{self.workers} local processes"

    def _slots(self, work: Work) -> int:
        """Processes of ``work``'s pool: ``workers``, less this process for a stepped work."""
        return self.workers - 1 if work.steps is not None else self.workers

    def _new_pool(self, work: Work, slots: int) -> ProcessPoolExecutor:
        import multiprocessing as mp

        return ProcessPoolExecutor(
            max_workers=slots, mp_context=mp.get_context("spawn"), initializer=_pool_init, initargs=(work,)
        )

    def stream(self, work: Work) -> Stream:
        """Inside a ``with`` block on several processes: the Work's one stream, whose jobs start
        when submitted (its pool and this process's state kept across calls; the two most recently
        used Works keep theirs). Otherwise :meth:`Backend.stream`'s (a batch runs when gathered)."""
        if self.workers <= 1 or self._kept is None or not _hashable(work):
            return _MapStream(self, work)  # outside a with block: nothing may outlive the call
        stream = self._kept.pop(work, None)
        if stream is None or stream.closed:
            stream = _PoolStream(self, work)
        self._kept[work] = stream  # the most recently used last
        while len(self._kept) > KEPT_POOLS:  # a Work seen once (its args changed) must not pile up
            self._kept.pop(next(iter(self._kept))).close()
        return stream

    def _forget(self, work: Work, stream: Stream) -> None:
        if self._kept is not None and _hashable(work) and self._kept.get(work) is stream:
            del self._kept[work]

    def map(
        self,
        work: Work,
        jobs: Sequence[Any],
        on_result: Callable[[Any], None] | None = None,
        meanwhile: Iterator[Any] | None = None,
    ) -> list[Any]:
        # one process, or one job and no kept pool (not worth starting one): in this process
        if self.workers <= 1 or (len(jobs) <= 1 and self._kept is None):
            done: dict[int, Any] = {}
            try:
                _drain(meanwhile)  # one process: the other work first, then the jobs (no overlap)
                self._in_process(work, jobs, done, on_result)
            except KeyboardInterrupt as exc:
                raise _interrupted(exc, done) from None
            return [done[k] for k in range(len(jobs))]
        kept = self._kept is not None and _hashable(work)
        stream = self.stream(work) if kept else _PoolStream(self, work)
        assert isinstance(stream, _PoolStream)
        try:
            return stream.gather(stream.submit(jobs, on_result), meanwhile)
        finally:
            if stream.failed:
                self._forget(work, stream)
            elif not kept:
                stream.close()

    @staticmethod
    def _in_process(
        work: Work, jobs: Sequence[Any], done: dict[int, Any], on_result: Callable[[Any], None] | None
    ) -> None:
        state = work.setup(*work.args)
        try:
            for k, job in enumerate(jobs):
                done[k] = work.run(state, job)
                if on_result is not None:
                    on_result(done[k])
        finally:
            _close(state)


# -------------------------------------------------------------------------------------- ray
def import_ray() -> Any:
    """The ``ray`` module.

    Raises:
        BackendError: Ray is not installed (the message says how to install it).
    """
    try:
        import ray
    except ImportError:
        raise BackendError(f"--backend ray needs Ray, which is not installed: {RAY_INSTALL_HINT}") from None
    return ray


_RAY_STATE: dict[str, Any] = {"token": None, "state": None}


def _ray_run(work: Work, token: str, job: Any) -> Any:
    """A Ray task: set ``work`` up once per worker process (per ``token``), then run ``job``."""
    if _RAY_STATE["token"] != token:
        old, _RAY_STATE["state"], _RAY_STATE["token"] = _RAY_STATE["state"], None, None
        if old is not None:
            _close(old)
        _RAY_STATE["state"] = _setup_worker(work)
        _RAY_STATE["token"] = token
    return work.run(_RAY_STATE["state"], job)


class RayBackend(Backend):
    """Ray tasks, one CPU each.

    :param address: a running cluster to join (``"auto"``, or ``HOST:PORT``); None starts a local
        Ray instance with ``workers`` CPUs (and stops it when done).
    :param workers: CPUs of the local instance (ignored with ``address``: the cluster's CPUs count).
    :param retries: re-runs of a task whose worker process died.

    Raises:
        BackendError: Ray is not installed.
    """

    name = "ray"

    def __init__(self, address: str | None = None, workers: int = 1, retries: int = DEFAULT_RETRIES) -> None:
        super().__init__(workers, retries)
        self.address = address
        self._ray = import_ray()
        self._depth = 0
        self._started = False
        #: while entered: each (hashable) Work's object ref and token, so that the workers keep the
        #: state they set up across map calls (the rounds of training actors)
        self._kept: dict[Work, tuple[Any, str]] = {}

    def describe(self) -> str:
        if self.address is None:
            return f"Ray (local instance, {self.workers} CPUs)"
        return f"Ray cluster at {self.address} ({self.workers} CPUs)"

    def __enter__(self) -> RayBackend:
        ray = self._ray
        if self._depth == 0 and not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": "warning"}
            if self.address is None:
                kwargs["num_cpus"] = self.workers
            else:
                kwargs["address"] = self.address
            if self.address is not None:
                self._check_reachable(self.address)
            try:
                ray.init(**kwargs)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
                raise BackendError(
                    f"--ray-address {self.address}: cannot join a Ray cluster ({first})"
                ) from None
            self._started = True
        if self.address is not None:
            self.workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._depth += 1
        return self

    @staticmethod
    def _check_reachable(address: str) -> None:
        """Refuse a ``HOST:PORT`` nothing listens on (``ray.init`` would retry it for minutes)."""
        host, sep, port = address.rpartition(":")
        if not sep or not port.isdigit() or "://" in address:
            return  # "auto", a ray:// client address …: left to Ray
        try:
            socket.create_connection((host, int(port)), timeout=5).close()
        except OSError as exc:
            why = exc.strerror or type(exc).__name__
            raise BackendError(f"--ray-address {address}: no Ray head answers there ({why})") from None

    def __exit__(self, *exc: object) -> None:
        self._depth -= 1
        if self._depth == 0:
            self._kept = {}
        if self._depth == 0 and self._started:
            self._ray.shutdown()
            self._started = False

    def map(
        self,
        work: Work,
        jobs: Sequence[Any],
        on_result: Callable[[Any], None] | None = None,
        meanwhile: Iterator[Any] | None = None,
    ) -> list[Any]:
        with self:
            return self._map(work, jobs, on_result, meanwhile)

    def _map(
        self,
        work: Work,
        jobs: Sequence[Any],
        on_result: Callable[[Any], None] | None,
        meanwhile: Iterator[Any] | None,
    ) -> list[Any]:
        ray = self._ray
        done: dict[int, Any] = {}
        if not jobs:
            _drain(meanwhile)
            return []
        task = ray.remote(num_cpus=1, max_retries=self.retries)(_ray_run)
        kept = self._kept.get(work) if self._depth > 1 and _hashable(work) else None
        work_ref, token = kept or (ray.put(work), uuid.uuid4().hex)
        if self._depth > 1 and _hashable(work):  # entered by the caller too (map enters once itself)
            self._kept[work] = (work_ref, token)
        refs = {task.remote(work_ref, token, job): k for k, job in enumerate(jobs)}
        try:
            _drain(meanwhile)  # every job is with Ray's scheduler already
            while refs:
                ready, _ = ray.wait(list(refs), num_returns=1)
                for ref in ready:
                    k = refs.pop(ref)
                    try:
                        done[k] = ray.get(ref)
                    except ray.exceptions.WorkerCrashedError:
                        raise _gave_up(work, k, self.retries + 1) from None
                    except ray.exceptions.RayTaskError as exc:
                        raise exc.as_instanceof_cause() from None
                    if on_result is not None:
                        on_result(done[k])
        except KeyboardInterrupt as exc:
            for ref in refs:
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)
            raise _interrupted(exc, done) from None
        except BaseException:
            for ref in refs:
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)
            raise
        return [done[k] for k in range(len(jobs))]


# ---------------------------------------------------------------------------------- choosing
def make_backend(
    name: str, workers: int | None = None, address: str | None = None, retries: int = DEFAULT_RETRIES
) -> Backend:
    """The backend ``name`` ("local" or "ray") with ``workers`` (default: this process's CPUs).

    Raises:
        ValueError: an unknown name, or an address for the local backend (one line).
        BackendError: ``ray`` without Ray installed.
    """
    n = default_workers() if workers is None else workers
    if name == "local":
        if address is not None:
            raise ValueError("--ray-address needs --backend ray")
        return LocalBackend(n, retries)
    if name == "ray":
        return RayBackend(address, n, retries)
    raise ValueError(f"--backend {name!r}: use one of {', '.join(BACKENDS)}")


def as_backend(workers: int | Backend) -> Backend:
    """A backend as given, or a worker count as the local process pool."""
    return workers if isinstance(workers, Backend) else LocalBackend(max(1, int(workers)))
