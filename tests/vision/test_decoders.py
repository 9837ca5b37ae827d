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


@pytest.mark.parametrize("name", [pytest.param("pyzbar", marks=needs_zbar), pytest.param("opencv", marks=needs_cv2)])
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


def test_auto_falls_back_to_opencv_when_zbar_is_missing(monkeypatch, caplog):
    pytest.importorskip("cv2")
    real_import = builtins.__import__

    def no_pyzbar(name, *args, **kwargs):
        if name.startswith("pyzbar"):
            raise ImportError("Unable to find zbar shared library")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pyzbar)
    with pytest.raises(BackendUnavailableError, match="libzbar0"):
        make_decoder("pyzbar")
    with caplog.at_level(logging.INFO):
        dec = make_decoder("auto")
    assert dec.name == "opencv" and "falling back" in caplog.text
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
