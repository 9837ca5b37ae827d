"""The listener's calibration data: full-travel times and thresholds (thesis Table 3.2)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from ..config import VersionedModel
from ..robolimb_table import RANGE_DEG, TRAVEL_S
from ..types import DigitTravel
from .segment import MotionSegmenter

__all__ = ["NOMINAL_TIMING", "DigitTiming", "ListenerCalibration"]


#: thesis Table 3.2 at velocity 297: (open_s, close_s, range_deg)
NOMINAL_TIMING: dict[str, tuple[float, float, float]] = {
    d: (*TRAVEL_S[d], RANGE_DEG[d]) for d in TRAVEL_S
}


class DigitTiming(BaseModel):
    """One digit's row of a calibration file: full-travel times (s, at the calibration
    velocity) and range of motion (degrees). At run time the hand exposes the whole table
    as a :class:`~handctl.types.DigitTravel` (``ListenerCalibration.travel()``, ``DeviceInfo.travel``)."""

    model_config = ConfigDict(extra="forbid")

    open_s: float = Field(gt=0, le=30)
    close_s: float = Field(gt=0, le=30)
    range_deg: float = Field(gt=0, le=360)


class ListenerCalibration(VersionedModel):
    """What the current listener needs to turn motion times into closure and angle."""

    SCHEMA = "robolimb-listener-calibration"
    SCHEMA_VERSION = 1

    velocity: int = Field(default=297, ge=10, le=297, description="command velocity the times hold for")
    activity_threshold_a: float = Field(default=0.002, gt=0, description="current above this: motor driven, A")
    contact_threshold_a: float = Field(default=0.11, gt=0, description="current above this: digit blocked, A")
    rest_s: float = Field(default=0.06, gt=0, le=1.0, description="zero current this long ends a motion, s")
    digits: dict[str, DigitTiming]
    source: str = Field(default="thesis Table 3.2 (nominal)", description="how the times were obtained")

    @classmethod
    def nominal(cls) -> ListenerCalibration:
        """The thesis's Table 3.2 values, before any measurement on the user's hand."""
        return cls(digits={d: DigitTiming(open_s=o, close_s=c, range_deg=r) for d, (o, c, r) in NOMINAL_TIMING.items()})

    def travel(self) -> DigitTravel:
        """These times as the hand's :class:`~handctl.types.DigitTravel` (``DeviceInfo.travel``)."""
        return DigitTravel(open_close_s={d: (t.open_s, t.close_s) for d, t in self.digits.items()},
                           v_max=float(self.velocity), range_deg={d: t.range_deg for d, t in self.digits.items()})

    def segmenter(self, digit: str) -> MotionSegmenter:
        return MotionSegmenter(digit, activity_a=self.activity_threshold_a, contact_a=self.contact_threshold_a,
                               rest_s=self.rest_s)
