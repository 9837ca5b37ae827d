"""``semglove+serial``: the SEM Glove soft hand exoskeleton behind a handctl serial bridge.

The glove is a :class:`~handctl.interfaces.Hand` in :attr:`CommandMode.ASSIST_FORCE`: one
assistance level 0..``max`` for the whole glove, and fingertip force sensors at the thumb,
index and middle finger (``HandState.force_n``, N). The SEM Glove's own control unit
protocol is not publicly documented; this driver speaks handctl's bridge protocol
(:mod:`handctl.drivers.semglove.codec`), which a lab implements on a microcontroller
between the host and the glove electronics, or adapts by subclassing the protocol.

Safety, in two layers:

* the bridge runs the command watchdog: ``enable()`` arms it with ``watchdog_s``; when no
  command or ``heartbeat()`` arrives for that long it ramps the assistance to zero over
  ``ramp_down_s``, unpowers the actuator and reports the trip, after which the hand must
  be enabled again. This works even if the host process dies.
* the driver reports the trip as a ``FaultKind.WATCHDOG`` fault, refuses commands until
  ``enable()`` (``NotEnabledError``), and if it sees its own loop overdue while the bridge
  still assists, or has stopped reporting (a bridge whose watchdog failed), it sends
  DISABLE itself.

A level outside ``info.limits["assist_level"]`` raises ``CommandRangeError``; levels are
sent in permille (the device's resolution). A bridge that acknowledges a level other than
the one sent (ACK value) raises ``CommandRangeError`` too: a clamp is never silent.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ...clock import Clock
from ...errors import (
    CommandRangeError,
    ConfigError,
    DeviceError,
    DeviceStateError,
    DeviceTimeoutError,
    NotEnabledError,
    ProtocolError,
    SafetyFaultError,
)
from ...lifecycle import HandBase
from ...registry import BackendURL, config_from_url, url_form_of
from ...types import CommandMode, DeviceInfo, DigitStatus, FaultKind, HandFault, HandState
from ..bridge.codec import Ack, AckStatus
from ..bridge.config import BridgeConfig
from ..bridge.link import BridgeLink, SerialPort, TickMapper
from .codec import FINGERS, GloveLayout, GloveState, SEMGloveProtocol

__all__ = ["SEMGloveSerial", "SEMGloveConfig"]



class SEMGloveConfig(BridgeConfig):
    """Options of the SEM Glove bridge (URL query fields; the port and link timing come
    from :class:`~handctl.drivers.bridge.config.BridgeConfig`)."""

    state_rate_hz: float = Field(100.0, gt=0, le=1000)
    watchdog_s: float = Field(0.5, gt=0, le=5.0, description="bridge ramps assistance to zero after this long without a command")
    # the ramp travels to the bridge as permille/s in a u16: 1000 / 65535 s is the fastest
    ramp_down_s: float = Field(0.5, ge=0.02, le=10.0, description="time the ramp to zero takes from full assistance, s")
    feedback_timeout_s: float = Field(0.1, gt=0, description="state older than this is reported as lost")


class SEMGloveSerial(HandBase):
    """SEM Glove over a serial bridge.

    :param config: options (or keywords). :param port: an unopened pyserial-compatible
        port (default: made from ``config.port``). :param clock: host clock.
    :param protocol: the bridge's message set. :param backend: ``info.backend`` label.
    """

    interface: ClassVar[str] = "Hand"
    url_form: ClassVar[str] = url_form_of("semglove+serial")
    description: ClassVar[str] = "SEM Glove soft hand exoskeleton (assist force) behind a handctl serial bridge"

    def __init__(self, config: SEMGloveConfig | None = None, *, port: SerialPort | None = None, clock: Clock | None = None,
                 protocol: SEMGloveProtocol | None = None, backend: str = "semglove+serial", **options: Any) -> None:
        super().__init__(clock=clock)
        self.config = c = config if config is not None else SEMGloveConfig(**options)
        self.protocol = protocol or SEMGloveProtocol()
        self.link = BridgeLink.for_config(c, port, self.protocol, self.clock, backend=backend, url_form=self.url_form)
        self._backend = backend
        self._layout = GloveLayout()
        self._configured = -1
        self._ticks: TickMapper | None = None
        self._state: GloveState | None = None
        self._state_t = -math.inf
        self._previous_applied: int | None = None
        self._faults: list[HandFault] = []
        self._feedback_lost = False
        self._tripped = False
        self._sensor_fault = False
        self._corrupt_seen = 0
        self._reboots_seen = 0
        self._info = self._make_info(None)

    @classmethod
    def from_url(cls, url: BackendURL, **kwargs: Any) -> SEMGloveSerial:
        port = (url.host + url.path) if url.host else url.path
        config = config_from_url(SEMGloveConfig, url, cls.url_form, **({"port": port} if port else {}))
        return cls(config, **kwargs)

    def _make_info(self, serial_number: str | None) -> DeviceInfo:
        lay = self._layout
        return DeviceInfo(
            interface="Hand", backend=self._backend, model="SEM Glove (handctl bridge)", channels=FINGERS[:lay.fingers],
            units="N", sample_rate_hz=self.config.state_rate_hz, digits=FINGERS[:lay.fingers],
            command_modes=frozenset({CommandMode.ASSIST_FORCE}),
            limits={"assist_level": (0.0, lay.max_level_permille / 1000), "force_n": (0.0, lay.force_full_scale_mn / 1000)},
            serial_number=serial_number,
            extra={"watchdog_s": self.config.watchdog_s, "ramp_down_s": self.config.ramp_down_s,
                   "protocol": self.protocol.NAME, "port": self.config.port},
        )

    # -- lifecycle ---------------------------------------------------------------------------
    def _open(self) -> None:
        # whatever fails below, the port is released before the error leaves open()
        try:
            hello = self.link.connect(self.config.connect_timeout_s)
            self._adopt(hello.layout)
            self._info = self._make_info(hello.serial_number)
            if self.config.watchdog_s * 1000 > self._layout.watchdog_max_ms:
                raise ConfigError(f"watchdog_s={self.config.watchdog_s} exceeds the bridge's "
                                  f"{self._layout.watchdog_max_ms} ms")
            self._state, self._state_t, self._tripped, self._feedback_lost = None, -math.inf, False, False
            self._configure()
        except BaseException:
            self.link.disconnect()
            raise

    def close(self) -> None:
        try:
            super().close()
        except DeviceError:
            pass  # the glove vanished while closing; its own watchdog releases it

    def _close(self) -> None:
        if self.link.connected:
            try:
                self.link.request(self.protocol.STOP_STREAM)
            except DeviceError:
                pass
        self.link.disconnect()

    def _adopt(self, layout_bytes: bytes) -> None:
        try:
            self._layout = self.protocol.decode_layout(layout_bytes)
        except ProtocolError as exc:
            self.link.disconnect()
            raise DeviceError(f"{self._backend}: bad HELLO layout: {exc}") from exc
        if self._layout.fingers != len(FINGERS):
            self.link.disconnect()
            raise DeviceError(f"{self._backend}: the bridge reports {self._layout.fingers} fingertip sensors, expected 3")

    def _configure(self) -> None:
        generation = self.link.generation
        ack = self.link.request(self.protocol.START_STREAM,
                                self.protocol.encode_start_stream(round(1e6 / self.config.state_rate_hz)),
                                patience_s=self.config.connect_timeout_s)
        if ack.status is not AckStatus.OK:
            raise DeviceError(f"{self._backend}: the bridge refused {self.config.state_rate_hz:g} Hz ({ack.status.name})")
        assert self.link.hello is not None
        self._ticks = TickMapper(self.link.hello.tick_hz)
        self._configured = generation

    def _enable(self) -> None:
        if not self.link.connected:
            raise DeviceError(f"{self._backend}: the serial port is not connected")
        payload = self.protocol.encode_enable(round(self.config.watchdog_s * 1000), max(1, round(1000 / self.config.ramp_down_s)))
        self._check_ack(self.link.request(self.protocol.ENABLE, payload), "ENABLE")
        # states sent before the ACK still say "disabled" (or "tripped"): take them in now,
        # while the hand is not yet enabled, so they cannot disable it afterwards
        self._ingest(self.link.receive(0.0))
        self._tripped = False

    def _disable(self) -> None:
        if self.link.connected:
            try:
                self.link.request(self.protocol.DISABLE)
            except DeviceError as exc:
                self._fault(FaultKind.BUS_ERROR, f"DISABLE not acknowledged ({exc}); the bridge watchdog will release")

    # -- commands ----------------------------------------------------------------------------
    def _stop(self, digits: Sequence[str]) -> None:
        # one actuator drives every finger: stopping any finger releases the whole glove
        if not self.link.connected:
            self._fault(FaultKind.BUS_ERROR, "stop() while the port is lost; the bridge watchdog releases the glove")
            return
        self._check_ack(self.link.request(self.protocol.SET_ASSIST, self.protocol.encode_set_assist(0)), "SET_ASSIST")

    def _set_assist_level(self, level: float) -> None:
        if not self.link.connected:
            raise DeviceError(f"{self._backend}: the serial port is lost (unplugged?); reconnecting on read()")
        permille = round(level * 1000)
        ack = self.link.request(self.protocol.SET_ASSIST, self.protocol.encode_set_assist(permille))
        self._check_ack(ack, "SET_ASSIST")
        if ack.value != permille:
            # the bridge applied another level than asked (a firmware clamping on its own):
            # never let that pass silently
            raise CommandRangeError(f"{self._backend}: asked for assist level {permille} permille, the bridge "
                                    f"applied {ack.value} permille")

    def heartbeat(self) -> None:
        """Feed the bridge's watchdog without changing the level.

        :raises DeviceError: when the hand is enabled and the port is lost: the watchdog
            is not being fed, and a loop relying on it must know (as for any command).
        """
        super().heartbeat()
        if not self._is_enabled:
            return
        if not self.link.connected:
            raise DeviceError(f"{self._backend}: the serial port is lost (unplugged?); the heartbeat did not reach "
                              "the bridge")
        self._check_ack(self.link.request(self.protocol.HEARTBEAT), "HEARTBEAT")

    def _check_ack(self, ack: Ack, what: str) -> None:
        if ack.status is AckStatus.OK:
            return
        if ack.status is AckStatus.OUT_OF_RANGE:
            raise CommandRangeError(f"the bridge refused {what}: outside the device range {self._info.limit('assist_level')}")
        if ack.status in (AckStatus.NOT_ENABLED, AckStatus.WATCHDOG_TRIPPED):
            self._is_enabled = False
            if ack.status is AckStatus.WATCHDOG_TRIPPED:
                raise SafetyFaultError(f"{self._backend}: the watchdog tripped; call enable() to resume")
            raise NotEnabledError(f"{self._backend}: the bridge is not enabled (rebooted?); call enable()")
        raise DeviceError(f"{self._backend}: {what} failed ({ack.status.name})")

    # -- state -------------------------------------------------------------------------------
    def _read(self, timeout: float | None) -> HandState:
        deadline = math.inf if timeout is None else self.clock.now() + timeout
        rechecked = False
        while True:
            connected = self._ensure_link()
            if connected:
                # block only until the first state after open(); afterwards report the newest
                wait = 0.0 if self._state is not None else max(0.0, min(deadline - self.clock.now(), 3600.0))
                self._ingest(self.link.receive(wait))
                if self._configured != self.link.generation and not rechecked:
                    rechecked = True  # a HELLO in this batch: the bridge rebooted; handle it now
                    continue
            if self._state is not None:
                break
            if self.clock.now() >= deadline:
                raise DeviceTimeoutError(f"{self._backend}: no glove state within {timeout:g} s")
            if not connected:
                self.clock.sleep(min(deadline, self.clock.now() + self.config.reconnect_interval_s) - self.clock.now())
        return self._compose()

    def _ensure_link(self) -> bool:
        if not self.link.maintain(self.config.connect_timeout_s):
            return False
        if self._configured != self.link.generation:
            # open() configured the first connection, so this one is a reboot or a replug:
            # the bridge's actuator is off, and so must the hand be. A reboot is already
            # one BRIDGE fault (from the link); a replug says here that the hand is off.
            rebooted = self.link.counters.reboots != self._reboots_seen
            self._reboots_seen = self.link.counters.reboots
            if self._is_enabled and not rebooted:
                self._fault(FaultKind.BUS_ERROR, "bridge reconnected: hand disabled, call enable()")
            self._is_enabled = False
            # the state before the reboot says nothing about the glove now
            self._state, self._state_t, self._previous_applied = None, -math.inf, None
            self._tripped = self._feedback_lost = self._sensor_fault = False
            try:
                # identify the bridge again (a reboot's HELLO may have been lost)
                hello = self.link.reidentify(self.config.connect_timeout_s)
                self._adopt(hello.layout)
                self._configure()
            except DeviceError:
                return self.link.connected
        return True

    def _ingest(self, frames: list[Any]) -> None:
        if self._ticks is None:
            return
        decoded, arrivals = [], []
        for frame, arrived in frames:
            if frame.type != self.protocol.STATE:
                continue
            try:
                decoded.append(self.protocol.decode_state(frame.payload, self._layout))
            except ProtocolError:
                self.link.counters.bad_payloads += 1
                continue
            arrivals.append(arrived)
        for s, t in zip(decoded, self._ticks.to_host([s.tick for s in decoded], arrivals)):
            self._previous_applied = self._state.applied_permille if self._state is not None else s.applied_permille
            self._state, self._state_t = s, t
            if s.watchdog_tripped and not self._tripped:
                self._tripped = True
                self._fault(FaultKind.WATCHDOG, "no command within the watchdog: the bridge ramped assistance to zero", t)
            if s.sensor_fault and not self._sensor_fault:
                self._fault(FaultKind.SENSOR, "fingertip sensor fault reported by the bridge", t)
            self._sensor_fault = s.sensor_fault
            if self._is_enabled and (s.watchdog_tripped or not s.enabled):
                self._is_enabled = False

    def _compose(self) -> HandState:
        s = self._state
        assert s is not None
        now = self.clock.now()
        age = max(0.0, now - self._state_t)
        lost = age > self.config.feedback_timeout_s
        if lost and not self._feedback_lost:
            self._fault(FaultKind.FEEDBACK_LOST, f"no glove state for {age:.3f} s")
        self._feedback_lost = lost
        overdue = now - self._last_command_s > self.config.watchdog_s + self.config.feedback_timeout_s
        if self._is_enabled and overdue and (lost or s.applied_permille > 0):
            # the bridge should have tripped by now: release it from here as well (also
            # when its states stopped arriving: it may still be assisting, unheard)
            self._fault(FaultKind.WATCHDOG, "host watchdog: no command in time and the bridge still assists; disabling")
            try:
                self.disable()
            except (DeviceError, DeviceStateError, CommandRangeError) as exc:
                # read() is a monitoring loop's call: report, never raise from here
                self._fault(FaultKind.BUS_ERROR, f"host watchdog could not disable the glove: {exc}")
        decoded = self.link.decoder.stats.rejected
        if decoded > self._corrupt_seen:
            self._fault(FaultKind.CORRUPT_FRAME, f"{decoded - self._corrupt_seen} corrupt frame(s) skipped")
            self._corrupt_seen = decoded
        n = len(FINGERS)
        prev = self._previous_applied if self._previous_applied is not None else s.applied_permille
        motion = (DigitStatus.CLOSING if s.applied_permille > prev else
                  DigitStatus.OPENING if s.applied_permille < prev else DigitStatus.STOPPED)
        status = DigitStatus.UNKNOWN if lost else motion
        faults = tuple(self.link.take_faults() + self._faults)
        self._faults = []
        return HandState(
            timestamp=self._state_t, digits=FINGERS, status=np.full(n, int(status), np.uint8),
            current_a=np.full(n, np.nan), closure=np.full(n, np.nan), feedback_age_s=np.full(n, age),
            force_n=s.force_mn / 1000.0, assist_level=s.applied_permille / 1000.0, enabled=self._is_enabled, faults=faults,
            latched=self._latched_now())

    def _fault(self, kind: FaultKind, detail: str, t: float | None = None) -> None:
        fault = HandFault(kind, self.clock.now() if t is None else t, None, detail)
        self._faults.append(fault)
        if fault.latching:  # the Hand latch rule (Hand.clear_faults): reported until acknowledged;
            self._latch(fault, disable=False)  # this driver disables the bridge itself

    def _fault_persists(self, fault: HandFault) -> bool:
        return fault.kind == FaultKind.FEEDBACK_LOST and self._feedback_lost

    def link_stats(self) -> dict[str, Any]:
        """Frames, CRC errors, malformed pieces, sequence gaps, reconnects, ACK timeouts."""
        return self.link.stats()
