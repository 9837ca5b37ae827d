"""What reading N VL6180X sensors costs on the wire, by access pattern (pure arithmetic).

Each pattern lists one sensor's transactions per frame as ``(kind, bytes written, bytes
read)``: ``"w"`` a write, ``"wr"`` a write then read after a repeated START, ``"r"`` a
plain read (after a separate index write, as drivers without repeated START do). The
figures are floors: START/Sr/STOP one clock, each byte nine, no idle time between
transactions. ``handctl.cli.experiments.vl6180x_wire.measure_wire_cost`` measures the same on the
simulated bus with the real driver.
"""

from __future__ import annotations

from ...errors import ConfigError
from ..i2c.bus import transaction_clocks

__all__ = ["PATTERNS", "frame_cost"]

Transaction = tuple[str, int, int]

PATTERNS: dict[str, tuple[Transaction, ...]] = {
    # Adafruit's `.range` single shot: continuous-mode check, ready wait, start, interrupt
    # wait, range, clear; every read is an index write then a separate read (no Sr).
    "adafruit_single_shot": (("w", 2, 0), ("r", 0, 1), ("w", 2, 0), ("r", 0, 1), ("w", 3, 0),
                             ("w", 2, 0), ("r", 0, 1), ("w", 2, 0), ("r", 0, 1), ("w", 3, 0)),
    # continuous mode: interrupt status, range, clear, each read one repeated-START transaction
    "continuous_status_range_clear": (("wr", 2, 1), ("wr", 2, 1), ("w", 3, 0)),
    # ready known from the GPIO1 interrupt pin: range and clear only
    "interrupt_pin_range_clear": (("wr", 2, 1), ("w", 3, 0)),
    # handctl "split" readout: 0x04D..0x04F (error code + interrupt) in one read, range, clear
    "handctl_split": (("wr", 2, 3), ("wr", 2, 1), ("w", 3, 0)),
    # handctl "lean" readout: interrupt status, range, clear (error code only for 0 / 255)
    "handctl_lean": (("wr", 2, 1), ("wr", 2, 1), ("w", 3, 0)),
    # handctl "lean" with GPIO1 lines: range, clear
    "handctl_irq_lean": (("wr", 2, 1), ("w", 3, 0)),
    # handctl "block" readout: 0x04D..0x062 in one read, clear (fewest transactions, more bytes)
    "handctl_block": (("wr", 2, 22), ("w", 3, 0)),
}


def _clocks(t: Transaction) -> int:
    kind, n_w, n_r = t
    if kind == "w":
        return transaction_clocks(n_w)
    if kind == "wr":
        return transaction_clocks(n_w, n_r)
    if kind == "r":
        return transaction_clocks(0, n_r, read_only=True)
    raise ConfigError(f"unknown transaction kind {kind!r}")


def frame_cost(pattern: str, sensors: int = 16, bus_hz: float = 400_000.0, mux_selects: int = 0) -> dict[str, float]:
    """Wire cost of one frame of ``sensors`` read with ``pattern``.

    :param mux_selects: multiplexer control-byte writes per frame (one per channel visited).
    :returns: ``clocks``, ``transactions`` and ``wire_us`` per frame.
    :raises KeyError: for an unknown pattern, naming the known ones.
    """
    try:
        per_sensor = PATTERNS[pattern]
    except KeyError:
        raise KeyError(f"unknown pattern {pattern!r}; known: {sorted(PATTERNS)}") from None
    clocks = sensors * sum(_clocks(t) for t in per_sensor) + mux_selects * transaction_clocks(1)
    transactions = sensors * len(per_sensor) + mux_selects
    return {"clocks": float(clocks), "transactions": float(transactions), "wire_us": clocks / bus_hz * 1e6}
