"""QR decoders on rendered scenes, the payload mapping and the fallback to OpenCV."""

from __future__ import annotations

import builtins
import logging

import numpy as np
import pytest

from handctl.errors import BackendUnavailableError, ConfigError
from handctl.vision import GripMapping, available_decoders, make_decoder

pytest.importorskip("segno", reason="the QR scene needs segno (handctl[vision])")
from handctl.sim.qr_scene import ViewConditions, qr_modules, render_label


def _zbar_available() -> bool:
    try:
        make_decoder("pyzbar")
    except BackendUnavailableError:
        return False
    return True


needs_zbar = pytest.mark.skipif(not _zbar_available(), reason="libzbar (apt-get install libzbar0) or pyzbar missing")
needs_cv2 = pytest.mark.skipif("opencv" not in available_decoders(), reason="opencv-python not installed")


def _rate(decoder, payload, cond, n=6, seed=0):
    rng = np.random.default_rng(seed)
    return np.mean([any(d.payload == payload for d in decoder.decode(render_label(payload, cond, rng))) for _ in range(n)])


needs_zxing = pytest.mark.skipif("zxing" not in available_decoders(), reason="zxing-cpp not installed")
needs_cascade = pytest.mark.skipif("cascade" not in available_decoders(), reason="zxing-cpp or OpenCV not installed")


@pytest.mark.parametrize("name", [pytest.param("pyzbar", marks=needs_zbar), pytest.param("opencv", marks=needs_cv2),
                                  pytest.param("zxing", marks=needs_zxing), pytest.param("cascade", marks=needs_cascade)])
def test_decoder_reads_a_near_label_and_not_a_far_one(name):
    dec = make_decoder(name)
    assert _rate(dec, "7", ViewConditions(distance_m=0.2, yaw_deg=15)) == 1.0
    assert _rate(dec, "7", ViewConditions(distance_m=1.2)) == 0.0
    assert dec.decode(render_label(None, ViewConditions(), np.random.default_rng(0))) == []


@needs_zbar
def test_pyzbar_degrades_with_blur_and_damage_and_reads_grey_images():
    dec = make_decoder("pyzbar")
    near = ViewConditions(distance_m=0.25)
    assert _rate(dec, "3", near) > _rate(dec, "3", ViewConditions(distance_m=0.25, blur_px=3.0))
    assert _rate(dec, "3", near) > _rate(dec, "3", ViewConditions(distance_m=0.25, damage=0.3))
    grey = render_label("3", near, np.random.default_rng(1))[:, :, 0]
    found = dec.decode(grey)
    assert [d.payload for d in found] == ["3"] and found[0].corners_px.shape == (4, 2)


def test_auto_falls_back_to_opencv_when_zxing_and_zbar_are_missing(monkeypatch, caplog):
    pytest.importorskip("cv2")
    real_import = builtins.__import__

    def no_pyzbar(name, *args, **kwargs):
        if name.startswith("pyzbar"):
            raise ImportError("Unable to find zbar shared library")
        if name.startswith("zxingcpp"):
            raise ImportError("No module named 'zxingcpp'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pyzbar)
    with pytest.raises(BackendUnavailableError, match="libzbar0"):
        make_decoder("pyzbar")
    with caplog.at_level(logging.INFO):
        dec = make_decoder("auto")
    assert dec.name == "opencv" and "unavailable" in caplog.text
    assert available_decoders() == ["opencv"]
    with pytest.raises(ConfigError):
        make_decoder("tesseract")


def test_scene_is_deterministic_and_modules_are_version_1():
    cond = ViewConditions(distance_m=0.3, yaw_deg=10, blur_px=1, damage=0.1, light=0.4, light_gradient=0.5)
    a = render_label("9", cond, np.random.default_rng(5))
    b = render_label("9", cond, np.random.default_rng(5))
    assert np.array_equal(a, b) and a.shape == (480, 640, 3) and a.dtype == np.uint8
    assert qr_modules("9").shape == (21 + 8, 21 + 8)
    dim = render_label("9", ViewConditions(light=0.15), np.random.default_rng(5))
    assert dim.mean() < a.mean()
    left, right = a[:, :100].mean(), a[:, -100:].mean()
    assert right > left  # directional light from the right


def test_mapping_is_a_validated_lookup_table(caplog):
    from handctl.grips import load_library

    lib = load_library()
    m = GripMapping.from_library(lib)
    m.check_against(lib)
    assert m.lookup("4") == "standard_pinch_opened"
    with caplog.at_level(logging.WARNING):
        assert m.lookup("http://evil.example/$(rm -rf ~)") is None
        assert m.lookup("x" * 5000) is None
    assert "ignoring unknown QR payload" in caplog.text and "x" * 65 not in caplog.text
    with pytest.raises(ValueError):
        GripMapping(grips={"ok\n": "mouse"})
    with pytest.raises(ValueError):
        GripMapping(grips={"1": "../etc/passwd"})
    with pytest.raises(ValueError, match="do not exist"):
        GripMapping(grips={"1": "no_such_grip"}).check_against(lib)
    again = GripMapping.from_json(m.to_json())
    assert again.grips == m.grips


@needs_cascade
def test_cascade_reads_blurred_and_distant_labels_plain_zxing_cannot():
    cascade, plain = make_decoder("cascade"), make_decoder("zxing")
    assert make_decoder("auto").name == "cascade"
    blurred = ViewConditions(distance_m=0.25, blur_px=2.0, noise=3.0)
    assert _rate(cascade, "4", blurred, seed=7) > _rate(plain, "4", blurred, seed=7)
    far = ViewConditions(distance_m=0.6, noise=3.0)
    assert _rate(cascade, "4", far, seed=7) >= _rate(plain, "4", far, seed=7)


@needs_cascade
def test_corners_found_on_an_upscaled_stage_are_in_the_original_image():
    from handctl.vision import CascadeDecoder

    dec = CascadeDecoder()
    rng = np.random.default_rng(3)

    for _ in range(12):
        image = render_label("6", ViewConditions(distance_m=0.25, blur_px=2.0, noise=3.0), rng)
        found = dec.decode(image)


        for d in found:
            assert np.all(d.corners_px[:, 0] < 640) and np.all(d.corners_px[:, 1] < 480)
            # the label is near the image centre at this distance (offset 0)
            assert np.allclose(d.corners_px.mean(axis=0), (320, 240), atol=40)
    assert dec.decode(render_label(None, ViewConditions(), rng)) == [] and dec.last_stage is None
    with pytest.raises(ConfigError):
        CascadeDecoder(stages=9)



def _flip_codewords(clean, codewords):
    from handctl.sim.qr_scene import QUIET_MODULES, codeword_order_v1

    printed = np.array(clean)
    q = QUIET_MODULES
    core = printed[q:-q, q:-q]
    for cw in codewords:
        core[codeword_order_v1() == cw] ^= 1
    return printed


@needs_zxing
@pytest.mark.parametrize("errors", [6, 8, 9, 12])
def test_the_capacity_rule_agrees_with_an_independent_decoder(errors):
    """ISO/IEC 18004: version 1-H corrects 8 codewords. Codewords are located with our placement
    map; zxing-cpp (which has its own) must read the symbol exactly when the rule says it can."""
    from handctl.sim.qr_scene import damage_beyond_capacity

    zx = make_decoder("zxing")
    clean = np.asarray(qr_modules("7"))
    rng = np.random.default_rng(errors)
    for _ in range(5):
        printed = _flip_codewords(clean, rng.choice(26, errors, replace=False))
        image = (np.kron(1 - printed, np.ones((6, 6), dtype=np.uint8)) * 255).astype(np.uint8)
        decoded = any(d.payload == "7" for d in zx.decode(image))
        assert damage_beyond_capacity(clean, printed) == (errors > 8)
        assert decoded == (errors <= 8)


def test_placement_map_covers_every_data_module_once():
    from handctl.sim.qr_scene import codeword_order_v1

    order = codeword_order_v1()
    counts = np.bincount(order[order >= 0])
    assert counts.tolist() == [8] * 26  # 26 codewords of 8 bits (ISO/IEC 18004 Table 1, version 1)
    assert order[20, 20] == 0  # the first codeword starts at the bottom-right corner (section 7.7.3)


@needs_cascade
def test_no_decoder_reads_a_frame_the_capacity_rule_calls_unreadable():
    from handctl.cli.experiments.vision_sweep import run_sweep

    r = run_sweep(seed=5, frames=2, decoder_names=["cascade"])
    assert r["decodable_by_condition"]["by_damage"]["0.3"] == 0.0
    assert r["decoders"]["cascade"]["by_damage"]["0.3"] == 0.0
    assert r["decoders"]["cascade"]["misreads"] == 0
    assert r["decoders"]["cascade"]["decode_rate"] <= r["decodable_ceiling"]
