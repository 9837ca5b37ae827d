"""Message set of handctl's SEM Glove bridge (device kind 2).

The SEM Glove's own control unit protocol is **not publicly documented**. This is the
protocol of a bridge microcontroller that a lab places between the host and the glove's
actuator and fingertip-sensor electronics; a lab with different firmware subclasses
:class:`SEMGloveProtocol` (frame numbers, payload packing) and passes it to the driver.

======  ==========  =========  ============================================================
type    name        direction  payload (little-endian)
======  ==========  =========  ============================================================
0x40    STATE       dev->host  tick u32, flags u8 (bit 0 enabled, bit 1 watchdog tripped,
                               bit 2 sensor fault), commanded level u16 permille, applied
                               level u16 permille, fingertip force u16 mN per finger
0x41    ENABLE      host->dev  watchdog ms u16, ramp-down permille/s u16 -> ACK
0x42    DISABLE     host->dev  (empty) -> ACK; ramps to zero and unpowers the actuator
0x43    SET_ASSIST  host->dev  level u16 permille -> ACK (value: accepted level)
======  ==========  =========  ============================================================

HELLO's layout part: fingers u8, maximum level u16 permille, force full scale u16 mN,
longest watchdog u16 ms.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from ...errors import ProtocolError
from ..bridge.codec import BridgeProtocol, pack, unpack

__all__ = ["GloveLayout", "GloveState", "SEMGloveProtocol", "FINGERS"]

#: the glove's fingertip sensors, in wire order
FINGERS: tuple[str, ...] = ("thumb", "index", "middle")

FLAG_ENABLED = 0x01
FLAG_WATCHDOG = 0x02
FLAG_SENSOR_FAULT = 0x04


@dataclass(frozen=True)
class GloveLayout:
    """:ivar fingers: fingertip sensors. :ivar max_level_permille: highest accepted level.
    :ivar force_full_scale_mn: fingertip sensor saturation, mN.
    :ivar watchdog_max_ms: longest command watchdog the bridge accepts, ms."""

    fingers: int = 3
    max_level_permille: int = 1000
    force_full_scale_mn: int = 20_000
    watchdog_max_ms: int = 5000


@dataclass(frozen=True, eq=False)
class GloveState:
    """One STATE frame (levels in permille, forces in mN)."""

    tick: int
    enabled: bool
    watchdog_tripped: bool
    sensor_fault: bool
    commanded_permille: int
    applied_permille: int
    force_mn: NDArray[np.int64]


class SEMGloveProtocol(BridgeProtocol):
    """Frame types and payloads of the SEM Glove bridge."""

    NAME: ClassVar[str] = "handctl-semglove/1"
    DEVICE_KIND: ClassVar[int] = 2
    STATE: ClassVar[int] = 0x40
    ENABLE: ClassVar[int] = 0x41
    DISABLE: ClassVar[int] = 0x42
    SET_ASSIST: ClassVar[int] = 0x43

    def encode_layout(self, layout: GloveLayout) -> bytes:
        return pack("<BHHH", layout.fingers, layout.max_level_permille, layout.force_full_scale_mn,
                    layout.watchdog_max_ms, what="SEM Glove layout")

    def decode_layout(self, data: bytes) -> GloveLayout:
        fingers, max_level, full_scale, wd_max = unpack("<BHHH", data, "SEM Glove layout")
        if fingers == 0 or not 0 < max_level <= 1000 or wd_max == 0:
            raise ProtocolError(f"SEM Glove layout has an impossible value: {fingers} fingers, max level "
                                f"{max_level} permille, watchdog max {wd_max} ms")
        return GloveLayout(fingers, max_level, full_scale, wd_max)

    def encode_state(self, state: GloveState) -> bytes:
        flags = (FLAG_ENABLED * state.enabled) | (FLAG_WATCHDOG * state.watchdog_tripped) | (FLAG_SENSOR_FAULT * state.sensor_fault)
        return (pack("<IBHH", state.tick, flags, state.commanded_permille, state.applied_permille, what="STATE")
                + np.asarray(state.force_mn, "<u2").tobytes())

    def decode_state(self, payload: bytes, layout: GloveLayout) -> GloveState:
        """:raises ProtocolError: for a payload that does not fit ``layout``."""
        size = 9 + 2 * layout.fingers
        if len(payload) != size:
            raise ProtocolError(f"STATE payload for {layout.fingers} fingers must be {size} bytes, got {len(payload)}")
        tick, flags, commanded, applied = struct.unpack("<IBHH", payload[:9])
        if commanded > 1000 or applied > 1000:
            raise ProtocolError(f"STATE level above 1000 permille (commanded {commanded}, applied {applied})")
        force = np.frombuffer(payload, "<u2", offset=9).astype(np.int64)
        return GloveState(int(tick), bool(flags & FLAG_ENABLED), bool(flags & FLAG_WATCHDOG),
                          bool(flags & FLAG_SENSOR_FAULT), int(commanded), int(applied), force)

    def encode_enable(self, watchdog_ms: int, ramp_permille_per_s: int) -> bytes:
        return pack("<HH", watchdog_ms, ramp_permille_per_s, what="ENABLE")

    def decode_enable(self, payload: bytes) -> tuple[int, int]:
        wd, ramp = unpack("<HH", payload, "ENABLE")
        return int(wd), int(ramp)

    def encode_set_assist(self, level_permille: int) -> bytes:
        return pack("<H", level_permille, what="SET_ASSIST")

    def decode_set_assist(self, payload: bytes) -> int:
        (level,) = unpack("<H", payload, "SET_ASSIST")
        return int(level)
