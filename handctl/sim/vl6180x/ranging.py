"""What one VL6180X range measurement returns and how long it takes (datasheet model).

A pure function of the target and the configuration registers, used by
:class:`~handctl.sim.vl6180x.model.SimVL6180X`. Timing: 3.2 ms pre-calibration, then convergence
until enough return photons are counted (set by the return signal rate, capped at
``SYSRANGE__MAX_CONVERGENCE_TIME``), then readout averaging ``1.3 ms + 64.5 us x
READOUT__AVERAGING_SAMPLE_PERIOD``. The return rate falls with the square of the
distance and rises with reflectance; the constants put the datasheet's example (a 3 %
target at 50 mm) at 4.35 ms of convergence.

Past its range the chip does not report a valid large value: AN4545 (Rev 1, Table 1, "Range
error codes") gives valid results as 0-200 mm and the raw and final ranging-algorithm
overflows (codes 13 and 15, RESULT__RANGE_VAL 255) as occurring "typically around
200 mm". With range scaling the limit moves out; ST's VL6180x API gives the hardware limit
at each scaling factor as 185 / 370 / 580 mm (``UpperLimitLookUP`` in vl6180x_api.c, used
to clip its DMax estimate). The model overflows past :data:`RANGE_LIMIT_MM`: 200 mm at 1x
(the application note's figure, of which ST's 185 is a conservative clip), 370 mm at 2x,
580 mm at 3x: code 13 when the raw range (before the part-to-part offset) is past it,
code 15 when only the offset range is.
"""

from __future__ import annotations

import math

__all__ = ["range_measurement", "return_rate_mcps", "range_limit_mm", "PRECAL_S", "RANGE_LIMIT_MM"]

PRECAL_S = 3.2e-3
# Return signal rate (Mcps) = _RATE_K x reflectance x (50 mm / d)^2, and convergence needs
# _CONV_COUNTS / rate ms: 4.35 ms for a 3 % target at 50 mm, as the datasheet's example.
_RATE_K = 40.0
_CONV_MS_MCPS = 4.35 * _RATE_K * 0.03
EARLY_ESTIMATE_S = 0.5e-3
#: farthest valid range per scaling factor, mm (see the module docstring for the sources)
RANGE_LIMIT_MM = {1: 200.0, 2: 370.0, 3: 580.0}


def range_limit_mm(scale: float) -> float:
    """The overflow distance at range scaling ``scale`` (1, 2, 3; others scale 1x's)."""
    return RANGE_LIMIT_MM.get(int(scale), 200.0 * scale) if float(scale).is_integer() else 200.0 * scale


def _fix97(value: int) -> float:
    """A 9.7 fixed-point Mcps register value."""
    return value / 128.0


def return_rate_mcps(distance_mm: float | None, reflectance: float) -> float:
    """Return signal rate, Mcps (0 with nothing in the field)."""
    if distance_mm is None or not math.isfinite(distance_mm):
        return 0.0
    return _RATE_K * reflectance * (50.0 / max(distance_mm, 1.0)) ** 2


def range_measurement(distance_mm: float | None, reflectance: float, ambient_mcps: float, *, bias_mm: float,
                      fault: int | None, scale: float, offset: int, max_convergence_ms: int, averaging_period: int,
                      checks: int, early_threshold: int, ignore_threshold: int,
                      ambient_mult: int) -> tuple[int, int, int, int, float]:
    """One measurement: ``(error code, RANGE_VAL, RANGE_RAW, RETURN_RATE register, duration s)``.

    :param bias_mm: uncorrected error of this sample (part bias + noise), mm.
    :param fault: a system error 1..5 to report, or None.
    :param scale: range scaling factor (1, 2, 3).
    :param offset: signed ``PART_TO_PART_RANGE_OFFSET`` (scaled units).
    :param checks: ``SYSRANGE__RANGE_CHECK_ENABLES`` (bit0 early convergence, bit1 range
        ignore, bit4 SNR); thresholds are the raw 9.7 fixed-point registers, the ambient
        multiplier the raw 4.4 fixed-point register.
    """
    averaging_s = 1.3e-3 + 64.5e-6 * averaging_period
    max_conv_s = max_convergence_ms * 1e-3
    rate = return_rate_mcps(distance_mm, reflectance)
    conv_s = math.inf if rate <= 0 else _CONV_MS_MCPS / rate * 1e-3
    raw_val, value, rate_reg = 255, 255, min(int(rate * 128), 0xFFFF)
    duration = PRECAL_S + min(conv_s, max_conv_s) + averaging_s
    if fault is not None:
        return fault, value, raw_val, rate_reg, duration
    if checks & 0x01 and early_threshold and rate < _fix97(early_threshold):
        return 6, value, raw_val, rate_reg, PRECAL_S + EARLY_ESTIMATE_S
    if conv_s > max_conv_s:
        return 7, value, raw_val, rate_reg, duration
    if checks & 0x02 and rate < _fix97(ignore_threshold):
        return 8, value, raw_val, rate_reg, duration
    if checks & 0x10 and ambient_mcps * (ambient_mult / 16.0) > rate:
        return 11, value, raw_val, rate_reg, duration
    assert distance_mm is not None
    raw = round((distance_mm + bias_mm) / scale)
    final = raw + offset
    limit = range_limit_mm(scale) / scale  # in RESULT__RANGE_VAL units
    if raw < 0:
        return 12, 0, 0, rate_reg, duration
    if raw > limit:
        return 13, 255, 255, rate_reg, duration
    if final < 0:
        return 14, 0, raw, rate_reg, duration
    if final > limit:
        return 15, 255, raw, rate_reg, duration
    return 0, final, raw, rate_reg, duration
