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

    def __init__(self, backend: LocalBackend, work: Work) -> None:
        self._backend, self._work = backend, work
        self._state: Any = _NOT_SET
        self._job: tuple[int, Iterator[Any]] | None = None

    @property
    def busy(self) -> bool:
        return self._job is not None

    def start(self, k: int, job: Any) -> None:
        if self._state is _NOT_SET:
            self._state = self._backend._own_state(self._work)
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
        return None

    def close(self) -> None:
        """Stop the job in hand (an exception or Ctrl-C elsewhere); give the state back."""
        if self._job is not None:
            close = getattr(self._job[1], "close", None)
            if callable(close):
                close()
            self._job = None
        if self._state is not _NOT_SET:
            self._backend._own_done(self._work, self._state)
            self._state = _NOT_SET


class LocalBackend(Backend):
    """``workers`` processes on this machine (``spawn``; 1: in this process, no pool).

    For a :class:`Work` with ``steps``, this process is one of the ``workers``: a pool of
    ``workers − 1`` processes, and this process runs jobs too, a piece at a time, between its other
    work (the learner's steps of a training run) and its looks at the pool.
    """

    name = "local"

    def __init__(self, workers: int = 1, retries: int = DEFAULT_RETRIES) -> None:
        super().__init__(workers, retries)
        #: while used as a context manager: the worker pool of each Work, kept across map calls
        #: (rounds of training actors would otherwise pay the spawn and the env build every round)
        self._kept: dict[Work, ProcessPoolExecutor] | None = None
        #: while used as a context manager: this process's state of each Work with ``steps``
        self._own: dict[Work, Any] | None = None

    def __enter__(self) -> LocalBackend:
        self._kept = {}
        self._own = {}
        return self

    def __exit__(self, *exc: object) -> None:
        kept, self._kept = self._kept or {}, None
        own, self._own = self._own or {}, None
        for pool in kept.values():
            pool.shutdown(wait=True)
        for state in own.values():
            _close(state)

    def describe(self) -> str:
        return "this process" if self.workers == 1 else f"{self.workers} local processes"

    def _slots(self, work: Work) -> int:
        """Processes of ``work``'s pool: ``workers``, less this process for a stepped work."""
        return self.workers - 1 if work.steps is not None else self.workers

    def _own_state(self, work: Work) -> Any:
        """This process's state of ``work``: the kept one, or a new one."""
        if self._own is not None and _hashable(work) and work in self._own:
            return self._own.pop(work)
        return work.setup(*work.args)

    def _own_done(self, work: Work, state: Any) -> None:
        if self._own is not None and _hashable(work):
            self._own[work] = state  # the next map of this work in the context reuses it
            while len(self._own) > KEPT_POOLS:
                _close(self._own.pop(next(iter(self._own))))
        else:
            _close(state)

    def _new_pool(self, work: Work, slots: int) -> ProcessPoolExecutor:
        import multiprocessing as mp

        return ProcessPoolExecutor(
            max_workers=slots, mp_context=mp.get_context("spawn"), initializer=_pool_init, initargs=(work,)
        )

    def _take_pool(self, work: Work, slots: int) -> tuple[ProcessPoolExecutor, int]:
        """A pool for ``work``: the kept one (all its slots) or a new one of ``slots``."""
        if self._kept is None or not _hashable(work):
            return self._new_pool(work, slots), slots
        pool = self._kept.pop(work, None)
        return (pool or self._new_pool(work, self._slots(work))), self._slots(work)

    def _give_back(self, work: Work, pool: ProcessPoolExecutor, clean: bool) -> None:
        if not clean:
            _kill_pool(pool)
        elif self._kept is not None and _hashable(work):
            self._kept[work] = pool  # idle workers, their state set up: the next map reuses them
            while len(self._kept) > KEPT_POOLS:  # a Work seen once (its args changed) must not pile up
                oldest = next(iter(self._kept))
                self._kept.pop(oldest).shutdown(wait=True)
        else:
            pool.shutdown(wait=True)  # the workers are idle: let them exit on their own

    def map(
        self,
        work: Work,
        jobs: Sequence[Any],
        on_result: Callable[[Any], None] | None = None,
        meanwhile: Iterator[Any] | None = None,
    ) -> list[Any]:
        done: dict[int, Any] = {}
        try:
            # one job and no kept pool: not worth starting one
            if self.workers <= 1 or (len(jobs) <= 1 and self._kept is None):
                _drain(meanwhile)  # one process: the other work first, then the jobs (no overlap)
                self._in_process(work, jobs, done, on_result)
            else:
                self._pool(work, jobs, done, on_result, meanwhile)
        except KeyboardInterrupt as exc:
            raise _interrupted(exc, done) from None
        return [done[k] for k in range(len(jobs))]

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

    def _pool(
        self,
        work: Work,
        jobs: Sequence[Any],
        done: dict[int, Any],
        on_result: Callable[[Any], None] | None,
        meanwhile: Iterator[Any] | None = None,
    ) -> None:
        steps = meanwhile  # None once exhausted
        own = _OwnSlot(self, work) if work.steps is not None else None
        pending = deque(range(len(jobs)))
        deaths = [0] * len(jobs)

        def finish(k: int, result: Any) -> None:
            done[k] = result
            if on_result is not None:
                on_result(result)

        try:
            while pending or (own is not None and own.busy):
                pool, slots = self._take_pool(work, min(self._slots(work), len(jobs)))
                running: dict[Future[Any], int] = {}
                clean = False
                try:
                    broken = False
                    # At most one job per worker in flight: when the pool breaks, the jobs lost are
                    # exactly those that were running.
                    while (pending or running or (own is not None and own.busy)) and not broken:
                        while pending and len(running) < slots:
                            k = pending.popleft()
                            running[pool.submit(_pool_run, jobs[k])] = k
                        if steps is not None:  # a step of this process's own work, then a look
                            if next(steps, _END) is _END:
                                steps = None
                            finished = {f for f in running if f.done()}
                        elif own is not None and (own.busy or pending):  # a piece of a job here
                            if not own.busy:
                                k = pending.popleft()
                                own.start(k, jobs[k])
                            result = own.step()
                            if result is not None:
                                finish(*result)
                            finished = {f for f in running if f.done()}
                        else:
                            finished, _ = wait(running, return_when=FIRST_COMPLETED)
                        for fut in finished:
                            if isinstance(fut.exception(), BrokenProcessPool):
                                broken = True
                                continue
                            k = running.pop(fut)
                            finish(k, fut.result())  # a job's own exception propagates
                    if broken:
                        self.lost_workers += 1
                        lost = sorted(running.values())
                        for k in lost:
                            deaths[k] += 1
                            if deaths[k] > self.retries:
                                raise _gave_up(work, k, deaths[k])
                        pending.extendleft(reversed(lost))
                    clean = not broken
                finally:
                    self._give_back(work, pool, clean)
        finally:
            if own is not None:
                own.close()
        _drain(steps)  # no jobs (or all of them done before it)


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
