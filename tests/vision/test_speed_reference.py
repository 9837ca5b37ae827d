"""The faster QR renderer and decoder cascade give exactly what the reference versions gave."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.sim.qr_scene import RenderBuffers, ViewConditions, render_view
from handctl.vision import decoders

from .render_reference import grey_reference, render_view_reference, wiener_deblur_reference

conditions = st.builds(
    ViewConditions, distance_m=st.floats(0.08, 1.2), yaw_deg=st.floats(-50, 50), pitch_deg=st.floats(-40, 40),
    roll_deg=st.floats(-90, 90), offset=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
    blur_px=st.sampled_from([0.0, 0.4, 1.3, 2.0, 3.1]), noise=st.floats(0.0, 9.0), light=st.floats(0.1, 1.2),
    light_gradient=st.floats(0.0, 0.6), damage=st.sampled_from([0.0, 0.1, 0.3]))


@settings(max_examples=40, deadline=None)
@given(payload=st.sampled_from([None, "cup", "handctl:grip/lateral", "x" * 12]), cond=conditions,
       seed=st.integers(0, 2**32 - 1), size=st.sampled_from([(64, 48), (320, 240), (641, 479)]))
def test_render_view_matches_the_reference_bit_for_bit(payload: str | None, cond: ViewConditions, seed: int,
                                                       size: tuple[int, int]) -> None:
    w, h = size
    fast, m_fast = render_view(payload, cond, np.random.default_rng(seed), w, h)
    ref, m_ref = render_view_reference(payload, cond, np.random.default_rng(seed), w, h)
    assert fast.dtype == ref.dtype and np.array_equal(fast, ref)
    assert (m_fast is None) == (m_ref is None)
    if m_ref is not None:
        assert np.array_equal(m_fast, m_ref)


@settings(max_examples=10, deadline=None)
@given(frames=st.lists(st.tuples(st.sampled_from([None, "cup", "handctl:grip/power"]), conditions,
                                 st.sampled_from([(64, 48), (320, 240), (100, 37)])), min_size=2, max_size=6),
       seed=st.integers(0, 2**32 - 1))
def test_scratch_buffers_kept_between_frames_change_no_frame(frames: list, seed: int) -> None:
    buffers = RenderBuffers()
    kept = []
    for k, (payload, cond, (w, h)) in enumerate(frames):
        fast, _ = render_view(payload, cond, np.random.default_rng(seed + k), w, h, buffers=buffers)
        ref, _ = render_view_reference(payload, cond, np.random.default_rng(seed + k), w, h)
        assert np.array_equal(fast, ref)
        kept.append((fast, ref))
    # every frame returned is its own array: later renders did not write into earlier frames
    assert all(np.array_equal(a, b) for a, b in kept)


def test_grey_of_an_equal_channel_frame_is_the_weighted_luma_for_every_level() -> None:
    levels = np.arange(256, dtype=np.uint8)
    frame = np.stack([levels] * 3, axis=1)[None]
    assert np.array_equal(decoders._grey(frame), grey_reference(frame))
    rng = np.random.default_rng(3)
    colour = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)  # channels differ: the weighted path
    assert np.array_equal(decoders._grey(colour), grey_reference(colour))


def test_the_cascades_shared_spectrum_deblurs_as_wiener_deblur_does() -> None:
    rng = np.random.default_rng(11)
    for shape in [(48, 64), (241, 319)]:
        grey = rng.integers(0, 256, shape, dtype=np.uint8)
        spectrum, mean = decoders._centred_spectrum(grey)
        for sigma, snr in [(2.0, 100.0), (3.0, 3000.0)]:
            ref = wiener_deblur_reference(grey, sigma, snr)
            assert np.array_equal(decoders._wiener_apply(spectrum, mean, shape, sigma, snr), ref)
            assert np.array_equal(decoders.wiener_deblur(grey, sigma, snr), ref)


def test_the_cascade_decodes_the_frames_the_stage_table_decodes() -> None:
    pytest.importorskip("zxingcpp")
    pytest.importorskip("cv2")
    cascade = decoders.CascadeDecoder()
    for k, blur in enumerate([0.0, 2.0, 3.0, 3.0]):
        cond = ViewConditions(distance_m=0.25 + 0.1 * k, yaw_deg=10.0, blur_px=blur, noise=3.0)
        frame, _ = render_view("handctl:grip/power", cond, np.random.default_rng(k))
        found = cascade.decode(frame)
        # the same stages run from the table's own functions, one after another
        stage, out = "raw", decoders.ZXingDecoder().decode(frame)
        frames = {"grey": grey_reference(frame)}
        for name, source, prepare in decoders.CASCADE_STAGES:
            if out:
                break
            frames[name] = prepare(frames[source])
            stage, out = name, decoders.ZXingDecoder().decode(frames[name])
        assert [d.payload for d in found] == [d.payload for d in out]
        assert cascade.last_stage == (stage if out else None)


@settings(max_examples=25, deadline=None)
@given(shape=st.sampled_from([(48, 64), (37, 50), (241, 319), (480, 640)]), seed=st.integers(0, 2**32 - 1),
       sigma_snr=st.sampled_from([(2.0, 100.0), (3.0, 3000.0), (1.3, 30.0)]), rendered=st.booleans())
def test_scipy_transforms_give_numpys_deblur_bit_for_bit(shape: tuple[int, int], seed: int,
                                                         sigma_snr: tuple[float, float], rendered: bool) -> None:
    rng = np.random.default_rng(seed)
    if rendered:  # a camera frame, blurred, with its texture and noise
        cond = ViewConditions(distance_m=float(rng.uniform(0.15, 0.9)), blur_px=float(rng.uniform(0, 3)), noise=3.0)
        grey = render_view("cup", cond, rng, shape[1], shape[0])[0][..., 0].copy()
    else:
        grey = rng.integers(0, 256, shape, dtype=np.uint8)
    sigma, snr = sigma_snr
    g = grey.astype(np.float64)
    spectrum, mean = decoders._centred_spectrum(grey)
    assert np.array_equal(spectrum, np.fft.rfft2(g - g.mean())) and mean == g.mean()
    assert np.array_equal(decoders._wiener_apply(spectrum, mean, shape, sigma, snr),
                          wiener_deblur_reference(grey, sigma, snr))
