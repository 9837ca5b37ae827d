"""The read loop of a streaming bridge driver (FSR bands, EMG): one copy for every device kind.

A streaming driver decodes the bridge's sample frames into a queue (its ``_ingest``) and
serves ``read()`` from it. Between reads the link may be lost and found again (a replug) or
the bridge may reboot (a new generation of the link, announced or not by a HELLO); either way
the driver identifies the bridge again and configures it as ``open()`` did before serving
anything, so no sample from an unconfigured bridge is delivered.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Generic, TypeVar

from ...clock import Clock
from ...errors import DeviceError, DeviceTimeoutError
from .batch import FrameRun
from .link import BridgeLink

__all__ = ["BridgeStreamReader", "sample_payloads"]

F = TypeVar("F")


def sample_payloads(frames: list[tuple[Any, float]], frame_type: int, size: int,
                    counters: Any) -> tuple[bytes, list[float]]:
    """The payloads of the ``frame_type`` frames among ``frames`` (what
    :meth:`BridgeLink.receive` returned: frames and :class:`~.batch.FrameRun` s, with their
    arrival times), joined end to end, and each payload's arrival time. A frame whose payload
    is not ``size`` bytes is skipped and counted in ``counters.bad_payloads``."""
    parts: list[bytes] = []
    arrivals: list[float] = []
    for frame, arrived in frames:
        if frame.type != frame_type:
            continue
        if isinstance(frame, FrameRun):
            if frame.payload_size == size:
                parts.append(frame.payloads)
                arrivals += [arrived] * len(frame)
            else:
                counters.bad_payloads += len(frame)
        elif len(frame.payload) == size:
            parts.append(frame.payload)
            arrivals.append(arrived)
        else:
            counters.bad_payloads += 1
    return (parts[0] if len(parts) == 1 else b"".join(parts)), arrivals


class BridgeStreamReader(Generic[F]):
    """Mixin for a driver whose frames arrive in a queue fed from a :class:`BridgeLink`.

    The driver provides ``link``, ``clock``, ``config`` (a
    :class:`~handctl.drivers.bridge.config.BridgeConfig`), ``_queue``, ``_backend``,
    ``_configured`` (the link generation it last configured), ``protocol`` (with
    ``STOP_STREAM``), and the hooks ``_adopt(layout)`` (check and take the layout a HELLO
    announces), ``_make_info(serial)``, ``_check_device()`` (optional), ``_configure()`` (send
    the device's configuration) and ``_ingest(frames)`` (decode received frames into ``_queue``).
    ``_unit`` names what a frame carries, for the timeout message.
    """

    link: BridgeLink
    clock: Clock
    config: Any
    _queue: deque[F]
    _backend: str
    _configured: int
    _info: Any
    protocol: Any
    _unit: str = "frame"

    def _adopt(self, layout: Any) -> None:
        raise NotImplementedError

    def _configure(self) -> None:
        raise NotImplementedError

    def _ingest(self, frames: list[Any]) -> None:
        raise NotImplementedError

    def _make_info(self, serial: str | None) -> Any:
        raise NotImplementedError

    def _check_device(self) -> None:
        """Hook: refuse a bridge whose announced limits the configuration does not fit."""

    # -- lifecycle -----------------------------------------------------------------------------
    def _open(self) -> None:
        """Connect (HELLO), adopt the announced layout, check it, configure. Whatever fails
        (the bridge, a check, an unexpected exception), the port is released before the error
        leaves ``open()``."""
        try:
            hello = self.link.connect(self.config.connect_timeout_s)
            self._adopt(hello.layout)
            self._info = self._make_info(hello.serial_number)
            self._check_device()
            self._queue.clear()
            self._configure()
        except BaseException:
            self.link.disconnect()
            raise

    def _close(self) -> None:
        """Stop the stream if the bridge is still there (never raises), then release the port."""
        if self.link.connected:
            try:
                self.link.request(self.protocol.STOP_STREAM)
            except DeviceError:
                pass  # closing a device that vanished must not raise
        self.link.disconnect()

    def _read_queued(self, timeout: float | None) -> F:
        """The next frame, waiting up to ``timeout`` s (``None``: forever) and keeping the link up.

        :raises DeviceTimeoutError: nothing arrived in time (the port lost and being
            reconnected, or the bridge stalled).
        """
        deadline = math.inf if timeout is None else self.clock.now() + timeout
        while not self._queue:
            remaining = deadline - self.clock.now()
            if not self._ensure_link(remaining):
                if remaining <= 0:
                    raise DeviceTimeoutError(f"{self._backend}: no {self._unit} within {timeout:g} s: serial port lost, "
                                             "reconnecting")
                wake = min(deadline, self.clock.now() + self.config.reconnect_interval_s)
                self.clock.sleep(wake - self.clock.now())
                continue
            self._ingest(self.link.receive(max(0.0, min(remaining, 3600.0))))
            if not self._queue and self.clock.now() >= deadline:
                raise DeviceTimeoutError(f"{self._backend}: no {self._unit} within {timeout:g} s (bridge stalled?)")
        return self._queue.popleft()

    def _poll_queued(self) -> F | None:
        """:meth:`_read_queued` with ``timeout=0``, returning ``None`` where that raises
        :class:`DeviceTimeoutError` (nothing queued, nothing arrived, or the link down)."""
        if not self._queue:
            if not self._ensure_link(0.0):
                return None
            self._ingest(self.link.receive(0.0))
            if not self._queue:
                return None
        return self._queue.popleft()

    def _ensure_link(self, remaining: float) -> bool:
        """Keep the link up; after a replug or a reboot identify the bridge again (its HELLO
        may have been lost) and configure it as ``open()`` did. False while it is down."""
        link = self.link
        if link.connected and self._configured == link.generation:
            return True  # up and configured, as it nearly always is: nothing to do
        if not link.maintain(max(0.0, min(remaining, self.config.connect_timeout_s))):
            return False
        if self._configured != link.generation:
            try:
                hello = self.link.reidentify(self.config.connect_timeout_s)
                self._adopt(hello.layout)
                self._configure()
            except DeviceError:
                return self.link.connected
        return True
