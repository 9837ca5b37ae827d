"""The firmware emulator on a python-can ``virtual`` bus, so the real driver runs unmodified.

:class:`RoboLimbEmulator` owns one ``virtual`` bus end on a channel; every other bus opened
on that channel (the driver's) sees its frames. On each ``poll_period_s`` step of the
:class:`~handctl.clock.SimClock` it reads what the host sent, so commands take effect at
most one poll step (1 ms by default) after they were sent; feedback goes out on the 20 ms
grid. A virtual ``send`` puts the frame into the other ends' queues before it returns,
so with the driver in poll mode nothing depends on thread timing.

:class:`FaultInjectingBus` wraps the host's bus end for bus-off and send-failure tests.
"""

from __future__ import annotations

import collections
import itertools
from typing import Any

import can

from ...clock import SimClock, TimerHandle
from .firmware import RoboLimbFirmware

__all__ = ["RoboLimbEmulator", "FaultInjectingBus"]

_channels = itertools.count()


class FaultInjectingBus(can.BusABC):
    """A bus end that can fail like a real adapter.

    :ivar bus_off: every send raises ``can.CanOperationError`` and nothing is received.
    :ivar fail_sends: the next N sends raise, then sends work again.
    :ivar sent: the last frames sent successfully, as ``(arbitration_id, data)``.
    """

    def __init__(self, inner: can.BusABC, **kwargs: Any) -> None:
        self._inner = inner
        self.bus_off = False
        self.fail_sends = 0
        self.sent: collections.deque[tuple[int, bytes]] = collections.deque(maxlen=10_000)
        super().__init__(channel=getattr(inner, "channel_info", "fault-injecting"), **kwargs)
        self.channel_info = f"fault-injecting {getattr(inner, 'channel_info', '')}"

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self.bus_off:
            raise can.CanOperationError("bus off")
        if self.fail_sends > 0:
            self.fail_sends -= 1
            raise can.CanOperationError("transmit buffer full (injected)")
        self._inner.send(msg, timeout)
        self.sent.append((msg.arbitration_id, bytes(msg.data)))

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self.bus_off:
            return None, False
        return self._inner.recv(timeout), False

    def shutdown(self) -> None:
        super().shutdown()
        self._inner.shutdown()


class RoboLimbEmulator:
    """A Robo-Limb on a ``virtual`` CAN channel, on a SimClock.

    :param clock: the simulation clock (driven by the caller).
    :param channel: virtual channel name; a fresh unique one by default.
    :param poll_period_s: how often the firmware reads host frames, s.
    :param firmware_options: passed to :class:`RoboLimbFirmware` (seed, unit_variation...).
    """

    def __init__(self, clock: SimClock, *, channel: str | None = None, poll_period_s: float = 0.001,
                 **firmware_options: Any) -> None:
        self.clock = clock
        self.channel = channel if channel is not None else f"handctl-robolimb-{next(_channels)}"
        self.poll_period_s = poll_period_s
        self.firmware = RoboLimbFirmware(clock, self._transmit, **firmware_options)
        self._bus: can.BusABC | None = None
        self._timer: TimerHandle | None = None
        self._host_buses: list[FaultInjectingBus] = []

    def start(self) -> RoboLimbEmulator:
        if self._bus is None:
            self._bus = can.Bus(interface="virtual", channel=self.channel, preserve_timestamps=True)
            self.firmware.start()
            self._timer = self.clock.call_later(self.poll_period_s, self._poll)
        return self

    def stop(self) -> None:
        self.firmware.stop()
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        if self._bus is not None:
            self._bus.shutdown()
            self._bus = None

    def __enter__(self) -> RoboLimbEmulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def host_bus(self) -> FaultInjectingBus:
        """A new bus end on the emulator's channel for the driver (``RoboLimbHand(bus=...)``)."""
        bus = FaultInjectingBus(can.Bus(interface="virtual", channel=self.channel))
        self._host_buses.append(bus)
        return bus

    def set_bus_off(self, off: bool = True) -> None:
        """Take the bus down (the hand goes silent and the host's sends fail) or bring it back."""
        self.firmware.faults.silent = off
        for bus in self._host_buses:
            bus.bus_off = off

    def _transmit(self, arbitration_id: int, data: bytes) -> None:
        if self._bus is None:
            return
        msg = can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False, timestamp=self.clock.now())
        self._bus.send(msg)

    def _poll(self) -> None:
        self._timer = self.clock.call_later(self.poll_period_s, self._poll)
        bus = self._bus
        while bus is not None:
            msg = bus.recv(timeout=0)
            if msg is None:
                break
            if msg.is_error_frame or msg.is_remote_frame:
                continue
            self.firmware.receive(msg.arbitration_id, bytes(msg.data), msg.is_extended_id)
