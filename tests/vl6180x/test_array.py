"""VL6180XArray end to end on SimI2CBus + register models: 16 sensors over CE pins and
behind multiplexers, NACK recovery, re-addressing, error codes, URL and layout."""

from __future__ import annotations

import numpy as np
import pytest

import handctl
from handctl.cli.experiments.vl6180x_wire import build_sim_array
from handctl.drivers.vl6180x import VL6180XArray, VL6180XLayout
from handctl.drivers.vl6180x.layout import SensorSlot
from handctl.errors import ConfigError, DataFileError, DeviceNotFoundError, DeviceTimeoutError, NotOpenError
from handctl.interfaces import ProximityArray


def true_distances(models):
    return np.array([m.distance_mm for m in models])


def test_sixteen_sensors_over_ce_pins():
    array, bus, models, clock = build_sim_array(16, seed=4)
    assert isinstance(array, ProximityArray)
    with array:
        assert sorted(m.address for m in models) == list(range(0x30, 0x40))
        assert all(m.private_settings_mismatch() == [] for m in models)
        array.read()
        frame = array.read()
    assert len(frame) == 16 and frame.valid.all() and (frame.status == 0).all()
    assert np.abs(frame.distance_mm - true_distances(models)).max() < 5
    assert array.info.channels == tuple(f"p{i}" for i in range(16))
    assert array.info.sample_rate_hz == 50.0


def test_continuous_frames_cost_48_transactions_and_follow_targets():
    array, bus, models, clock = build_sim_array(16, seed=1)
    with array:
        array.read()
        array.read()
        for m in models:
            m.distance_mm = 77.0
        for _ in range(2):
            array.read()
        n = len(bus.log)
        frame = array.read()
        assert len(bus.log) - n == 48  # interrupt status + range + clear, per sensor
    assert np.abs(frame.distance_mm - 77).max() < 5


def test_sixteen_sensors_behind_two_multiplexers_select_once_per_channel():
    array, bus, models, clock = build_sim_array(16, mux=True, seed=2)
    with array:
        array.read()
        n = len(bus.log)
        frame = array.read()
        selects = [t for t in bus.log[n:] if t.address in (0x70, 0x71)]
    assert frame.valid.all()
    assert np.abs(frame.distance_mm - true_distances(models)).max() < 5
    # 16 channel selects + one deselect of the other multiplexer at each switch between them
    assert len(selects) == 18
    assert all(m.address == 0x29 for m in models)


def test_one_sensor_unplugged_mid_run_others_keep_delivering(caplog):
    array, bus, models, clock = build_sim_array(16, seed=3)
    with array:
        for _ in range(3):
            array.read()
        models[5].set_power(False)  # unplugged: no answer at all, whatever CE does
        unplugged_at = len(bus.log)
        frames = []
        for k in range(20):
            for i, m in enumerate(models):
                m.distance_mm = 40.0 + 2 * k + i  # the scene moves; the 15 must follow
            # a held sample and the measurement under way still see the old scene
            array.read()
            array.read()
            frames.append(array.read())
        others = [i for i in range(16) if i != 5]
        for k, f in enumerate(frames):
            assert not f.valid[5] and f.status[5] == 255 and np.isnan(f.distance_mm[5])
            assert f.valid[others].all()
            want = np.array([40.0 + 2 * k + i for i in others])
            assert np.abs(f.distance_mm[others] - want).max() < 5
        # retries back off: far fewer attempts than frames
        retries = [t.start_s for t in bus.log[unplugged_at:] if not t.acked and t.written == b"\x00\x00" and t.address == 0x35]
        assert 3 <= len(retries) <= 8  # one identify per retry: 20, 40, 80... ms apart over 1.2 s
        assert array.health()["p5"]["up"] is False
        # plugged back in: it boots at 0x29 and is re-addressed to 0x35
        models[5].set_power(True)
        for _ in range(60):
            f = array.read()
        assert f.valid.all()
        assert models[5].address == 0x35 and array.health()["p5"]["recoveries"] >= 1
    assert "p5 failed" in caplog.text


def test_an_unplugged_multiplexer_does_not_blind_the_sensors_behind_the_other():
    """Selecting a channel of mux 0x70 first disconnects 0x71; when 0x71 does not answer
    (unpowered: it connects nothing), that NACK must not fail the 0x70 sensors too."""
    from handctl.sim.i2c.tca9548a import SimTCA9548A

    array, bus, models, clock = build_sim_array(16, mux=True, seed=2)
    second = next(d for d in bus._devices if isinstance(d, SimTCA9548A) and d.address == 0x71)
    with array:
        for _ in range(3):
            array.read()
        second.powered = False
        for _ in range(10):
            frame = array.read()
        assert frame.valid[:8].all() and (frame.status[:8] == 0).all()
        assert np.abs(frame.distance_mm[:8] - true_distances(models[:8])).max() < 5
        assert not frame.valid[8:].any() and (frame.status[8:] == 255).all()
        assert all(array.health()[f"p{i}"]["up"] for i in range(8))
        second.powered = True  # plugged back in: its sensors are found again
        for _ in range(80):
            frame = array.read()
        assert frame.valid.all()


def test_power_glitch_two_sensors_fall_back_to_0x29_and_are_readdressed():
    array, bus, models, clock = build_sim_array(16, seed=6)
    with array:
        array.read()
        models[2].power_cycle()
        models[9].power_cycle()  # both now answer at 0x29 once booted
        for _ in range(80):
            f = array.read()
        assert f.valid.all()
        assert models[2].address == 0x32 and models[9].address == 0x39
        assert len({m.address for m in models}) == 16


def test_silent_reset_behind_a_mux_is_reinitialised():
    array, bus, models, clock = build_sim_array(8, mux=True, seed=7)
    with array:
        array.read()
        models[3].power_cycle()  # answers at 0x29 again, but is not ranging
        clock.sleep(0.01)
        bad = 0
        for _ in range(30):
            f = array.read()
            bad += int(not f.valid[3])
        assert f.valid.all() and bad >= 1
        assert array.health()["p3"]["recoveries"] == 1
        assert models[3].private_settings_mismatch() == []


def test_a_sensor_with_an_error_code_is_invalid_with_its_reason():
    array, bus, models, clock = build_sim_array(4, seed=8)
    with array:
        models[1].distance_mm = None  # nothing in front: error 7
        models[2].inject_fault(4)  # PLL1 lock
        for _ in range(6):
            f = array.read()
    assert list(f.status) == [0, 7, 4, 0]
    assert list(f.valid) == [True, False, False, True]


def test_no_sensor_answering_is_device_not_found():
    array, bus, models, clock = build_sim_array(3, seed=0)
    for m in models:
        m.set_power(False)
    with pytest.raises(DeviceNotFoundError):
        array.open()
    assert not array.is_open


def test_lifecycle_and_timeout():
    array, bus, models, clock = build_sim_array(2, seed=0)
    with pytest.raises(NotOpenError):
        array.read()
    array.open()
    array.open()
    array.read()
    with pytest.raises(DeviceTimeoutError):
        array.read(timeout=0.001)
    array.close()
    array.close()
    assert all(m.read(0x018, 1)[0] & 0x01 == 0 for m in models)  # ranging stopped


def test_frames_are_deterministic_under_a_seed():
    def run():
        array, *_ = build_sim_array(6, seed=11)
        with array:
            return np.array([array.read().distance_mm for _ in range(10)])

    assert np.array_equal(run(), run())


def test_open_by_url_with_a_bus_object(clock, bus):
    from handctl.sim.i2c.tca9548a import SimTCA9548A
    from handctl.sim.vl6180x.model import SimVL6180X

    mux = bus.attach_device(SimTCA9548A(0x70))
    for ch in range(4):
        mux.attach(ch, SimVL6180X(clock, seed=ch, distance_mm=50.0 + 10 * ch))
    with handctl.open_proximity("vl6180x+i2c:///dev/i2c-1?sensors=4&mux=0x70&period_ms=30", bus=bus, clock=clock) as arr:
        assert arr.info.backend == "vl6180x+i2c:///dev/i2c-1"
        arr.read()
        f = arr.read()
    assert np.abs(f.distance_mm - [50, 60, 70, 80]).max() < 5
    with pytest.raises(ConfigError, match="period_ms"):
        handctl.open_proximity("vl6180x+i2c:///dev/i2c-1?period_ms=15", bus=bus, clock=clock)
    with pytest.raises(ConfigError, match="colour"):
        handctl.open_proximity("vl6180x+i2c:///dev/i2c-1?colour=red", bus=bus)
    with pytest.raises(ConfigError, match="pins"):
        handctl.open_proximity("vl6180x+i2c:///dev/i2c-1?sensors=4", bus=bus)


def test_layout_file_round_trip_and_validation(tmp_path):
    layout = VL6180XLayout(sensors=[
        SensorSlot(name="thumb_tip", address=0x30, ce_pin=0, link="thumb_3", position_mm=(0, 0, 12), offset_mm=-3),
        SensorSlot(name="palm", mux=0x70, channel=2, link="palm", orientation_xyzw=(0, 0.7071, 0, 0.7071)),
    ])
    path = layout.save(tmp_path / "layout.json")
    assert VL6180XLayout.load(path) == layout
    path.write_text(path.read_text().replace('"channel": 2', '"channel": 9'))
    with pytest.raises(DataFileError, match="channel"):
        VL6180XLayout.load(path)
    with pytest.raises(ValueError):
        VL6180XLayout(sensors=[SensorSlot(name="a"), SensorSlot(name="a", address=0x30)])
    with pytest.raises(ValueError):
        SensorSlot(name="a", mux=0x70)
    with pytest.raises(ValueError):  # a main-bus 0x29 would answer on every channel too
        VL6180XLayout(sensors=[SensorSlot(name="a"), SensorSlot(name="b", mux=0x70, channel=0)])


def test_offsets_from_the_layout_are_written(clock, bus):
    from handctl.sim.vl6180x.model import SimCEPin, SimVL6180X

    m = bus.attach(SimVL6180X(clock, distance_mm=80.0, bias_mm=6.0, noise_mm=0.0))
    layout = VL6180XLayout(sensors=[SensorSlot(name="s", address=0x31, ce_pin=0, offset_mm=-6)])
    with VL6180XArray(bus=bus, clock=clock, pins=[SimCEPin(m)], layout=layout) as arr:
        arr.read()
        f = arr.read()
    assert f.distance_mm[0] == 80.0
    assert arr.info.extra["mounts"][0]["name"] == "s"


def test_beam_direction_from_the_mount_orientation():
    assert SensorSlot(name="a").beam_direction == (0.0, 0.0, 1.0)
    tilted = SensorSlot(name="b", orientation_xyzw=(0.0, 0.7071067811865476, 0.0, 0.7071067811865476))
    assert np.allclose(tilted.beam_direction, (1.0, 0.0, 0.0))  # +90 deg about y: beam along +x


def test_two_sensors_per_mux_channel_addressed_over_ce(clock, bus):
    from handctl.sim.i2c.tca9548a import SimTCA9548A
    from handctl.sim.vl6180x.model import SimCEPin, SimVL6180X

    mux = bus.attach_device(SimTCA9548A(0x70))
    models = [SimVL6180X(clock, seed=i, distance_mm=30.0 + 5 * i) for i in range(16)]
    for i, m in enumerate(models):
        mux.attach(i // 2, m)
    layout = VL6180XLayout(sensors=[SensorSlot(name=f"s{i}", mux=0x70, channel=i // 2, address=0x30 + i % 2, ce_pin=i)
                                    for i in range(16)])
    with VL6180XArray(bus=bus, clock=clock, pins=[SimCEPin(m) for m in models], layout=layout) as arr:
        arr.read()
        selects = []
        for _ in range(10):
            n = mux.selects
            f = arr.read()
            selects.append(mux.selects - n)
    # one select per channel with two sensors read on each, plus one per late sensor's
    # second look; a select/deselect per register access would be ~96
    assert 8 <= min(selects) and max(selects) <= 12
    assert f.valid.all() and np.abs(f.distance_mm - [30.0 + 5 * i for i in range(16)]).max() < 5
    assert [m.address for m in models] == [0x30 + i % 2 for i in range(16)]


@pytest.mark.parametrize("boot_acks", [False, True])
def test_ce_addressing_polls_fresh_out_of_reset_during_boot(clock, bus, boot_acks):
    from handctl.sim.vl6180x.model import SimCEPin, SimVL6180X

    models = [bus.attach(SimVL6180X(clock, seed=i, distance_mm=60.0, boot_acks=boot_acks, boot_s=2e-3)) for i in range(4)]
    with VL6180XArray(bus=bus, clock=clock, pins=[SimCEPin(m) for m in models], sensors=4) as arr:
        arr.read()
        f = arr.read()
    assert f.valid.all() and [m.address for m in models] == [0x30, 0x31, 0x32, 0x33]
    assert all(m.private_settings_mismatch() == [] for m in models)  # no write was lost to the boot


@pytest.mark.parametrize("mux", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 7])
def test_no_sample_is_lost_in_steady_state(mux, seed):
    """Every measurement a sensor completes reaches a frame: none is overwritten or left
    unlatched because the driver cleared too late (the sim counts those as dropped)."""
    array, bus, models, clock = build_sim_array(16, seed=seed, mux=mux)
    with array:
        for _ in range(3):
            array.read()
        before = [(m.dropped, m.measurements) for m in models]
        for _ in range(40):
            array.read()
    assert [m.dropped - d for m, (d, _) in zip(models, before, strict=True)] == [0] * 16
    assert all(m.measurements - k in (39, 40, 41) for m, (_, k) in zip(models, before, strict=True))


def test_a_sensor_that_stopped_ranging_is_restarted():
    array, bus, models, clock = build_sim_array(4, seed=9)
    with array:
        array.read()
        models[1].write(0x018, b"\x01")  # something stopped its continuous mode
        invalid = 0
        for _ in range(30):
            f = array.read()
            invalid += int(not f.valid[1])
        assert f.valid.all() and 1 <= invalid <= 20
        assert array.health()["p1"]["recoveries"] == 1
        # ranging continuously again: the mode bit set, start/stop auto-cleared (datasheet)
        assert models[1].read(0x018, 1)[0] == 0x02
