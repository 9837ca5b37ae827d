"""How the shipped grip files were derived from target closures and Table 3.2.

Each grip of the library is specified by the closure (0 open .. 1 closed) every digit
has in its pre-shape, which digits close, and (triple-step) how far the click moves.
The XML timings follow from the thesis's Table 3.2 travel times at velocity 297:

* a command bound for an intermediate closure lasts exactly ``|delta| * travel``;
* a command bound for an end stop (closure 0 or 1) lasts ``EXTREME_MARGIN`` times the
  travel it needs: the digit stalls harmlessly at its stop, and the margin absorbs
  unit-to-unit spread of the travel times (the thesis's own calibration used 1.5x);
* the pre-shape runs from a fully open hand, so open digits get no command (thesis
  section 3.4.1), except in the open palm, whose whole purpose is to open;
* close moves the active digits to 1; open moves them back to their pre-shape closure;
* a click presses its digits by ``click_depth`` and, after ``GAP_MS`` (the thesis's
  minimum spacing of two motions of one digit), releases them by the same closure.

Times are rounded to whole milliseconds; the closures the files *describe*
(:meth:`~handctl.grips.model.Grip.described_closures`) are computed from the rounded
times. ``python -m handctl.grips.derivation DIR`` rewrites the library into ``DIR``;
a test checks the shipped files equal this derivation.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..types import DigitMotion
from .model import DigitCommand, Grip, GripCategory, GripStep
from .timing import DIGITS, V_MAX, DigitTravel

__all__ = ["GripSpec", "LIBRARY_SPECS", "derive_grip", "derive_library", "EXTREME_MARGIN", "GAP_MS"]

EXTREME_MARGIN = 1.2
GAP_MS = 500
_EPS = 1e-9


@dataclass(frozen=True)
class GripSpec:
    """Target description of one grip (digit -> closure; unspecified digits are open)."""

    name: str
    title: str
    category: GripCategory
    preshape: Mapping[str, float]
    closes: tuple[str, ...] = ()
    click: tuple[str, ...] = ()
    click_depth: float = 0.0
    taxonomy: str = ""
    object: str = ""
    qr: str = ""
    open_all: bool = False
    extra: Mapping[str, str] = field(default_factory=dict)


def _ms(seconds: float) -> int:
    return max(1, int(round(seconds * 1000.0)))


def _move(digit: str, start: float, target: float, travel: DigitTravel, start_ms: int = 0) -> DigitCommand | None:
    delta = target - start
    if abs(delta) < _EPS:
        return None
    seconds = travel.seconds_for(digit, delta)
    if target <= _EPS or target >= 1 - _EPS:
        seconds *= EXTREME_MARGIN
    motion = DigitMotion.CLOSE if delta > 0 else DigitMotion.OPEN
    return DigitCommand(digit=DIGITS.index(digit) + 1, state=motion, velocity=V_MAX, start_ms=start_ms,
                        send_ms=_ms(seconds))


def _step(cmds: list[DigitCommand | None]) -> GripStep:
    return GripStep(commands=tuple(c for c in cmds if c is not None))


def derive_grip(spec: GripSpec, travel: DigitTravel | None = None) -> Grip:
    """The grip whose files realise ``spec`` (see the module docstring for the rules)."""
    tr = travel or DigitTravel()
    shape = {d: float(spec.preshape.get(d, 0.0)) for d in DIGITS}
    if spec.open_all:
        pre = _step([DigitCommand(digit=i + 1, state=DigitMotion.OPEN, velocity=V_MAX, start_ms=0,
                                  send_ms=_ms(EXTREME_MARGIN * tr.full_s(d, DigitMotion.OPEN))) for i, d in enumerate(DIGITS)])
    else:
        pre = _step([_move(d, 0.0, shape[d], tr) for d in DIGITS])
    close = _step([_move(d, shape[d], 1.0, tr) for d in spec.closes])
    opened = _step([_move(d, 1.0, shape[d], tr) for d in spec.closes])
    click = None
    if spec.click:
        press = [_move(d, shape[d], shape[d] + spec.click_depth, tr) for d in spec.click]
        release_at = max(c.end_ms for c in press if c is not None) + GAP_MS
        release = [_move(d, shape[d] + spec.click_depth, shape[d], tr, release_at) for d in spec.click]
        click = _step(press + release)
    return Grip(name=spec.name, title=spec.title, category=spec.category, taxonomy=spec.taxonomy,
                object=spec.object, qr_payload=spec.qr, preshape=pre, close=close, open=opened, click=click)


_P, _T2, _T3 = GripCategory.PASSIVE, GripCategory.TWO_STEP, GripCategory.TRIPLE_STEP
_FINGERS = ("index", "middle", "ring", "little")

#: the nine grips of thesis Table 3.1 (with their objects and QR codes 1..9), then the
#: precision pinch and tripod variants of Appendix A (QR 10..15)
LIBRARY_SPECS: tuple[GripSpec, ...] = (
    GripSpec("cylindrical", "cylindrical", _T2, {"thumb": 0.1, "rotator": 1.0},
             closes=("thumb", *_FINGERS), taxonomy="cylindrical", object="cup", qr="1"),
    GripSpec("lateral", "lateral", _T2, {"index": 0.55, "middle": 1.0, "ring": 1.0, "little": 1.0, "rotator": 0.0},
             closes=("thumb",), taxonomy="lateral", object="fork", qr="2"),
    GripSpec("chuck_closed", "chuck closed (standard tripod closed)", _T2,
             {"ring": 1.0, "little": 1.0, "rotator": 1.0}, closes=("thumb", "index", "middle"),
             taxonomy="tripod", object="crisps", qr="3"),
    GripSpec("standard_pinch_opened", "standard precision pinch opened", _T2, {"rotator": 1.0},
             closes=("thumb", "index"), taxonomy="pinch", object="keys", qr="4"),
    GripSpec("mouse", "mouse", _T3,
             {"thumb": 0.35, "index": 0.25, "middle": 0.25, "ring": 0.3, "little": 0.3, "rotator": 0.6},
             closes=("thumb", "middle", "ring", "little"), click=("index",), click_depth=0.15,
             object="mouse", qr="5"),
    GripSpec("cover", "donning or doffing a cover", _P,
             {"thumb": 0.6, "index": 0.35, "middle": 0.35, "ring": 0.35, "little": 0.35, "rotator": 1.0},
             object="glove", qr="6"),
    GripSpec("index_point", "index point", _P,
             {"thumb": 0.65, "middle": 1.0, "ring": 1.0, "little": 1.0, "rotator": 1.0}, object="keyboard", qr="7"),
    GripSpec("open_palm", "open palm", _P, {}, open_all=True, object="plate", qr="8"),
    GripSpec("two_finger_trigger", "two finger trigger", _T3,
             {"thumb": 0.3, "index": 0.3, "middle": 0.3, "rotator": 1.0},
             closes=("thumb", "ring", "little"), click=("index", "middle"), click_depth=0.4,
             object="spray", qr="9"),
    GripSpec("standard_pinch_closed", "standard precision pinch closed", _T2,
             {"middle": 1.0, "ring": 1.0, "little": 1.0, "rotator": 1.0}, closes=("thumb", "index"),
             taxonomy="pinch", qr="10"),
    GripSpec("thumb_pinch_opened", "thumb precision pinch opened", _T2, {"thumb": 0.5, "rotator": 1.0},
             closes=("index",), taxonomy="pinch", qr="11"),
    GripSpec("thumb_pinch_closed", "thumb precision pinch closed", _T2,
             {"thumb": 0.5, "middle": 1.0, "ring": 1.0, "little": 1.0, "rotator": 1.0}, closes=("index",),
             taxonomy="pinch", qr="12"),
    GripSpec("standard_tripod_opened", "standard tripod opened", _T2, {"rotator": 1.0},
             closes=("thumb", "index", "middle"), taxonomy="tripod", qr="13"),
    GripSpec("thumb_tripod_opened", "thumb tripod opened", _T2, {"thumb": 0.5, "rotator": 1.0},
             closes=("index", "middle"), taxonomy="tripod", qr="14"),
    GripSpec("thumb_tripod_closed", "thumb tripod closed", _T2,
             {"thumb": 0.5, "ring": 1.0, "little": 1.0, "rotator": 1.0}, closes=("index", "middle"),
             taxonomy="tripod", qr="15"),
)


def derive_library(travel: DigitTravel | None = None) -> list[Grip]:
    """Every grip of :data:`LIBRARY_SPECS`, derived."""
    return [derive_grip(s, travel) for s in LIBRARY_SPECS]


def main(argv: list[str] | None = None) -> int:
    """Write the derived library into the directory given (one sub-directory per grip)."""
    from .xmlio import save_grip

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m handctl.grips.derivation DIR", file=sys.stderr)
        return 2
    for grip in derive_library():
        save_grip(grip, Path(args[0]) / grip.name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
