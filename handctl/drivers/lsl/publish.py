"""The loop behind ``handctl stream``: read devices, push their frames to :class:`Outlet` s."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ...clock import Clock, SimClock, WallClock
from .outlet import Outlet

__all__ = ["PublishResult", "publish", "publish_many"]


@dataclass(frozen=True)
class PublishResult:
    """What a publishing run sent.

    :ivar frames: frames pushed. :ivar samples: LSL samples pushed (EMG chunks count each
        sample). :ivar device_s: device-clock time covered, s.
    """

    frames: int
    samples: int
    device_s: float


def _next_due(frame: Any, rate: float | None) -> float:
    """When a device's next frame can be read: an EMG chunk ends one chunk length after the
    one just read; a sampled sensor's next frame comes one period later."""
    if hasattr(frame, "duration_s"):
        return float(frame.timestamp + 2 * frame.duration_s)
    return float(frame.timestamp + (1.0 / rate if rate else 0.0))


def _first_chunk_s(info: Any) -> float:
    """How long an EMG device samples before its first chunk (0 for other sensors)."""
    if info.interface != "EMGChannel" or not info.sample_rate_hz:
        return 0.0
    return float(info.extra.get("block_samples", 1)) / float(info.sample_rate_hz)


def publish(device: Any, outlet: Outlet, *, seconds: float | None = None, hand_rate_hz: float = 50.0,
            realtime: bool | None = None, speed: float = 1.0, pacer: Clock | None = None) -> PublishResult:
    """Push ``device``'s frames to ``outlet`` for ``seconds`` of device time (forever when ``None``).

    A sensor is read as fast as it delivers; a hand's state every ``1 / hand_rate_hz`` s of
    its clock. A device on a :class:`~handctl.clock.SimClock` runs as fast as the machine
    goes unless ``realtime`` (the default for such devices): then each frame is held back
    until ``pacer`` (the wall clock) has caught up with it (``speed`` times faster), so
    subscribers see the stream at the device's rate.

    :raises HandctlError: whatever the device's ``read()`` or the outlet raises.
    """
    return publish_many([(device, outlet)], seconds=seconds, hand_rate_hz=hand_rate_hz, realtime=realtime,
                        speed=speed, pacer=pacer)[0]


def publish_many(pairs: Sequence[tuple[Any, Outlet]], *, seconds: float | None = None, hand_rate_hz: float = 50.0,
                 realtime: bool | None = None, speed: float = 1.0, pacer: Clock | None = None,
                 on_frame: Callable[[int, Any], None] | None = None) -> list[PublishResult]:
    """:func:`publish` for several devices in one loop (e.g. sharing one simulated world).

    The device whose next frame is due first is read next, so devices on one simulated
    clock each deliver every frame. ``on_frame(i, frame)`` is called after each push.
    """
    if not pairs:
        return []
    clock = pairs[0][0].clock
    realtime = isinstance(clock, SimClock) if realtime is None else realtime
    pacer = pacer or WallClock()
    period = 1.0 / hand_rate_hz
    starts = [d.clock.now() for d, _ in pairs]
    if realtime:  # a paced simulated clock maps onto local_clock() from now on
        for _, outlet in pairs:
            outlet.measure_offset()
    w0 = pacer.now()
    due = [t + _first_chunk_s(d.info) for t, (d, _) in zip(starts, pairs)]
    frames = [0] * len(pairs)
    first_samples = [o.samples_pushed for _, o in pairs]
    active = set(range(len(pairs)))
    while active:
        i = min(active, key=lambda k: due[k])
        device, outlet = pairs[i]
        if device.info.interface == "Hand":
            device.clock.sleep(period)
            frame = device.read(timeout=max(1.0, 2 * period))
            due[i] = device.clock.now() + period
        else:
            frame = device.read(timeout=1.0)
            due[i] = _next_due(frame, device.info.sample_rate_hz)
        if realtime:
            ahead = (device.clock.now() - starts[i]) / speed - (pacer.now() - w0)
            if ahead > 0:
                pacer.sleep(ahead)
        outlet.push(frame)
        frames[i] += 1
        if on_frame is not None:
            on_frame(i, frame)
        if seconds is not None and device.clock.now() - starts[i] >= seconds:
            active.discard(i)
    return [PublishResult(frames[i], o.samples_pushed - first_samples[i], d.clock.now() - starts[i])
            for i, (d, o) in enumerate(pairs)]
