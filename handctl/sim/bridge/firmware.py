"""The part of an emulated bridge firmware both devices share.

It speaks the real framing (:mod:`handctl.drivers.bridge.framing`) and the common message
set: stamps every frame with its boot counter (``boots``, as a real bridge keeps one in
EEPROM), answers IDENTIFY with HELLO, sends HELLO after boot, streams a periodic frame once
START_STREAM arrives, acknowledges every command. Subclasses give the device: its HELLO
layout, its periodic payload (``_sample(t)``) and its commands (``_command``).

Time: a frame due at ``t`` is produced when the port services the firmware at some
``now >= t`` and carries the tick of ``t``; commands are applied at the instant they are
written, after every frame due before that instant was produced with the old state.
"""

from __future__ import annotations

import math
from typing import Protocol

from ...drivers.bridge.codec import Ack, AckStatus, BridgeProtocol, Hello
from ...drivers.bridge.framing import Frame, FrameDecoder, encode_frame

__all__ = ["BridgeFirmware", "Transmitter"]


class Transmitter(Protocol):
    def transmit(self, wire: bytes, frame_type: int, seq: int, payload: bytes) -> None: ...


class BridgeFirmware:
    """Emulated bridge microcontroller.

    :param protocol: message set. :param tick_hz: timestamp counter rate (32-bit, wraps).
    :param serial_number: reported in HELLO. :param min_period_us: fastest stream accepted.
    """

    def __init__(self, protocol: BridgeProtocol, *, tick_hz: int = 1_000_000, serial_number: str = "EMU00001",
                 firmware: tuple[int, int] = (1, 0), min_period_us: int = 500) -> None:
        self.protocol = protocol
        self.tick_hz = tick_hz
        self.serial_number = serial_number
        self.firmware = firmware
        self.min_period_us = min_period_us
        self.port: Transmitter | None = None
        self.powered = False
        self.stalled = False
        self.boots = 0
        self.commands: list[Frame] = []
        # IDENTIFY is what a (re)started host sends first; its sequence starts afresh, so
        # it must not be taken for a repeat of the previous host's last frames
        self._decoder = FrameDecoder(reset_types=frozenset({protocol.IDENTIFY}))
        self._seq = 0
        self._boot_t = 0.0
        self._period_s: float | None = None
        self._next_t = math.inf

    def attach(self, port: Transmitter) -> None:
        self.port = port

    # -- power ---------------------------------------------------------------------------
    def boot(self, now: float) -> None:
        self.powered = True
        self.stalled = False
        self.boots += 1
        self._boot_t = now
        self._seq = 0
        self._decoder.reset()
        self._period_s = None
        self._next_t = math.inf
        self._on_boot(now)
        self._send(self.protocol.HELLO, self._hello_payload())

    def power_off(self) -> None:
        self.powered = False

    def stall(self, stalled: bool = True, now: float | None = None) -> None:
        """A hung firmware: no frames, no answers. Un-stalling resumes from ``now`` with no
        backlog (the missed samples were never taken)."""
        self.stalled = stalled
        if not stalled and now is not None and self._period_s is not None:
            k = math.floor((now - self._boot_t) / self._period_s) + 1
            self._next_t = self._boot_t + k * self._period_s

    def tick(self, t: float) -> int:
        return round((t - self._boot_t) * self.tick_hz) % (1 << 32)

    # -- the port's calls ------------------------------------------------------------------
    def next_output_time(self) -> float | None:
        if not self.powered or self.stalled or math.isinf(self._next_t):
            return None
        return self._next_t

    def service(self, now: float) -> None:
        if not self.powered or self.stalled or self._period_s is None:
            return
        while self._next_t <= now + 1e-12:
            t = self._next_t
            self._send(self._stream_type(), self._sample(t))
            # k * period from boot rather than repeated addition: no drift over long runs
            k = round((t - self._boot_t) / self._period_s) + 1
            self._next_t = self._boot_t + k * self._period_s

    def receive(self, data: bytes, now: float) -> None:
        if not self.powered or self.stalled:
            return
        self.service(now)
        for frame in self._decoder.feed(data):
            self.commands.append(frame)
            self._handle(frame, now)

    # -- protocol ----------------------------------------------------------------------------
    def _send(self, frame_type: int, payload: bytes) -> None:
        seq = self._seq
        self._seq = (self._seq + 1) & 0xFFFF
        if self.port is not None:
            self.port.transmit(encode_frame(frame_type, seq, payload, boot=self.boots & 0xFF), frame_type, seq, payload)

    def _ack(self, frame: Frame, status: AckStatus, value: int = 0) -> None:
        self._send(self.protocol.ACK, self.protocol.encode_ack(Ack(frame.seq, status, value)))

    def _hello_payload(self) -> bytes:
        return self.protocol.encode_hello(Hello(self.protocol.DEVICE_KIND, self.firmware, self.tick_hz,
                                                self.serial_number, self._layout()))

    def _handle(self, frame: Frame, now: float) -> None:
        p = self.protocol
        if frame.type == p.IDENTIFY:
            self._send(p.HELLO, self._hello_payload())
        elif frame.type == p.START_STREAM:
            try:
                period_us = p.decode_start_stream(frame.payload)
            except ValueError:
                self._ack(frame, AckStatus.BAD_PAYLOAD)
                return
            if period_us < self.min_period_us:
                self._ack(frame, AckStatus.OUT_OF_RANGE)
                return
            self._period_s = period_us * 1e-6
            k = math.floor((now - self._boot_t) / self._period_s) + 1
            self._next_t = self._boot_t + k * self._period_s
            self._ack(frame, AckStatus.OK)
        elif frame.type == p.STOP_STREAM:
            self._period_s, self._next_t = None, math.inf
            self._ack(frame, AckStatus.OK)
        elif frame.type == p.HEARTBEAT:
            self._heartbeat(now)
            self._ack(frame, AckStatus.OK)
        else:
            try:
                result = self._command(frame, now)
            except ValueError:
                result = (AckStatus.BAD_PAYLOAD, 0)
            self._ack(frame, *result)

    # -- device hooks --------------------------------------------------------------------
    def _on_boot(self, now: float) -> None:
        """Reset device state at power-up."""

    def _layout(self) -> bytes:
        return b""

    def _stream_type(self) -> int:
        raise NotImplementedError

    def _sample(self, t: float) -> bytes:
        raise NotImplementedError

    def _heartbeat(self, now: float) -> None:
        """A HEARTBEAT arrived (feeds a watchdog)."""

    def _command(self, frame: Frame, now: float) -> tuple[AckStatus, int]:
        return AckStatus.UNKNOWN_COMMAND, 0
