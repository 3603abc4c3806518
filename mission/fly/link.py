"""The vehicle's end of a MAVLink link: a mavutil connection with seeded loss and a recorder.

Why here and not in the autopilot: the transport (URL forms, a taken port, dropped packets, what
a .tlog records) has nothing to do with how the vehicle behaves, and tests swap it for a loopback.
"""

from __future__ import annotations

import errno
import random
import socket
from collections.abc import Callable
from typing import Any

from geo.errors import InputError
from mission.mavlink_env import mavutil

_mavutil = mavutil()


def _check_port_free(kind: str, host: str, port: int) -> None:
    """mavutil binds listening sockets with SO_REUSEADDR, which would silently share a taken
    port with another vehicle; probe it without that option first."""
    family = socket.SOCK_DGRAM if kind == "udpin" else socket.SOCK_STREAM
    probe = socket.socket(socket.AF_INET, family)
    try:
        probe.bind((host, port))
    except OSError as exc:
        what = "port in use" if exc.errno == errno.EADDRINUSE else (exc.strerror or str(exc))
        raise InputError(f"--connect {kind}:{host}:{port}: {what}") from None
    finally:
        probe.close()


def open_link(url: str, system_id: int) -> Any:
    """A mavutil connection for udpout:/udpin:/tcp:/tcpin: URLs (MAVSDK's 'scheme://' too)."""
    device = url.replace("://", ":", 1)
    kind, _, address = device.partition(":")
    host, _, port_text = address.rpartition(":")
    if (
        kind not in ("udpout", "udpin", "udp", "tcp", "tcpin")
        or not host
        or not port_text.isdigit()
    ):
        raise InputError(
            f"--connect {url}: expected udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT or tcpin:HOST:PORT"
        )
    kind = "udpin" if kind == "udp" else kind
    if not 0 < int(port_text) < 65536:
        raise InputError(f"--connect {url}: port {port_text} out of range")
    if kind in ("udpin", "tcpin"):
        _check_port_free(kind, host, int(port_text))
    try:
        return _mavutil.mavlink_connection(
            f"{kind}:{host}:{port_text}",
            source_system=system_id,
            source_component=1,
            autoreconnect=kind == "tcp",
        )
    except (OSError, ValueError) as exc:
        raise InputError(f"--connect {url}: {getattr(exc, 'strerror', None) or exc}") from None


class Link:
    """A mavutil connection with seeded packet loss both ways and an optional recorder.

    Loss is applied to whole frames after they are recorded on the way out and before they
    are recorded on the way in, so a .tlog holds what this vehicle really sent and received.
    On a listening UDP socket every received message carries `source`, the address it came
    from, and send(msg, to=address) answers that ground station alone (mavutil would send to
    every one it has heard); elsewhere both are None.
    """

    def __init__(
        self,
        conn: Any,
        system_id: int,
        loss: float = 0.0,
        seed: int = 0,
        record: Callable[[bytes], None] | None = None,
    ) -> None:
        self.conn = conn
        self.loss = loss
        self._rng = random.Random(seed)
        self.record = record  # set later by whoever knows the clock to stamp records with
        self.encoder = _mavutil.mavlink.MAVLink(self, srcSystem=system_id, srcComponent=1)
        self.sent = self.received = self.dropped_out = self.dropped_in = 0
        self._to: Any = None  # the address of the frame being sent (None: the link's own)
        self._source: Any = None  # the address the frames being parsed came from
        self._targeted = bool(getattr(conn, "udp_server", False))
        if self._targeted:
            conn.recv = self._recv_from

    def _recv_from(self, n: int | None = None) -> bytes:
        """mavudp.recv, keeping the sender's address of the datagram being parsed."""
        conn = self.conn
        try:
            data, self._source = conn.port.recvfrom(65535)
        except OSError as exc:
            if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED):
                return b""
            raise
        conn.clients.add(self._source)
        return data

    def write(self, frame: bytes) -> None:
        """Called by the encoder with every packed frame."""
        self.sent += 1
        if self.record is not None:
            self.record(frame)
        if self.loss and self._rng.random() < self.loss:
            self.dropped_out += 1
            return
        if self._to is not None:
            try:
                self.conn.port.sendto(frame, self._to)
            except OSError:
                pass  # as mavutil: a vanished ground station is no error of the vehicle's
        else:
            self.conn.write(frame)

    def send(self, msg: Any, to: Any = None) -> None:
        """Send one message to everyone the link reaches, or to one address (see the class)."""
        self._to = to if self._targeted else None
        try:
            self.encoder.send(msg)
        finally:
            self._to = None

    def receive(self) -> list[Any]:
        """Every complete message waiting on the socket (after simulated loss)."""
        out = []
        while True:
            msg = self.conn.recv_msg()
            if msg is None:
                return out
            if msg.get_type() == "BAD_DATA":
                continue
            if self.loss and self._rng.random() < self.loss:
                self.dropped_in += 1
                continue
            self.received += 1
            if self.record is not None:
                self.record(bytes(msg.get_msgbuf()))
            msg.source = self._source
            out.append(msg)

    def wait(self, timeout: float) -> None:
        self.conn.select(timeout)

    def close(self) -> None:
        self.conn.close()
