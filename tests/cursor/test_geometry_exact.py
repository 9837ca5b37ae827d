"""The grasp geometry's fast paths give the bits the numpy originals gave (issue 16 part 6)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.cli.experiments.cursor_trials import _rotation_plan
from handctl.cursor.grasps import _unit, angle_deg, rotate_about_object

from .geometry_reference import (
    angle_deg_reference,
    rotate_about_object_reference,
    rotation_plan_reference,
    unit_reference,
)

coord = st.floats(-1e3, 1e3, allow_nan=False).filter(lambda v: abs(v) > 1e-6 or v == 0.0)
vectors = st.tuples(coord, coord, coord).filter(lambda v: any(c != 0.0 for c in v))
angles = st.floats(-720.0, 720.0, allow_nan=False)


def _bits(x: object) -> bytes:
    return np.asarray(x, dtype=np.float64).tobytes()


@settings(max_examples=300, deadline=None)
@given(a=vectors, b=vectors, rx=angles, rz=angles, as_view=st.booleans())
def test_unit_angle_and_rotation_are_bit_identical(a: tuple[float, float, float], b: tuple[float, float, float],
                                                     rx: float, rz: float, as_view: bool) -> None:
    # a column of a matrix: a strided view, as the norm's ravel sees it
    va = np.array([a, b, a]).T[:, 0] if as_view else a
    assert _bits(_unit(va)) == _bits(unit_reference(va))
    assert _bits(angle_deg(va, b)) == _bits(angle_deg_reference(va, b))
    assert _bits(rotate_about_object(va, rx, rz)) == _bits(rotate_about_object_reference(va, rx, rz))
    # twice: the cached rotation matrices give the same product again
    assert _bits(rotate_about_object(b, rx, rz)) == _bits(rotate_about_object_reference(b, rx, rz))
    assert _bits(rotate_about_object(b, rx, rz)) == _bits(rotate_about_object_reference(b, rx, rz))


def test_clipping_and_nan_behave_as_np_clip() -> None:
    v = (1.0, 1e-17, 0.0)  # cosines that round just past 1 are clipped, not an acos domain error
    assert angle_deg(v, v) == angle_deg_reference(v, v) == 0.0
    assert angle_deg(v, (-1.0, 0.0, 0.0)) == angle_deg_reference(v, (-1.0, 0.0, 0.0)) == 180.0
    nan = (math.nan, 0.0, 0.0)
    assert math.isnan(angle_deg(nan, v)) and math.isnan(angle_deg_reference(nan, v))


@settings(max_examples=6, deadline=None)
@given(base=vectors, desired=vectors, demo_rx=st.floats(0, 359.9), demo_rz=st.floats(0, 359.9))
def test_rotation_plan_picks_what_the_reference_grid_picks(base: tuple[float, float, float],
                                                            desired: tuple[float, float, float],
                                                            demo_rx: float, demo_rz: float) -> None:
    b = tuple(float(c) for c in unit_reference(base))
    want = rotation_plan_reference(b, demo_rx, demo_rz, np.asarray(desired))
    plan = _rotation_plan(SimpleNamespace(demo_base=b, demo_rx_deg=demo_rx, demo_rz_deg=demo_rz), np.asarray(desired))
    assert (plan.rx_deg, plan.rz_deg) == want


def test_demonstration_rotation_turns_the_palm_onto_the_target_by_hand() -> None:
    import pytest

    from handctl.cursor.grasps import demonstration_rotation
    from handctl.errors import ConfigError

    # (1, 0, 0) is unchanged by a turn about x; a quarter turn about z makes it (0, 1, 0), and
    # the least forward turning from (0, 0) spends nothing on x
    assert demonstration_rotation((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)) == (0.0, 90.0)
    # the guides turn forward only: from rz = 100 the way to 90 is 350 degrees, still the only one
    assert demonstration_rotation((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), current_rz_deg=100.0) == (0.0, 90.0)
    # (0, 0, 1) is unchanged by any turn about z, so rz stays where it is; every turn about x
    # moves it, so rx must come round to 0 (forward from 30: 330 degrees)
    assert demonstration_rotation((0.0, 0.0, 1.0), (0.0, 0.0, 1.0), current_rx_deg=30.0, current_rz_deg=40.0) == (0.0, 40.0)
    with pytest.raises(ConfigError):
        demonstration_rotation((0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
