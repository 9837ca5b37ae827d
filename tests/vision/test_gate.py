"""The cascade's gate: an independent window search, the physical facts it rests on, and
the cascade's decodes with and without it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from handctl.sim.qr_scene import ViewConditions, render_view
from handctl.vision import decoders

pytest.importorskip("cv2")
pytest.importorskip("zxingcpp")


def _reference(grey: np.ndarray, window: int = decoders.GATE_WINDOW_PX) -> bool:
    """Every full window, by brute force, in exact integer arithmetic."""
    g = grey.astype(np.int64)
    w = np.lib.stride_tricks.sliding_window_view(g, (min(window, g.shape[0]), min(window, g.shape[1])))
    return bool(np.any(w.max(axis=(-2, -1)) + 1 >= 2 * (w.min(axis=(-2, -1)) + 1)))


@settings(max_examples=200, deadline=None)
@given(base=st.integers(0, 255), spread=st.integers(0, 255),
       image=arrays(np.uint8, st.tuples(st.integers(16, 48), st.integers(16, 48)), elements=st.integers(0, 255)))
def test_gate_equals_a_brute_force_window_search(base: int, spread: int, image: np.ndarray) -> None:
    # squeeze the image into [base, base + spread] so both sides of the 2x line are well visited
    g = np.clip(base + (image.astype(np.int64) * spread) // 255, 0, 255).astype(np.uint8)
    assert decoders.shows_print_contrast(g) == _reference(g)


def test_the_two_x_line_exactly() -> None:
    for lo in range(0, 128):
        g = np.full((24, 24), lo, np.uint8)
        g[9, 5] = 2 * lo + 1  # (max + 1) == 2 (min + 1): passes
        assert decoders.shows_print_contrast(g)
        g[9, 5] = 2 * lo  # one level short
        assert not decoders.shows_print_contrast(g)


def test_every_frame_the_full_cascade_decodes_passes_and_the_plain_table_does_not() -> None:
    full = decoders.CascadeDecoder(gate=False)
    rng = np.random.default_rng(2024)
    decoded_after_raw = 0
    for light in (1.0, 0.4, 0.15):
        for blur in (0.0, 1.0, 2.0, 3.0, 4.0):
            for distance in (0.14, 0.25, 0.4):
                cond = ViewConditions(distance_m=distance, light=light, light_gradient=0.5, blur_px=blur, noise=3.0,
                                      yaw_deg=float(rng.uniform(-25, 25)), roll_deg=float(rng.uniform(-180, 180)))
                frame, _ = render_view("handctl:grip/power", cond, rng)
                if full.decode(frame):
                    assert decoders.shows_print_contrast(frame[..., 0]), (light, blur, distance)
                    decoded_after_raw += full.last_stage != "raw"
    assert decoded_after_raw >= 3  # the clean-up stages were exercised, not only the raw one
    for light, gradient in ((1.0, 0.0), (0.6, 0.3), (1.2, 0.5)):
        table, _ = render_view(None, ViewConditions(light=light, light_gradient=gradient, noise=3.0), rng)
        assert not decoders.shows_print_contrast(table[..., 0])
    # a very dim, noisy frame of nothing is let through (the gate only ever costs time there)
    dim, _ = render_view(None, ViewConditions(light=0.1, noise=6.0), rng)
    assert decoders.shows_print_contrast(dim[..., 0])


def test_gated_cascade_decodes_what_the_full_cascade_decodes() -> None:
    gated, full = decoders.CascadeDecoder(), decoders.CascadeDecoder(gate=False)
    rng = np.random.default_rng(77)
    seen_gated = 0
    for k in range(16):
        payload = None if k % 4 == 0 else "handctl:grip/lateral"
        cond = ViewConditions(distance_m=0.2 + 0.05 * k, blur_px=(0.0, 1.5, 2.5, 3.0)[k % 4], noise=3.0,
                              light=0.5 + 0.03 * k, light_gradient=0.3, yaw_deg=5.0 * (k % 5))
        frame, _ = render_view(payload, cond, rng)
        a, b = gated.decode(frame), full.decode(frame)
        assert [d.payload for d in a] == [d.payload for d in b]
        assert all(np.array_equal(x.corners_px, y.corners_px) for x, y in zip(a, b, strict=True))
        assert gated.last_stage == full.last_stage and not full.last_gated
        seen_gated += gated.last_gated
    assert seen_gated >= 4  # at least the four table frames (and far, blurred labels nothing reads)
