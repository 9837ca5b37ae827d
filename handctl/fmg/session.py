"""A whole FMG session: calibrate, record rest, classify live, assist the grasp.

The protocol is the paper's (sections 3.1, 3.4, 4.1): the subject is cued through a fixed
sequence of postures; calibration and the rest recording happen during them; then every
100 ms window is classified and, with a glove attached, drives the grasp assistance.
It talks to devices only through :class:`~handctl.interfaces.FSRBand` and
:class:`~handctl.interfaces.Hand`, so the same code runs on fakes and on real bands.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError
from ..interfaces import FSRBand, Hand
from ..types import HandFault
from .assistance import AssistStep, GraspAssistant
from .calibration import BandCalibration, FMGCalibration, band_channels, calibrate_band, record, resolution
from .classifier import DecisionState, ThresholdClassifier
from .features import FeatureStream, WindowSpec

__all__ = ["CueTiming", "REST_POSTURES", "RULE_SETS", "calibration_cues", "FMGSession", "SessionLog"]

log = logging.getLogger(__name__)
Cue = Callable[[str, float], None]


@dataclass(frozen=True)
class CueTiming:
    """How long each cued posture lasts, s.

    :ivar settle_s: from a cue to the start of a measurement (reaction + movement).
    :ivar measure_s: resolution (Eq. 2) measurement per posture.
    :ivar calibrate_s: a posture held while a band's Vin is stepped.
    :ivar rest_s: the rest recording for the thresholds (paper: 5 s).
    """

    settle_s: float = 1.5
    measure_s: float = 1.0
    calibrate_s: float = 4.0
    rest_s: float = 5.0


#: where the rest recording for the thresholds is taken: ``"table"`` is the paper's (Figure 4C,
#: the hand relaxed on the table, cue posture ``"rest"``); ``"lifted"`` is the posture the tasks
#: are done in (section 4.1: arm lifted off the table, hand open and still; cue posture
#: ``"rest_lifted"``), where holding the arm up adds postural tremor the table posture lacks
REST_POSTURES = ("table", "lifted")
RestPosture = Literal["table", "lifted"]

#: named protocols + classifier settings (``FMGSession(..., **RULE_SETS[name])``):
#: ``"paper"`` is the SEM Glove paper's rest recording and rules (Eq. 4-10; the paper leaves
#: the per-band aggregation and the no-rule case open: band mean and hold, as measured in
#: docs/fmg.md); ``"improved"`` adds the changes measured one by one in docs/fmg.md
#: ("Improved rules"), chosen on development seed 98 only (never on 0-3); ``grasp_exit`` and
#: ``elbow_stay``, ``elbow_onset`` and ``grasp_turn`` were added later, chosen on tuning seeds 90-93
RULE_SETS: dict[str, dict[str, object]] = {
    "paper": {"rest_posture": "table", "k": 1.0, "aggregation": "mean", "undecided": "hold", "rest_band": "one_sided",
              "stay_fraction": 1.0, "regrasp": "any", "onset": "both", "grasp_exit": 0.0, "elbow_stay": None,
              "elbow_onset": None, "grasp_turn": False},
    "improved": {"rest_posture": "lifted", "k": 1.0, "aggregation": "mean", "undecided": "hold", "rest_band": "one_sided",
                 "stay_fraction": 0.6, "regrasp": "after_motion", "onset": "either", "grasp_exit": 0.15,
                 "elbow_stay": 0.8, "elbow_onset": 2.0, "grasp_turn": True},
}


def calibration_cues(timing: CueTiming, rest_posture: RestPosture = "table") -> list[tuple[str, str, float]]:
    """The cue sequence ``(step, posture, duration_s)`` the session follows (and a simulated subject too).

    :param rest_posture: :data:`REST_POSTURES`; the rest step's posture is ``"rest"`` (table)
        or ``"rest_lifted"`` (arm lifted, hand open).
    :raises ConfigError: for an unknown ``rest_posture``.
    """
    if rest_posture not in REST_POSTURES:
        raise ConfigError(f"rest_posture must be one of {REST_POSTURES}, got {rest_posture!r}")
    m = timing.settle_s + timing.measure_s
    return [("nu_before_open", "open", m), ("nu_before_close", "close", m),
            ("calibrate_SBw", "open", timing.calibrate_s), ("calibrate_SBe", "close", timing.calibrate_s),
            ("nu_after_open", "open", m), ("nu_after_close", "close", m),
            ("rest", "rest" if rest_posture == "table" else "rest_lifted", timing.settle_s + timing.rest_s)]


@dataclass
class SessionLog:
    """Every classified window: ``t`` (m,) window end time s, ``label`` (m,), ``slope`` and
    ``rms`` (m, C), and with a glove ``assist`` steps, ``force_n`` (m, 3), ``level`` (m,)
    and ``faults``, every fault the glove's states reported during the run (each state
    carries only the faults since the previous read, so they are kept here)."""

    t: list[float] = field(default_factory=list)
    label: list[int] = field(default_factory=list)
    slope: list[NDArray[np.float64]] = field(default_factory=list)
    rms: list[NDArray[np.float64]] = field(default_factory=list)
    assist: list[AssistStep] = field(default_factory=list)
    force_n: list[NDArray[np.float64]] = field(default_factory=list)
    level: list[float] = field(default_factory=list)
    faults: list[HandFault] = field(default_factory=list)

    def arrays(self) -> dict[str, NDArray[np.float64]]:
        out = {"t": np.asarray(self.t), "label": np.asarray(self.label, dtype=np.int64),
               "slope": np.asarray(self.slope), "rms": np.asarray(self.rms)}
        if self.force_n:
            out["force_n"] = np.asarray(self.force_n)
            out["level"] = np.asarray(self.level)
        return out


class FMGSession:
    """Calibration, thresholds and live classification (+ assistance) on real or fake devices.

    :param fsr: the open sensor bands. :param hand: an open, enabled assist-force hand, or ``None``.
    :param cue: called with ``(posture, duration_s)`` at each cue (print it for a person).
    :param k: / :param aggregation: / :param undecided: / :param rest_band: / :param stay_fraction: / :param regrasp:
        / :param onset: / :param grasp_exit: / :param elbow_stay: / :param elbow_onset:
        / :param grasp_turn:
        classifier parameters (:class:`~handctl.fmg.classifier.ThresholdClassifier`).
    :param gain_per_v: assistance gain K, level per V of net SBe RMS.
    :param rest_posture: where the rest thresholds are recorded (:data:`REST_POSTURES`).
    :param calibrate_kw: passed to :func:`~handctl.fmg.calibration.calibrate_band`.
    """

    def __init__(self, fsr: FSRBand, hand: Hand | None = None, *, timing: CueTiming | None = None, cue: Cue | None = None,
                 k: float = 1.0, aggregation: Literal["all", "any", "majority", "mean"] = "mean",
                 undecided: Literal["hold", "rest"] = "hold", rest_band: Literal["one_sided", "two_sided"] = "one_sided",
                 stay_fraction: float = 1.0, regrasp: Literal["any", "after_motion"] = "any",
                 onset: Literal["both", "either"] = "both", grasp_exit: float = 0.0, elbow_stay: float | None = None,
                 elbow_onset: float | None = None, grasp_turn: bool = False, gain_per_v: float = 0.1,
                 out_of_range: Literal["saturate", "refuse"] = "saturate",
                 calibrate_kw: dict[str, float] | None = None, rest_posture: RestPosture = "table") -> None:
        self.fsr, self.hand = fsr, hand
        self.timing = timing or CueTiming()
        self.cue = cue or (lambda posture, duration: None)
        calibration_cues(self.timing, rest_posture)  # validates it
        self.rest_posture = rest_posture
        info = fsr.info
        if not info.sample_rate_hz:
            raise ConfigError(f"{info.backend} does not report sample_rate_hz; features need it")
        self.spec = WindowSpec(sample_rate_hz=float(info.sample_rate_hz))
        self.bands = list(info.extra["bands"])
        self.band_of_channel = [int(b) for b in info.extra["band_of_channel"]]
        self.classifier = ThresholdClassifier.for_bands(self.band_of_channel, self.bands, k=k, aggregation=aggregation,
                                                        undecided=undecided, rest_band=rest_band,
                                                        stay_fraction=stay_fraction, regrasp=regrasp, onset=onset,
                                                        grasp_exit=grasp_exit, elbow_stay=elbow_stay,
                                                        elbow_onset=elbow_onset, grasp_turn=grasp_turn)
        self.gain_per_v, self.out_of_range = gain_per_v, out_of_range
        self.calibrate_kw = dict(calibrate_kw or {})
        self.calibration: FMGCalibration | None = None
        self._last_t = -np.inf

    # -- the cued protocol -----------------------------------------------------------------
    def _phase(self, posture: str, duration_s: float) -> float:
        """Cue a posture; returns the device time at which it ends."""
        frame = self.fsr.read(timeout=1.0)
        self.cue(posture, duration_s)
        return float(frame.last_timestamp) + duration_s

    def _until(self, end_s: float) -> None:
        read, limit = self.fsr.read, end_s - 1e-9
        frame = read(timeout=1.0)
        while frame.last_timestamp < limit:
            frame = read(timeout=1.0)

    def _measure(self, posture: str, duration_s: float) -> np.ndarray:
        end = self._phase(posture, duration_s)
        self._until(end - self.timing.measure_s)
        _, volts = record(self.fsr, self.timing.measure_s - 2.0 / self.spec.sample_rate_hz)
        self._until(end)
        return volts

    def calibrate(self) -> FMGCalibration:
        """Run the cued calibration and rest recording; fits the classifier.

        :returns: the calibration (save it with ``.save(path)``).
        """
        cues = {step: (posture, d) for step, posture, d in calibration_cues(self.timing, self.rest_posture)}
        info = self.fsr.info
        cols = {b: band_channels(self.band_of_channel, self.bands, b) for b in self.bands}
        before_o = self._measure(*cues["nu_before_open"])
        before_c = self._measure(*cues["nu_before_close"])
        results: dict[str, BandCalibration] = {}
        for step, band in (("calibrate_SBw", "SBw"), ("calibrate_SBe", "SBe")):
            posture, d = cues[step]
            end = self._phase(posture, d)
            self._until(end - d + self.timing.settle_s)
            results[band] = calibrate_band(self.fsr, band, posture=posture, **self.calibrate_kw)  # type: ignore[arg-type]
            if not results[band].reached:
                log.warning("band %s: only %d sensors reached the target at the maximum excitation",
                            band, results[band].sensors_at_target)
            self._until(end)
        after_o = self._measure(*cues["nu_after_open"])
        after_c = self._measure(*cues["nu_after_close"])
        for band, res in results.items():
            c = cols[band]
            res.resolution_before = resolution(before_o[:, c], before_c[:, c])
            res.resolution_after = resolution(after_o[:, c], after_c[:, c])
        # Rest (Figure 4C) for the thresholds, Eq. 4-6.
        posture, d = cues["rest"]
        end = self._phase(posture, d)
        self._until(end - self.timing.rest_s)
        _, volts = record(self.fsr, self.timing.rest_s - 2.0 / self.spec.sample_rate_hz)
        stream = FeatureStream(volts.shape[1], self.spec)
        self.classifier.fit(stream.push(volts).slope)
        self._until(end)
        kw = self.calibrate_kw
        self.calibration = FMGCalibration(
            backend=info.backend, channels=list(info.channels), bands=self.bands, band_of_channel=self.band_of_channel,
            target_v=float(kw.get("target_v", 1.5)), min_sensors=int(kw.get("min_sensors", 3)), results=results,
            xi_max=self.classifier.xi_max_.tolist(), xi_min=self.classifier.xi_min_.tolist(), rest_posture=self.rest_posture,
            classifier={k: (list(v) if isinstance(v, tuple) else v) for k, v in self.classifier.get_params().items()})
        return self.calibration

    # -- live -------------------------------------------------------------------------------
    def run(self, duration_s: float, *, on_window: Callable[[float, int], None] | None = None) -> SessionLog:
        """Classify (and assist) for ``duration_s`` of device time.

        The assistance is released when the run ends; if anything stops it early (a band
        timing out, a refused command), the hand is stopped before the error propagates.

        :raises ConfigError: before :meth:`calibrate`.
        :raises DeviceTimeoutError: when the bands stop delivering frames.
        """
        if not hasattr(self.classifier, "xi_max_"):
            raise ConfigError("calibrate() first: the classifier has no rest thresholds")
        n_ch = len(self.band_of_channel)
        stream = FeatureStream(n_ch, self.spec)
        elbow = band_channels(self.band_of_channel, self.bands, "SBe")
        assistant = None
        if self.hand is not None:
            assistant = GraspAssistant(self.hand, elbow_channels=elbow, gain_per_v=self.gain_per_v,
                                       out_of_range=self.out_of_range)
        out = SessionLog()
        try:
            self._loop(duration_s, stream, assistant, out, on_window)
        except BaseException:
            # Whatever stopped the loop (a lost band, a refused command, Ctrl-C), the
            # glove must not keep squeezing: stop it, then let the error through.
            if self.hand is not None:
                try:
                    self.hand.stop()
                except Exception:  # the original error matters more
                    log.exception("could not stop %s after the session failed", self.hand.info.backend)
            raise
        if assistant is not None and self.hand is not None and self.hand.is_enabled:
            # a hand disabled meanwhile (its bridge rebooted, a watchdog trip) assists no
            # more and would refuse the command: the run's log must not be lost to that
            self.hand.set_assist_level(assistant.low)
        return out

    def _loop(self, duration_s: float, stream: FeatureStream, assistant: GraspAssistant | None, out: SessionLog,
              on_window: Callable[[float, int], None] | None) -> None:
        decisions = DecisionState()
        end = -np.inf
        g = self.spec.block
        while True:
            frame = self.fsr.read(timeout=1.0)  # a block: every sample since the previous read
            if not np.isfinite(end):
                end = frame.timestamp + duration_s
            base = stream.samples_seen
            feats = stream.push(frame.voltage_v)
            times = frame.sample_times() if len(feats) else None
            for j in range(len(feats)):
                assert times is not None
                t = float(times[int(feats.end_sample[j]) - 1 - base])  # the window's last sample
                label = int(self.classifier.predict(feats.slope[j], state=decisions)[0])
                out.t.append(t)
                out.label.append(label)
                out.slope.append(feats.slope[j])
                out.rms.append(feats.rms[j])
                if assistant is not None and self.hand is not None:
                    out.assist.append(assistant.update(feats.rms[j], label, t))
                    state = self.hand.read()
                    out.faults.extend(state.faults)
                    out.force_n.append(np.asarray(state.force_n if state.force_n is not None else np.full(3, np.nan)))
                    out.level.append(float(state.assist_level if state.assist_level is not None else np.nan))
                if on_window is not None:
                    on_window(t, label)
            # stop at the first block boundary (g samples) whose last sample is at or past the
            # end: windows end on block boundaries, so the run's last window is never cut off
            boundary = (stream.samples_seen // g) * g - 1 - base  # its index in this frame
            if 0 <= boundary and frame.timestamp + boundary / frame.sample_rate_hz >= end:
                return
