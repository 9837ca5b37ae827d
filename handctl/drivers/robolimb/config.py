"""Options of the ``robolimb+can`` backend (validated from the URL query string)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ...config import BackendConfig

__all__ = ["RoboLimbConfig"]


class RoboLimbConfig(BackendConfig):
    """Options of ``robolimb+can://<interface>/<channel>?...``."""

    interface: str = Field(default="pcan", min_length=1, description="python-can interface name")
    channel: str = Field(default="PCAN_USBBUS1", min_length=1, description="adapter channel")
    bitrate: int = Field(default=1_000_000, gt=0, description="bit/s; the hand runs at 1 Mbit/s")
    watchdog_s: float = Field(default=0.5, gt=0, le=10, description="stop every digit after this long without a command, s")
    feedback_timeout_s: float = Field(default=0.1, gt=0, le=5, description="a digit without feedback this long is lost, s")
    service_period_s: float = Field(default=0.005, gt=0, le=0.1, description="period of the watchdog/feedback checks, s")
    send_retries: int = Field(default=2, ge=0, le=10, description="extra attempts after a failed send")
    send_timeout_s: float = Field(default=0.01, gt=0, le=1, description="timeout of one send, s")
    current_alignment: Literal["right", "left"] = Field(default="right", description="12-bit current position in its field")
    receive: Literal["auto", "notifier", "poll"] = Field(
        default="auto", description="notifier thread, or drain the bus on each service tick (auto: poll on a SimClock)")
    rotator_delay_s: float = Field(default=0.3, ge=0, le=5, description="gap between thumb and rotator in open_all/close_all, s")
    stop_on_feedback_loss: bool = Field(default=True, description="stop a digit whose feedback is lost")
    open_timeout_s: float = Field(
        default=0.5, ge=0, le=10,
        description="open() waits this long for feedback from every digit (0: do not wait, open() then proves nothing), s")
    serial_timeout_s: float = Field(
        default=0.1, ge=0, le=5, description="open() waits this long for the serial-number answer (0: do not ask), s")
    calibration: str | None = Field(default=None, description="path of a listener calibration JSON")
