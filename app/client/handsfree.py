"""``HandsFree``: a script's handle on a running app, over its HTTP API.

    with HandsFree("http://127.0.0.1:8081") as hf:      # takes control, keeps the lease
        hf.enable()
        with hf.record("pick the cube"):
            for state in hf.states(rate_hz=10, count=20):
                print(state.gesture, state.end_to_end_ms)

Control is one seat (a viewer or one script); while this client holds it, a background
thread renews the lease and, when it is lost anyway (the app released it, the server went
away), says so on stderr (or through ``on_lost``) and every later call that needs control
raises :class:`ControlLostError` with the reason, without sending anything.
"""

from __future__ import annotations

import sys
import time
import urllib.parse
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from app.client.errors import (
    ControlHeldError,
    ControlLostError,
    EStopLatchedError,
    FrameRejectedError,
    NotInControlError,
    RecordingError,
    ServerUnreachableError,
)
from app.client.lease import LeaseKeeper
from app.client.results import FrameResult, RecordStatus, Settings, State
from app.client.transport import Transport, raise_for
from app.errors import ConfigError

DEFAULT_URL = "http://127.0.0.1:8081"
"""``handsfree serve``'s API on this machine (page port 8080 + 1)."""

ESTOP_PORT_TIMEOUT_S = 2.0
"""Longest wait for the e-stop port's answer before :meth:`HandsFree.estop` tries the API
port [s]."""

_CONTROLLED = {403: NotInControlError}


def next_port_url(url: str) -> str:
    """``url`` with its port + 1: where ``handsfree serve`` puts the e-stop port by default
    (the page's port + 2)."""
    parts = urllib.parse.urlsplit(url)
    try:
        port = parts.port
    except ValueError:
        port = None
    if port is None:
        raise ConfigError(f"the server URL must name its port (http://HOST:PORT), got {url!r}")
    host = parts.hostname or ""
    host = f"[{host}]" if ":" in host else host
    return f"{parts.scheme}://{host}:{port + 1}"


def _warn(reason: str) -> None:
    print(f"handsfree client: control lost: {reason}", file=sys.stderr, flush=True)


class HandsFree:
    """A client of the app at ``url`` (its API port).

    key: the launch key when the app listens beyond this machine.
    take_control: whether ``with HandsFree(...)`` takes control on entry (released on exit).
    on_lost: called once with the reason when held control is lost (default: a line on
        stderr), on the lease thread or on the thread whose request learnt it first.
    timeout_s: per request [s].
    estop_url: the e-stop port (``handsfree serve --estop-port``), which :meth:`estop`
        tries first; default: ``url``'s port + 1, trusted only when its answer names
        ``url``'s port as its app's API port.
    """

    def __init__(self, url: str = DEFAULT_URL, key: str | None = None,
                 take_control: bool = True, on_lost: Callable[[str], None] = _warn,
                 timeout_s: float = 5.0, estop_url: str | None = None) -> None:
        self._http = Transport(url, key, timeout_s)
        self._estop_http = Transport(estop_url or next_port_url(url), key,
                                     min(timeout_s, ESTOP_PORT_TIMEOUT_S))
        self._estop_port_guessed = estop_url is None
        self._take_on_enter = take_control
        self._on_lost = on_lost
        self._lease: LeaseKeeper | None = None

    # -- control -------------------------------------------------------------------------
    def __enter__(self) -> HandsFree:
        if self._take_on_enter:
            self.take_control()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def take_control(self) -> float:
        """Take control; returns the lease [s] the background thread keeps renewing.
        Raises ControlHeldError when a viewer or another client holds it."""
        if self._lease is not None and self._lease.lost is None:
            return self._lease.lease_s
        status, body = self._http.request("POST", "/api/control", body={})
        raise_for(status, body, "take control", {409: ControlHeldError})
        self._lease = LeaseKeeper(self._http, str(body["token"]), float(body["lease_s"]),
                                  self._on_lost)
        return self._lease.lease_s

    def release_control(self) -> None:
        """Give control back (nothing to do when not held, or already lost)."""
        lease, self._lease = self._lease, None
        if lease is None:
            return
        lease.stop()
        if lease.lost is None:
            status, body = self._http.request("DELETE", "/api/control", token=lease.token)
            if status != 200 and status != 403:
                raise_for(status, body, "release control")

    @property
    def in_control(self) -> bool:
        """Whether this client holds control (as far as the last renewal knows)."""
        return self._lease is not None and self._lease.lost is None

    @property
    def lost_reason(self) -> str | None:
        """Why held control was lost, or None."""
        return None if self._lease is None else self._lease.lost

    def close(self) -> None:
        """Release control if held; the client may still read state afterwards."""
        self.release_control()

    def _token(self) -> str:
        """The token for a request that needs control; raises at once when not held."""
        if self._lease is None:
            raise NotInControlError("this needs control: use 'with HandsFree(...)' or call "
                                    "take_control() first")
        if self._lease.lost is not None:
            raise ControlLostError(self._lease.lost)
        return self._lease.token

    def _controlled(self, method: str, path: str, body: object, what: str,
                    by_status: dict | None = None) -> dict[str, Any]:
        token = self._token()
        status, answer = self._http.request(method, path, body=body, token=token)
        try:
            raise_for(status, answer, what, {**_CONTROLLED, **(by_status or {})})
        except ControlLostError as exc:
            if self._lease is not None:
                self._lease.mark_lost(exc.reason)
            raise
        return answer

    # -- reading -------------------------------------------------------------------------
    def health(self) -> dict[str, Any]:
        """``GET /api/health``: worker running, source, errors, the page's URL."""
        status, body = self._http.request("GET", "/api/health")
        raise_for(status, body, "health")
        return body

    def state(self) -> State:
        """The newest snapshot (anyone may read it)."""
        token = self._lease.token if self.in_control and self._lease else None
        status, body = self._http.request("GET", "/api/state", token=token)
        raise_for(status, body, "read the state")
        return State.from_json(body)

    def states(self, rate_hz: float = 10.0, count: int | None = None,
               new_only: bool = True) -> Iterator[State]:
        """Snapshots at up to ``rate_hz`` [1/s], ``count`` of them (None: forever).
        new_only: skip a snapshot already yielded (the app processed no frame since), so
        a stalled app yields nothing until it processes frames again."""
        if not rate_hz > 0:
            raise ConfigError(f"rate_hz must be > 0 [1/s], got {rate_hz}")
        period, last_seq, given = 1.0 / rate_hz, None, 0
        next_t = time.monotonic()
        while count is None or given < count:
            state = self.state()
            if not new_only or state.seq != last_seq:
                last_seq, given = state.seq, given + 1
                yield state
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))

    # -- commands ------------------------------------------------------------------------
    def command(self, **keys: Any) -> Settings:
        """``POST /api/command`` with ``keys`` (mode, frames_to_pick, scale, enable, estop,
        reset, home); returns the settings afterwards."""
        answer = self._controlled("POST", "/api/command", keys, "command "
                                  + ", ".join(sorted(keys)), {409: EStopLatchedError})
        return Settings.from_json(answer["settings"])

    def enable(self, on: bool = True) -> Settings:
        """The deadman: the robot follows the hand only while enabled (and controlled).
        Raises EStopLatchedError while the e-stop is latched."""
        return self.command(enable=bool(on))

    def disable(self) -> Settings:
        return self.command(enable=False)

    def estop(self) -> Settings:
        """Latch the e-stop (allowed with or without control; never refused for that).

        First ``POST /api/estop`` on the e-stop port, served by a process of its own that a
        connection flood cannot delay; when that port gives no confirmed answer, ``POST
        /api/command {"estop": true}`` on the API port."""
        token = self._lease.token if self.in_control and self._lease else None
        try:
            status, body = self._estop_http.request("POST", "/api/estop",
                                                    body={"estop": True}, token=token)
        except ServerUnreachableError:
            status, body = 0, {}
        # a guessed port must name our API's port: another app there is not ours to stop
        ours = not self._estop_port_guessed or \
            body.get("api_port") == urllib.parse.urlsplit(self._http.base_url).port
        if status == 200 and body.get("estop") is True and "settings" in body and ours:
            return Settings.from_json(body["settings"])
        status, body = self._http.request("POST", "/api/command", body={"estop": True},
                                          token=token)
        raise_for(status, body, "e-stop")
        return Settings.from_json(body["settings"])

    def reset(self) -> Settings:
        """Release the e-stop; the robot holds until enable() and a fresh open hand."""
        return self.command(reset=True)

    def home(self) -> Settings:
        return self.command(home=True)

    # -- recording -----------------------------------------------------------------------
    def record_status(self) -> RecordStatus:
        status, body = self._http.request("GET", "/api/record")
        raise_for(status, body, "read the recording status")
        return RecordStatus.from_json(body)

    def _record(self, action: str, task: str | None = None) -> RecordStatus:
        body: dict[str, Any] = {"action": action}
        if task is not None:
            body["task"] = task
        answer = self._controlled("POST", "/api/record", body, f"{action} recording",
                                  {409: RecordingError})
        return RecordStatus.from_json(answer)

    def start_recording(self, task: str) -> RecordStatus:
        return self._record("start", task)

    def stop_recording(self) -> RecordStatus:
        """End the episode and save it."""
        return self._record("stop")

    def discard_recording(self) -> RecordStatus:
        """End the episode and leave no trace of it."""
        return self._record("discard")

    @contextmanager
    def record(self, task: str) -> Iterator[RecordStatus]:
        """An episode of ``task`` for the ``with`` block: saved when the block ends,
        discarded when it raises (a failed take is not kept)."""
        started = self.start_recording(task)
        try:
            yield started
        except BaseException:
            if self.in_control:
                self.discard_recording()
            raise
        self.stop_recording()

    # -- frames --------------------------------------------------------------------------
    def push_frame(self, jpeg: bytes) -> FrameResult:
        """One camera frame for an app reading pushed frames (``--source browser``)."""
        if not isinstance(jpeg, (bytes, bytearray)):
            raise TypeError(f"push_frame takes the JPEG file's bytes, got {type(jpeg).__name__}")
        status, body = self._http.request("POST", "/api/frame", jpeg=bytes(jpeg))
        raise_for(status, body, "push a frame", {409: FrameRejectedError})
        return FrameResult(accepted=bool(body["accepted"]), frames=int(body["frames"]),
                           dropped=int(body["dropped"]))
