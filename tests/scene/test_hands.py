"""The neutral hand description: one sensor-mount type, imported by sim and drivers alike."""

from __future__ import annotations

import ast
import pathlib

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from handctl.drivers.vl6180x.layout import SensorSlot
from handctl.errors import ConfigError
from handctl.hands import SensorMount, allegro_p2gi, quat_z_to
from handctl.sim.scene import Scene

unit = st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 0.1)


@given(unit)
def test_pointing_quaternion_turns_z_onto_the_beam(d: tuple[float, float, float]) -> None:
    q = quat_z_to(d)
    beam = Rotation.from_quat(q).apply([0.0, 0.0, 1.0])  # scipy: scalar-last quaternions
    # 1e-8: for a beam within ~1e-7 rad of +z the half-angle construction loses ~sqrt(eps) in
    # the tiny components (hypothesis found 1.2e-9 at 7e-8); far below any sensor's accuracy
    np.testing.assert_allclose(beam, np.asarray(d) / np.linalg.norm(d), atol=1e-8)
    m = SensorMount.pointing("s", "index_3", (1.0, 2.0, 3.0), d)
    np.testing.assert_allclose(m.beam_direction, beam, atol=1e-9)


def test_one_mount_type_for_the_driver_layout_and_the_scene() -> None:
    assert issubclass(SensorSlot, SensorMount)
    slot = SensorSlot(name="index_tip", address=0x30, ce_pin=0, link="index_3", position_mm=(9.8, 0, 20))
    assert slot.mount() == SensorMount(name="index_tip", link="index_3", position_mm=(9.8, 0, 20))
    hand = allegro_p2gi()
    assert Scene(layout=hand.mounts).sensor_names == tuple(m.name for m in hand.mounts)


def test_sensor_poses_match_the_scene_central_rays() -> None:
    hand = allegro_p2gi()
    q = hand.kinematics.clamp(np.linspace(0.1, 0.9, 16))
    org, beam = hand.sensor_poses(q)
    rays = Scene(cone_rays=0).sensor_rays(np.eye(3), np.zeros(3), q)
    np.testing.assert_allclose(org[0], np.stack([rays.ox[0, :, 0], rays.oy[0, :, 0], rays.oz[0, :, 0]], -1), atol=1e-12)
    np.testing.assert_allclose(beam[0], np.stack([rays.dx[0, :, 0], rays.dy[0, :, 0], rays.dz[0, :, 0]], -1), atol=1e-12)


def test_unknown_link_is_refused_with_the_valid_names() -> None:
    hand = allegro_p2gi()
    with pytest.raises(ConfigError, match="index_tip"):
        hand.with_mounts([SensorMount(name="x", link="pinky_2")])


def test_hands_imports_neither_sim_nor_drivers() -> None:
    root = pathlib.Path(__file__).resolve().parents[2] / "handctl" / "hands"
    for path in root.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                mod = ("." * node.level) + (node.module or "")
                assert "sim" not in mod.split(".") and "drivers" not in mod.split("."), (path, mod)
