"""One HTTP request to the Hands-Free API, its JSON answer, and the error it means.

Plain ``urllib`` (no dependency beyond the standard library): JSON bodies as
``application/json``, frames as ``image/jpeg``, the control token as ``Authorization:
Bearer``, the launch key as ``X-Handsfree-Key``.
"""

from __future__ import annotations

import json
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Mapping
from typing import Any

from app.client.errors import (
    BadRequestError,
    ClientError,
    ConflictError,
    ControlLostError,
    ForbiddenError,
    FrameRejectedError,
    ServerUnreachableError,
)
from app.errors import ConfigError

Answer = tuple[int, dict[str, Any]]


class Transport:
    """Requests to one server.

    base_url: the API's URL, e.g. ``http://127.0.0.1:8081`` (the page's port + 1).
    key: the launch key, needed when the app listens beyond this machine (``--host``).
    timeout_s: how long one request may take [s].
    """

    def __init__(self, base_url: str, key: str | None = None, timeout_s: float = 5.0) -> None:
        parts = urllib.parse.urlsplit(base_url)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise ConfigError(f"the server URL must be http(s)://HOST:PORT, got {base_url!r}")
        if timeout_s <= 0:
            raise ConfigError(f"timeout_s must be > 0 [s], got {timeout_s}")
        self.base_url = base_url.rstrip("/")
        self.key = key
        self.timeout_s = float(timeout_s)

    def request(self, method: str, path: str, body: object = None, token: str | None = None,
                jpeg: bytes | None = None) -> Answer:
        """(HTTP status, JSON object) of one request; raises ServerUnreachableError when no
        answer comes. Error statuses are returned, not raised (see :func:`raise_for`)."""
        data = jpeg if jpeg is not None else (None if body is None else json.dumps(body).encode())
        req = urllib.request.Request(self.base_url + path, data=data, method=method)
        if jpeg is not None:
            req.add_header("Content-Type", "image/jpeg")
        elif body is not None:
            req.add_header("Content-Type", "application/json")
        if token is not None:
            req.add_header("Authorization", f"Bearer {token}")
        if self.key is not None:
            req.add_header("X-Handsfree-Key", self.key)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout_s) as resp:
                return resp.status, _json(resp.read())
        except urllib.error.HTTPError as exc:
            return exc.code, _json(exc.read())
        except (urllib.error.URLError, OSError) as exc:
            reason = getattr(exc, "reason", exc)
            raise ServerUnreachableError(f"no answer from {self.base_url}{path} ({reason}); is "
                                         "'handsfree serve' running there (the API is on the "
                                         "page's port + 1)?") from None


def _json(data: bytes) -> dict[str, Any]:
    """The answer's JSON object; a page that is not JSON (the key page) becomes its text."""
    try:
        value = json.loads(data or b"{}")
    except ValueError:
        return {"error": data.decode("utf-8", "replace").strip()[:300]}
    return value if isinstance(value, dict) else {"value": value}


def raise_for(status: int, body: Mapping[str, Any], what: str,
              by_status: Mapping[int, type[ClientError]] | None = None) -> None:
    """Raise the error an answer means (nothing for 2xx).

    what: the request in words ("take control"), put before the server's reason.
    by_status: this request's own classes for some statuses (403 → NotInControlError…).
    A 403 that says the client's control was lost is a ControlLostError.
    """
    if 200 <= status < 300:
        return
    reason = str(body.get("error") or f"HTTP {status}")
    if status == 403 and body.get("control_lost"):
        raise ControlLostError(str(body["control_lost"]), status)
    classes: dict[int, type[ClientError]] = {400: BadRequestError, 403: ForbiddenError,
                                             409: ConflictError, 413: FrameRejectedError,
                                             415: FrameRejectedError, 422: FrameRejectedError}
    classes.update(by_status or {})
    raise classes.get(status, ClientError)(f"{what}: {reason} (HTTP {status})", status)
