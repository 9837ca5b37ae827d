"""Options every serial bridge driver shares (the base of each device's URL query fields)."""

from __future__ import annotations

from pydantic import Field

from ...config import BackendConfig

__all__ = ["BridgeConfig"]


class BridgeConfig(BackendConfig):
    """The serial port and link timing of a handctl bridge; a device config subclasses it
    (and may give ``baud`` another default).

    :ivar port: serial device or pyserial URL, from the backend URL's path.
    :ivar baud: UART baud rate (ignored by USB CDC-ACM bridges).
    :ivar connect_timeout_s: how long ``open()`` waits for HELLO, s.
    :ivar ack_timeout_s: wait for each ACK before a resend, s.
    :ivar poll_s: longest single wait on the port, s.
    :ivar reconnect_interval_s: least time between reopen attempts after a port failure, s.
    :ivar silence_s: after this long with no frame from a configured bridge the host sends
        IDENTIFY (again every ``silence_s``): a bridge that rebooted and whose HELLO was
        lost answers with its new boot counter and is configured again, s.
    """

    port: str = Field("", description="serial device or pyserial URL, from the backend URL's path")
    baud: int = Field(115200, gt=0, description="UART baud rate (ignored by USB CDC-ACM bridges)")
    connect_timeout_s: float = Field(2.0, gt=0, description="open() waits this long for the bridge's HELLO, s")
    ack_timeout_s: float = Field(0.1, gt=0, description="wait for each ACK before resending, s")
    poll_s: float = Field(0.01, gt=0, le=1, description="longest single wait on the port, s")
    reconnect_interval_s: float = Field(0.2, gt=0, description="least time between reopen attempts, s")
    silence_s: float = Field(0.25, gt=0, le=60, description="no frame for this long: re-IDENTIFY the bridge, s")
