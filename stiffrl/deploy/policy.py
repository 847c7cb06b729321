"""``--policy tcp://HOST:PORT``: the simulated cell as the robot's controller, asking a policy server.

Every agent step :class:`TcpPolicy` sends the observation and waits for the reply at most the
task's ``deploy.reply_deadline_ms`` (wall clock; default the agent period, the paper's 20 ms NN
budget). The simulation is paused while it waits, so simulated time, which runs at its own pace,
never enters the deadline: only the network and the server do, as on the robot, where the request
leaves at the start of the period and the reply must be back before the next one. A late reply
(the watchdog's ``late`` event) applies ``deploy.on_late_reply``; a lost connection (``lost``)
applies ``deploy.on_lost_connection`` and, with ``deploy.reconnect``, a reconnect is tried at each
later step. Each episode's summary gets ``watchdog_events``, ``watchdog_late`` and
``watchdog_lost``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

import numpy as np

from stiffrl.config import Task
from stiffrl.control.stiffness import action_set
from stiffrl.deploy import protocol as proto
from stiffrl.deploy.client import ClientError, DeadlineMissed, PolicyClient, ServerError

SCHEME = "tcp://"


def is_tcp_spec(spec: str) -> bool:
    """True for a ``tcp://HOST:PORT`` policy spec."""
    return spec.startswith(SCHEME)


def parse_tcp_spec(spec: str) -> tuple[str, int, Path | None]:
    """``tcp://HOST:PORT[?token_file=PATH]`` → (host, port, token file).

    Raises:
        ValueError: no host or port, a port outside 1 … 65535, or an unknown query key.
    """
    parts = urlsplit(spec)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme != "tcp" or not parts.hostname or port is None or not 0 < port < 65536:
        raise ValueError(f"{spec!r}: give tcp://HOST:PORT (e.g. tcp://127.0.0.1:7000)")
    query = parse_qs(parts.query, strict_parsing=False)
    unknown = set(query) - {"token_file"}
    if unknown or parts.path not in ("", "/"):
        raise ValueError(f"{spec!r}: the only option is ?token_file=PATH")
    token_file = Path(query["token_file"][0]) if "token_file" in query else None
    return parts.hostname, port, token_file


def check_welcome(task: Task, welcome: proto.Welcome, where: str) -> None:
    """The server's action set and agent period must be the task's (the indices mean the same K).

    Raises:
        ValueError: they differ (one line saying how).
    """
    names = task.action_names
    got = [a.name for a in welcome.actions]
    if got != names:
        raise ValueError(
            f"{where} serves actions {', '.join(got)}; task {task.name!r} has {', '.join(names)}"
        )
    for (name, k), spec in zip(action_set(task.stiffness), welcome.actions, strict=True):
        if not np.allclose(np.asarray(spec.k).reshape(6, 6), k.base, rtol=1e-12, atol=1e-9):
            raise ValueError(f"{where}: its {name} differs from task {task.name!r}'s")
        if tuple(tuple(t) for t in k.terms) != tuple(tuple(t) for t in spec.terms):
            raise ValueError(
                f"{where}: the time-varying terms of its {name} differ from task {task.name!r}'s"
            )
    if abs(welcome.agent_period_s - task.agent.period_ms * 1e-3) > 1e-9:
        raise ValueError(
            f"{where}: agent period {welcome.agent_period_s * 1e3:g} ms; task {task.name!r} has "
            f"{task.agent.period_ms:g} ms"
        )


class TcpPolicy:
    """A policy answered by ``stiffrl serve``, with the controller's watchdog.

    :param task: the task the episodes run (its action set must be the server's).
    :param spec: ``tcp://HOST:PORT[?token_file=PATH]``.

    Raises:
        ValueError: a bad spec, an unreachable server, an action set other than the task's, or
            a safe action the task does not have (one line).
    """

    def __init__(self, task: Task, spec: str) -> None:
        self.name = spec.split("?")[0]
        self.host, self.port, token_file = parse_tcp_spec(spec)
        self.token = b""
        if token_file is not None:
            try:
                self.token = token_file.read_bytes().strip()
            except OSError as exc:
                raise ValueError(f"{spec}: cannot read token_file {token_file} ({exc.strerror})") from None
        if task.method != "stiffness":
            raise ValueError(
                f"{spec}: a policy server chooses stiffness matrices; task {task.name!r} is "
                f"method {task.method}"
            )
        names = task.action_names
        dep = task.deploy
        if dep.safe_action not in names:
            raise ValueError(
                f"task {task.name!r} has no action {dep.safe_action!r} for the watchdog; "
                "set deploy.safe_action"
            )
        self.task = task
        self.safe = names.index(dep.safe_action)
        self.deadline_s = (dep.reply_deadline_ms or task.agent.period_ms) * 1e-3
        self.on_late, self.on_lost, self.reconnect = dep.on_late_reply, dep.on_lost_connection, dep.reconnect
        self.client: PolicyClient | None = None
        try:
            self._connect(timeout_s=5.0)
        except ClientError as exc:
            raise ValueError(str(exc)) from None
        self.last: int | None = None
        self.late = self.lost = 0

    def _connect(self, timeout_s: float) -> None:
        client = PolicyClient(self.host, self.port, self.token, timeout_s=timeout_s)
        try:
            check_welcome(self.task, client.welcome, self.name)
        except ValueError:
            client.close()
            raise
        self.client = client

    def close(self) -> None:
        """Close the connection."""
        if self.client is not None:
            self.client.close()
            self.client = None

    def __del__(self) -> None:
        self.close()

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: the watchdog's counts and the last K start afresh (``rng`` unused)."""
        del rng
        self.last = None
        self.late = self.lost = 0

    def _fallback(self, rule: str) -> int:
        return self.last if (rule == "keep_last" and self.last is not None) else self.safe

    def act(self, obs: np.ndarray, info: dict[str, Any] | None = None) -> int:
        """The server's action for ``obs``, or the watchdog's when the reply is late or the server gone."""
        del info
        if self.client is None and self.reconnect:
            try:
                self._connect(timeout_s=self.deadline_s)
            except (ClientError, ValueError):
                self.client = None
        if self.client is None:
            self.lost += 1
            action = self._fallback(self.on_lost)
        else:
            try:
                action = self.client.request(obs, timeout_s=self.deadline_s).action
                if not 0 <= action < len(self.task.action_names):
                    raise ClientError(f"{self.name} answered action {action}, outside the action set")
            except DeadlineMissed:
                self.late += 1
                action = self._fallback(self.on_late)
            except ServerError as exc:  # the server refused this request (e.g. a NaN state)
                if exc.code != proto.ErrorCode.BAD_STATE:
                    self.close()
                self.late += 1
                action = self._fallback(self.on_late)
            except ClientError:
                self.close()
                self.lost += 1
                action = self._fallback(self.on_lost)
        self.last = action
        return action

    def episode_summary(self) -> dict[str, int]:
        """This episode's watchdog events: late replies, steps without a server, and their sum."""
        return {
            "watchdog_events": self.late + self.lost,
            "watchdog_late": self.late,
            "watchdog_lost": self.lost,
        }
