"""The parameter protocol of the vehicle: PARAM_REQUEST_LIST / _READ / PARAM_SET -> PARAM_VALUE.

Why: QGroundControl waits for the whole list before it calls a vehicle ready, and MAVSDK's
Action and Param plugins read and write parameters (takeoff and RTL altitude, speeds). The names,
units and ranges are the firmware's (mission.firmware.Param); a parameter with a model field
reads and sets the vehicle model's limit, so a new WPNAV_SPEED / MPC_XY_CRUISE changes the flight.
As the firmware: an unknown name or index gets no answer, a NaN or infinite value is ignored; a
value outside the parameter's range is answered with the value kept.
"""

from __future__ import annotations

import dataclasses
import math
import struct
from collections.abc import Callable
from typing import Any

from mission import commands as cmd
from mission.firmware import Firmware, Param
from mission.fly.dynamics import VehicleParams

# Sends one message built by the encoder to a network address (None: wherever the link sends).
Sender = Callable[[Any, Any], None]
_INTEGER_TYPES = (cmd.PARAM_TYPE_INT8, cmd.PARAM_TYPE_INT16, cmd.PARAM_TYPE_INT32)


class ParamServer:
    """The firmware's parameter table, backed by the vehicle model's VehicleParams."""

    def __init__(
        self,
        encoder: Any,
        send: Sender,
        fw: Firmware,
        params: VehicleParams,
        on_change: Callable[[VehicleParams], None],
    ) -> None:
        self._mav = encoder
        self._send = send
        self._fw = fw
        self.model = params
        self._on_change = on_change
        self._table = fw.params
        self._index = {p.name: i for i, p in enumerate(self._table)}
        self._stored = {p.name: p.default for p in self._table if p.model is None}

    def value(self, name: str) -> float:
        """A parameter's value in its own unit (KeyError for a name the firmware lacks)."""
        p = self._table[self._index[name]]
        if p.model is None:
            return self._stored[name]
        return float(getattr(self.model, p.model)) * p.scale

    def handle(self, msg: Any) -> bool:
        """Serve one received message; False if it is not part of the parameter protocol."""
        kind = msg.get_type()
        peer = getattr(msg, "source", None)
        if kind == "PARAM_REQUEST_LIST":
            for i in range(len(self._table)):
                self._answer(i, peer)
        elif kind == "PARAM_REQUEST_READ":
            i = (
                msg.param_index
                if msg.param_index >= 0
                else self._index.get(_name(msg.param_id), -1)
            )
            if 0 <= i < len(self._table):
                self._answer(i, peer)
        elif kind == "PARAM_SET":
            i = self._index.get(_name(msg.param_id))
            if i is not None and math.isfinite(msg.param_value):
                self._set(self._table[i], self._decode(self._table[i], msg), peer)
        else:
            return False
        return True

    def _decode(self, p: Param, msg: Any) -> float:
        """The value a PARAM_SET carries (an integer's bytes on a bytewise firmware)."""
        if self._fw.int_params_bytewise and msg.param_type in _INTEGER_TYPES:
            return float(struct.unpack("<i", struct.pack("<f", msg.param_value))[0])
        return float(msg.param_value)

    def _set(self, p: Param, value: float, peer: Any) -> None:
        if p.param_type in _INTEGER_TYPES:
            value = float(round(value))
        if p.low <= value <= p.high:
            if p.model is None:
                self._stored[p.name] = value
            else:
                field = type(getattr(self.model, p.model))(value / p.scale)
                self.model = dataclasses.replace(self.model, **{p.model: field})
                self._on_change(self.model)
        self._answer(self._index[p.name], peer)

    def _answer(self, i: int, peer: Any) -> None:
        p = self._table[i]
        value = self.value(p.name)
        if self._fw.int_params_bytewise and p.param_type in _INTEGER_TYPES:
            value = struct.unpack("<f", struct.pack("<i", int(value)))[0]
        msg = self._mav.param_value_encode(
            p.name.encode(), value, p.param_type, len(self._table), i
        )
        self._send(msg, peer)


def _name(param_id: Any) -> str:
    """param_id as text (pymavlink gives str or bytes, NUL-padded to 16)."""
    text = param_id.decode("ascii", "replace") if isinstance(param_id, bytes) else str(param_id)
    return text.split("\x00", 1)[0]
