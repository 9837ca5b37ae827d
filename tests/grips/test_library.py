"""The shipped library: validates, round-trips, matches its derivation, runs on the fake hand."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from handctl.cli.experiments.transitions import open_hand_fully
from handctl.grips import GripCategory, GripExecutor, load_grip, load_library
from handctl.grips.derivation import derive_library
from handctl.grips.xmlio import grip_files

LIB = load_library()
TABLE_3_1 = {"cup": "cylindrical", "fork": "lateral", "crisps": "chuck_closed", "keys": "standard_pinch_opened",
             "mouse": "mouse", "glove": "cover", "keyboard": "index_point", "plate": "open_palm",
             "spray": "two_finger_trigger"}


def test_library_has_table_3_1_and_appendix_a_variants():
    objects = {g.object: g.name for g in LIB.with_objects()}
    assert objects == TABLE_3_1
    assert [g.qr_payload for g in LIB.with_objects()] == [str(i) for i in range(1, 10)]
    variants = {"standard_pinch_closed", "thumb_pinch_opened", "thumb_pinch_closed", "standard_tripod_opened",
                "thumb_tripod_opened", "thumb_tripod_closed"}
    assert variants <= set(LIB)
    cats = {g.name: g.category for g in LIB.values()}
    assert cats["mouse"] == cats["two_finger_trigger"] == GripCategory.TRIPLE_STEP
    assert cats["cover"] == cats["index_point"] == cats["open_palm"] == GripCategory.PASSIVE
    assert len({g.qr_payload for g in LIB.values()}) == len(LIB)


def test_shipped_files_equal_the_documented_derivation():
    assert list(derive_library()) == [LIB[g.name] for g in derive_library()]


@pytest.mark.parametrize("name", list(LIB))
def test_every_grip_round_trips(name, tmp_path: Path):
    grip = LIB[name]
    for fname, text in grip_files(grip).items():
        (tmp_path / fname).write_text(text)
    assert load_grip(tmp_path) == grip


def test_validate_cli_on_every_shipped_grip(capsys):
    from handctl.cli import main

    root = Path(__file__).resolve().parents[2] / "handctl" / "grips" / "library"
    for d in sorted(root.iterdir()):
        assert main(["grips", "validate", str(d)]) == 0
        for f in d.glob("*.xml"):
            assert main(["grips", "validate", str(f)]) == 0, f
    assert "valid" in capsys.readouterr().out


def test_validate_cli_process_exit_codes(tmp_path: Path):
    root = Path(__file__).resolve().parents[2] / "handctl" / "grips" / "library"
    r = subprocess.run([sys.executable, "-m", "handctl", "grips", "validate", str(root / "mouse")], capture_output=True, text=True)
    assert r.returncode == 0 and "triple-step" in r.stdout
    bad = tmp_path / "bad.xml"
    bad.write_text('<Pregrasp>\n<Digit3 iState="1" iVelocity="400" iStartTime="0" iSendTime="5"/>\n</Pregrasp>')
    r = subprocess.run([sys.executable, "-m", "handctl", "grips", "validate", str(bad)], capture_output=True, text=True)
    assert r.returncode != 0 and r.stdout == ""
    assert f"{bad}:2: <Digit3> field 'iVelocity'" in r.stderr


@pytest.mark.parametrize("name", list(LIB))
def test_every_grip_runs_on_the_fake_hand_to_the_closures_its_files_describe(name, hand, world):
    grip = LIB[name]
    described = grip.described_closures()
    open_hand_fully(hand, world.clock)
    ex = GripExecutor(hand, world.clock)
    order = ["preshape"] + ([] if grip.category == GripCategory.PASSIVE else ["close"]) \
        + (["click"] if grip.click is not None else []) + (["open"] if grip.category != GripCategory.PASSIVE else [])
    for step_name in order:
        report = ex.run(grip.steps()[step_name])
        assert report.state.value == "done"
        world.advance(0.6)  # the thesis's spacing between two motions of one digit
        hand.heartbeat()
        actual = hand.closure()
        np.testing.assert_allclose([actual[d] for d in described[step_name]], list(described[step_name].values()),
                                   atol=1e-6, err_msg=f"{name} after {step_name}")


def test_show_and_list_cli(capsys):
    import json

    from handctl.cli import main

    assert main(["grips", "list", "--json"]) == 0
    names = [g["name"] for g in json.loads(capsys.readouterr().out)["grips"]]
    assert names == list(LIB)
    assert main(["grips", "show", "mouse", "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert set(shown["files"]) == {"grip.xml", "preshape.xml", "close.xml", "open.xml", "click.xml"}
    assert shown["described_closures"]["click"]["index"] == pytest.approx(0.25, abs=0.01)
    assert main(["grips", "show", "no_such_grip"]) == 2
    assert "no grip 'no_such_grip'" in capsys.readouterr().err
