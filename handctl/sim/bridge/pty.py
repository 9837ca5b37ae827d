"""Run an emulated bridge firmware behind a real pseudo-terminal (POSIX).

:class:`PtyBridge` opens a pty pair and serves a firmware on the master side from a
thread, on the wall clock; the slave side is an ordinary serial device path (e.g.
``/dev/pts/7``) that any program opens with pyserial, so the real driver runs through the
operating system's serial stack: ``fsrband+serial:///dev/pts/7``. Use it for demos and
for checking a driver against a real tty; the :class:`~handctl.sim.bridge.serial_port.EmulatedSerial`
port is the deterministic choice for tests on a simulated clock.
"""

from __future__ import annotations

import os
import select
import threading
import tty
from types import TracebackType

from ...clock import Clock, WallClock
from .serial_port import Firmware

__all__ = ["PtyBridge"]


class PtyBridge:
    """A firmware behind a pty; ``path`` is the serial device to open.

    :param firmware: the emulated bridge (gets ``attach(self)`` and ``boot``).
    :param clock: the firmware's time source (the wall clock: the OS tty runs in real time).
    """

    def __init__(self, firmware: Firmware, clock: Clock | None = None) -> None:
        self.firmware = firmware
        self.clock = clock if clock is not None else WallClock()
        self._master, self._slave = os.openpty()
        # raw from the start: no echo or line editing before the host sets its own mode
        tty.setraw(self._slave)
        # a host that stops reading fills the pty: drop bytes then (a UART overrun) rather
        # than block the serving thread inside its lock, where stop() could not end it
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name=f"pty-bridge {self.path}", daemon=True)
        attach = getattr(firmware, "attach", None)
        if attach is not None:
            attach(self)

    def start(self) -> PtyBridge:
        with self._lock:
            self.firmware.boot(self.clock.now())
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> PtyBridge:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()

    def transmit(self, wire: bytes, frame_type: int, seq: int, payload: bytes) -> None:
        """Device-to-host bytes (called by the firmware, on the serving thread)."""
        try:
            os.write(self._master, wire)
        except OSError:
            pass  # the host side is closed or not reading (buffer full); bytes are lost as on a real wire

    def _serve(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                now = self.clock.now()
                self.firmware.service(now)
                due = self.firmware.next_output_time()
            wait = 0.02 if due is None else min(0.02, max(0.0, due - self.clock.now()))
            try:
                ready, _, _ = select.select([self._master], [], [], wait)
                data = os.read(self._master, 4096) if ready else b""
            except BlockingIOError:
                continue  # nothing after all (the master is non-blocking)
            except OSError:
                return  # closed
            if data:
                with self._lock:
                    self.firmware.receive(data, self.clock.now())
