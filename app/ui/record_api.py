"""``/api/record``: ``GET`` the recording status (anyone), ``POST`` ``{"action":
"start"|"stop"|"discard", "task": ...}`` as ``application/json`` (the controller's token
only: :class:`app.security.gate.ControlGate` decides, as for ``/api/command``)."""

from __future__ import annotations

from app.errors import HandsFreeError, InvalidInputError
from app.record.commands import apply_record_command
from app.security.gate import COMMAND
from app.ui.api import _Base


class RecordHandler(_Base):
    def get(self) -> None:
        recorder = self.api.recorder
        if recorder is None:
            self.reply(200, {"enabled": False})
            return
        self.reply(200, {"enabled": True, **recorder.status.to_json()})

    def post(self) -> None:
        if not self.api.gate.http_may(self.token(), COMMAND):
            self.refuse_control("recording needs the controller's token (POST /api/control, "
                                "then 'Authorization: Bearer TOKEN')")
            return
        try:
            body = self.json_body()
            status = apply_record_command(self.api.recorder, body)
        except InvalidInputError as exc:
            self.reply(400, {"error": str(exc)})
            return
        except HandsFreeError as exc:
            self.reply(409, {"error": str(exc)})
            return
        self.reply(200, {"ok": True, **status})
