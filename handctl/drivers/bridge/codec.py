"""The message set shared by handctl's serial bridges (on top of :mod:`.serial_framing`).

A *bridge* is the small microcontroller between a device and the host's serial port. The
message set is a class, not module constants, so a lab whose firmware numbers its frames
differently (or packs a payload another way) subclasses it and passes the instance to the
driver (``protocol=``); the drivers call only these methods.

Common frames, every bridge (all integers little-endian):

======  ============  =========  ==========================================================
type    name          direction  payload
======  ============  =========  ==========================================================
0x01    IDENTIFY      host->dev  (empty); the bridge answers HELLO
0x02    HELLO         dev->host  kind u8, fw major u8, fw minor u8, tick_hz u32,
                                 serial 8 bytes ASCII (NUL padded), device layout...
0x03    ACK           dev->host  command seq u16, status u8, value u16
0x04    START_STREAM  host->dev  period_us u32 -> ACK (value: 0)
0x05    STOP_STREAM   host->dev  (empty) -> ACK
0x06    HEARTBEAT     host->dev  (empty) -> ACK; feeds the bridge's command watchdog
======  ============  =========  ==========================================================

A bridge sends HELLO unasked after it boots, which restarts the host's sequence tracking.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass
from typing import ClassVar

from ...errors import ProtocolError

__all__ = ["AckStatus", "Ack", "Hello", "BridgeProtocol", "pack", "unpack"]


def pack(fmt: str, *values: int, what: str) -> bytes:
    """``struct.pack`` that raises :class:`ProtocolError` naming ``what`` for a value that
    does not fit its field (a codec raises nothing else for bad input)."""
    try:
        return struct.pack(fmt, *values)
    except struct.error as exc:
        raise ProtocolError(f"{what}: a value does not fit its field ({exc}): {values!r}") from None


def unpack(fmt: str, payload: bytes, what: str) -> tuple[int, ...]:
    """``struct.unpack`` that raises :class:`ProtocolError` naming ``what`` on a wrong size."""
    size = struct.calcsize(fmt)
    if len(payload) != size:
        raise ProtocolError(f"{what} payload must be {size} bytes, got {len(payload)}")
    return struct.unpack(fmt, payload)


class AckStatus(enum.IntEnum):
    """Result of a command, as the bridge reports it in ACK."""

    OK = 0
    OUT_OF_RANGE = 1  # a value outside the device range; nothing was applied
    UNKNOWN_COMMAND = 2
    BAD_PAYLOAD = 3
    NOT_ENABLED = 4  # an actuator command while the actuator is not enabled
    WATCHDOG_TRIPPED = 5  # the command watchdog expired; enable again to resume


@dataclass(frozen=True)
class Ack:
    """:ivar command_seq: sequence number of the acknowledged command.
    :ivar status: what happened. :ivar value: the value applied (command-specific units)."""

    command_seq: int
    status: AckStatus
    value: int = 0


@dataclass(frozen=True)
class Hello:
    """A bridge introducing itself.

    :ivar device_kind: which device the bridge serves (``BridgeProtocol.DEVICE_KIND``).
    :ivar firmware: (major, minor). :ivar tick_hz: rate of the timestamp counter in samples.
    :ivar serial_number: up to 8 ASCII characters. :ivar layout: device-specific bytes.
    """

    device_kind: int
    firmware: tuple[int, int]
    tick_hz: int
    serial_number: str
    layout: bytes = b""


class BridgeProtocol:
    """Frame types and payload layouts of the common bridge messages."""

    #: name a lab gives its variant (shown in DeviceInfo.extra["protocol"])
    NAME: ClassVar[str] = "handctl-bridge"
    DEVICE_KIND: ClassVar[int] = 0
    IDENTIFY: ClassVar[int] = 0x01
    HELLO: ClassVar[int] = 0x02
    ACK: ClassVar[int] = 0x03
    START_STREAM: ClassVar[int] = 0x04
    STOP_STREAM: ClassVar[int] = 0x05
    HEARTBEAT: ClassVar[int] = 0x06

    @property
    def reset_types(self) -> frozenset[int]:
        """Frame types that start a fresh sequence (a bridge that rebooted)."""
        return frozenset({self.HELLO})

    # -- HELLO ---------------------------------------------------------------------------
    def encode_hello(self, hello: Hello) -> bytes:
        serial = hello.serial_number.encode("ascii")[:8].ljust(8, b"\x00")
        return pack("<BBBI", hello.device_kind, *hello.firmware, hello.tick_hz, what="HELLO") + serial + hello.layout

    def decode_hello(self, payload: bytes) -> Hello:
        """:raises ProtocolError: for a short payload or a non-ASCII serial number."""
        if len(payload) < 15:
            raise ProtocolError(f"HELLO payload must be at least 15 bytes, got {len(payload)}")
        kind, major, minor, tick_hz = struct.unpack("<BBBI", payload[:7])
        try:
            serial = payload[7:15].rstrip(b"\x00").decode("ascii")
        except UnicodeDecodeError as exc:
            raise ProtocolError("HELLO serial number is not ASCII") from exc
        if tick_hz == 0:
            raise ProtocolError("HELLO tick rate is 0 Hz")
        return Hello(kind, (major, minor), tick_hz, serial, bytes(payload[15:]))

    # -- ACK -----------------------------------------------------------------------------
    def encode_ack(self, ack: Ack) -> bytes:
        return pack("<HBH", ack.command_seq, int(ack.status), ack.value, what="ACK")

    def decode_ack(self, payload: bytes) -> Ack:
        seq, status, value = unpack("<HBH", payload, "ACK")
        try:
            return Ack(seq, AckStatus(status), value)
        except ValueError:
            raise ProtocolError(f"ACK status {status} is not one of {[s.value for s in AckStatus]}") from None

    # -- streaming -----------------------------------------------------------------------
    def encode_start_stream(self, period_us: int) -> bytes:
        return pack("<I", period_us, what="START_STREAM")

    def decode_start_stream(self, payload: bytes) -> int:
        (period,) = unpack("<I", payload, "START_STREAM")
        return int(period)
