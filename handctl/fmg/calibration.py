"""FSR band calibration (SEM Glove paper, section 3.1, Eq. 1-2).

Each band's amplifier gives ``Vout = (1 + Rref / Rfsr) * Vin``; with ``Rref`` fixed, the
excitation ``Vin`` sets the band's sensitivity. Calibration raises a band's ``Vin`` step by
step, from a low start, until at least ``min_sensors`` (3) of its sensors read at least
``target_v`` (the paper's threshold, 1.5 V) while the subject holds the band's posture:
**open hand for SBw, closed hand for SBe**. The resolution figure of Eq. 2,

    nu = |mean(V_O) - mean(V_C)| / max(std(V_O), std(V_C)),

with ``V_O``/``V_C`` the band's net voltage (sum over its sensors) with the hand held open
and closed, says how well the band separates the two postures; it is measured before and
after. The result is saved as a versioned JSON document (:class:`FMGCalibration`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field

from ..config import VersionedModel
from ..errors import ConfigError
from ..interfaces import FSRBand

__all__ = ["record", "band_channels", "resolution", "BandCalibration", "FMGCalibration", "calibrate_band"]


def record(fsr: FSRBand, duration_s: float, *, timeout: float | None = 1.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Read blocks until they span ``duration_s`` of device time (whole blocks are kept).

    :returns: ``(timestamps (n,), volts (n, C))``, every sample read.
    :raises DeviceTimeoutError: when a block does not arrive within ``timeout``.
    """
    read = fsr.read
    frame = read(timeout=timeout)
    start, frames = frame.timestamp, [frame]
    limit = duration_s - 1e-9
    while frame.last_timestamp - start < limit:
        frame = read(timeout=timeout)
        frames.append(frame)
    volts = np.vstack([f.voltage_v for f in frames])
    if volts.shape[0] == len(frames):  # one sample per frame: its time is the frame's timestamp (+ 0 / rate)
        return np.array([f.timestamp + 0.0 for f in frames]), volts
    return np.concatenate([f.sample_times() for f in frames]), volts


def band_channels(band_of_channel: Sequence[int], bands: Sequence[str], band: str) -> list[int]:
    """Column indices of ``band``'s sensors.

    :raises ConfigError: for an unknown band.
    """
    if band not in bands:
        raise ConfigError(f"unknown band {band!r}; bands are {list(bands)}")
    code = list(bands).index(band)
    return [i for i, b in enumerate(band_of_channel) if int(b) == code]


def resolution(v_open: ArrayLike, v_closed: ArrayLike) -> float:
    """Eq. 2 on a band's net voltage: ``(n,)`` nets or ``(n, C)`` per-sensor volts (summed).

    :raises ConfigError: fewer than 2 samples in either posture.
    """
    o, c = np.asarray(v_open, dtype=np.float64), np.asarray(v_closed, dtype=np.float64)
    o = o.sum(axis=1) if o.ndim == 2 else o
    c = c.sum(axis=1) if c.ndim == 2 else c
    if o.size < 2 or c.size < 2:
        raise ConfigError("resolution needs at least 2 samples of each posture")
    spread = max(float(o.std()), float(c.std()))
    diff = abs(float(o.mean()) - float(c.mean()))
    return diff / spread if spread > 0 else math.inf


class BandCalibration(BaseModel):
    """One band's calibration.

    :ivar excitation_v: the Vin chosen, V. :ivar reached: whether ``min_sensors`` reached
        ``target_v`` within the device's limit (if not, ``excitation_v`` is that limit).
    :ivar sensors_at_target: how many did. :ivar steps: Vin values tried.
    :ivar resolution_before: / :ivar resolution_after: Eq. 2 at the old and new Vin.
    """

    model_config = ConfigDict(extra="forbid")

    band: str
    posture: str
    excitation_v: float = Field(gt=0)
    reached: bool
    sensors_at_target: int = Field(ge=0)
    steps: int = Field(ge=1)
    resolution_before: float | None = None
    resolution_after: float | None = None


class FMGCalibration(VersionedModel):
    """A saved calibration: band excitations, resolutions and (after the rest recording)
    the classifier's rest thresholds. Load with ``FMGCalibration.load(path)``."""

    SCHEMA = "handctl.fmg.calibration"
    SCHEMA_VERSION = 1

    backend: str
    channels: list[str]
    bands: list[str]
    band_of_channel: list[int]
    target_v: float = Field(gt=0)
    min_sensors: int = Field(ge=1)
    results: dict[str, BandCalibration]
    #: thresholds of :class:`~handctl.fmg.classifier.ThresholdClassifier` (signal V/s per channel)
    xi_max: list[float] | None = None
    xi_min: list[float] | None = None
    classifier: dict[str, object] | None = None
    #: where the rest for the thresholds was recorded (``handctl.fmg.session.REST_POSTURES``)
    rest_posture: str = "table"

    def excitation(self) -> dict[str, float]:
        """Vin per band, V, to re-apply with ``FSRBand.set_excitation``."""
        return {b: r.excitation_v for b, r in self.results.items()}

    def apply(self, fsr: FSRBand) -> None:
        """Set every band's Vin on ``fsr``.

        :raises ConfigError: the device's channels differ from the calibrated ones.
        """
        if list(fsr.info.channels) != self.channels:
            raise ConfigError(f"calibration is for channels {self.channels}, the device has {list(fsr.info.channels)}")
        for band, volts in self.excitation().items():
            fsr.set_excitation(band, volts)


def calibrate_band(fsr: FSRBand, band: str, *, posture: str, target_v: float = 1.5, min_sensors: int = 3,
                   start_v: float = 0.02, step_v: float = 0.01, dwell_s: float = 0.05,
                   settle_s: float = 0.01) -> BandCalibration:
    """Raise ``band``'s Vin from ``start_v`` by ``step_v`` until ``min_sensors`` read >= ``target_v``.

    The subject must hold ``posture`` meanwhile. At each step the device settles for
    ``settle_s`` and the band is averaged over ``dwell_s``.

    :raises ConfigError: bad parameters or a band with fewer sensors than ``min_sensors``.
    :raises CommandRangeError: ``start_v`` outside the device's excitation limits.
    """
    info = fsr.info
    cols = band_channels(info.extra["band_of_channel"], info.extra["bands"], band)
    if len(cols) < min_sensors:
        raise ConfigError(f"band {band} has {len(cols)} sensors, fewer than min_sensors={min_sensors}")
    if not (step_v > 0 and target_v > 0 and dwell_s > 0):
        raise ConfigError("step_v, target_v and dwell_s must be positive")
    _, hi = info.limit("excitation_v")
    vin, steps = float(start_v), 0
    while True:
        fsr.set_excitation(band, vin)
        steps += 1
        record(fsr, settle_s)
        _, volts = record(fsr, dwell_s)
        count = int(np.sum(volts[:, cols].mean(axis=0) >= target_v))
        if count >= min_sensors:
            return BandCalibration(band=band, posture=posture, excitation_v=vin, reached=True, sensors_at_target=count,
                                   steps=steps)
        nxt = round(vin + step_v, 9)
        if nxt > hi:
            return BandCalibration(band=band, posture=posture, excitation_v=vin, reached=False,
                                   sensors_at_target=count, steps=steps)
        vin = nxt

