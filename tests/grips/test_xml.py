"""Grip XML: parsing, round trips, and hostile input."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.errors import DataFileError
from handctl.grips import DigitCommand, GripFileError, GripStep, load_grip, load_step, parse_step, write_step
from handctl.grips.xmlio import MAX_FILE_BYTES, grip_files, parse_manifest, save_grip
from handctl.types import DigitMotion

THESIS_EXAMPLE = "<Digit1 iState='1' iVelocity='250' iStartTime='0' iSendTime='100'/>"


def test_bare_thesis_form_single_element():
    step = parse_step(THESIS_EXAMPLE)
    assert step.commands == (DigitCommand(digit=1, state=DigitMotion.CLOSE, velocity=250, start_ms=0, send_ms=100),)


def test_bare_form_several_elements_and_declaration_keeps_line_numbers():
    text = ('<?xml version="1.0"?>\n<Digit1 iState="1" iVelocity="297" iStartTime="0" iSendTime="100"/>\n'
            '<Digit3 iState="2" iVelocity="297" iStartTime="10" iSendTime="100"/>\n'
            '<Digit2 iState="1" iVelocity="297" iStartTime="0" iSendTime="-5"/>\n')
    with pytest.raises(GripFileError) as info:
        parse_step(text, "bare.xml")
    assert (info.value.file, info.value.line, info.value.element, info.value.field) == ("bare.xml", 4, "Digit2", "iSendTime")
    ok = parse_step(text.replace('"-5"', '"5"'))
    assert [c.digit for c in ok.commands] == [1, 3, 2]
    assert [c.digit for c in ok.ordered()] == [1, 2, 3]


def test_error_is_a_data_file_error_naming_everything():
    text = '<Pregrasp>\n  <Digit4 iState="1" iVelocity="fast" iStartTime="0" iSendTime="5"/>\n</Pregrasp>'
    with pytest.raises(DataFileError, match=r"grip\.xml:2: <Digit4> field 'iVelocity': expected an integer"):
        parse_step(text, "grip.xml")


@pytest.mark.parametrize("attrs, field", [
    ('iState="1" iVelocity="400" iStartTime="0" iSendTime="5"', "iVelocity"),
    ('iState="1" iVelocity="5" iStartTime="0" iSendTime="5"', "iVelocity"),
    ('iState="1" iVelocity="297" iStartTime="-1" iSendTime="5"', "iStartTime"),
    ('iState="1" iVelocity="297" iStartTime="0" iSendTime="-100"', "iSendTime"),
    ('iState="1" iVelocity="297" iStartTime="0" iSendTime="0"', None),
    ('iState="3" iVelocity="297" iStartTime="0" iSendTime="5"', "iState"),
    ('iState="1.5" iVelocity="297" iStartTime="0" iSendTime="5"', "iState"),
    ('iState="1" iVelocity="297" iStartTime="0"', "iSendTime"),
    ('iState="1" iVelocity="297" iStartTime="0" iSendTime="5" onload="x"', "onload"),
    ('iState="1" iVelocity="297" iStartTime="0" iSendTime="99999999"', "iSendTime"),
])
def test_wrong_values_are_rejected_naming_the_field(attrs, field):
    with pytest.raises(GripFileError) as info:
        parse_step(f"<Pregrasp>\n<Digit2 {attrs}/>\n</Pregrasp>", "f.xml")
    assert info.value.line == 2 and info.value.element == "Digit2"
    if field is not None:
        assert info.value.field == field


@pytest.mark.parametrize("digit", ["Digit7", "Digit0", "Digit99"])
def test_nonexistent_digit(digit):
    with pytest.raises(GripFileError, match="does not exist") as info:
        parse_step(f'<{digit} iState="1" iVelocity="297" iStartTime="0" iSendTime="5"/>')
    assert info.value.field == "digit"


def test_overlapping_commands_of_one_digit_rejected():
    text = ('<Pregrasp><Digit1 iState="1" iVelocity="297" iStartTime="0" iSendTime="500"/>'
            '<Digit1 iState="2" iVelocity="297" iStartTime="400" iSendTime="100"/></Pregrasp>')
    with pytest.raises(GripFileError, match="overlap"):
        parse_step(text)


def test_other_structure_errors():
    for text, match in [("<Hand/>", "expected root element"), ("<Pregrasp><Foo/></Pregrasp>", "DigitN"),
                        ("<Pregrasp><Digit1 iState='0' iVelocity='0' iStartTime='0' iSendTime='0'><x/></Digit1></Pregrasp>", "nested"),
                        ("<Pregrasp>hello</Pregrasp>", "unexpected text"), ("<Pregrasp><Digit1", "malformed"),
                        (b"\xff\xfe<Pregrasp/>", "UTF-8"), ("<Pregrasp version='2'/>", "version")]:
        with pytest.raises(GripFileError, match=match):
            parse_step(text)


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
 <!ENTITY lol9 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
]>
<Pregrasp name="&lol9;"/>"""
XXE = """<?xml version="1.0"?>
<!DOCTYPE p [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>
<Pregrasp name="&xxe;"/>"""
EXTERNAL_DTD = '<?xml version="1.0"?>\n<!DOCTYPE Pregrasp SYSTEM "http://127.0.0.1:1/evil.dtd">\n<Pregrasp/>'


@pytest.mark.parametrize("text", [BILLION_LAUGHS, XXE, EXTERNAL_DTD], ids=["billion-laughs", "xxe", "external-dtd"])
def test_entities_and_dtds_are_forbidden(text):
    t0 = time.perf_counter()
    with pytest.raises(GripFileError, match="forbidden XML construct") as info:
        parse_step(text, "evil.xml")
    assert info.value.file == "evil.xml" and info.value.element == "!DOCTYPE"
    assert time.perf_counter() - t0 < 5.0  # a hang would be the failure, not a slow machine


def test_ten_megabyte_attribute_is_rejected_before_parsing(tmp_path: Path):
    big = tmp_path / "big.xml"
    big.write_text('<Pregrasp name="' + "x" * (10 * 1024 * 1024) + '"/>')
    with pytest.raises(GripFileError, match=f"larger than {MAX_FILE_BYTES}") as info:
        load_step(big)
    assert info.value.file == str(big)
    with pytest.raises(GripFileError, match="larger than"):
        parse_step(big.read_bytes())


def test_missing_file_is_a_grip_file_error(tmp_path: Path):
    with pytest.raises(GripFileError, match="cannot read"):
        load_step(tmp_path / "nope.xml")


commands = st.builds(
    DigitCommand, digit=st.integers(1, 6), state=st.sampled_from([DigitMotion.CLOSE, DigitMotion.OPEN]),
    velocity=st.integers(10, 297), start_ms=st.integers(0, 60_000), send_ms=st.integers(1, 60_000))


@st.composite
def steps(draw):
    cmds = draw(st.lists(commands, max_size=12))
    # keep one command per digit so no two overlap
    uniq = list({c.digit: c for c in cmds}.values())
    return GripStep(commands=tuple(uniq))


@settings(max_examples=150, deadline=None)
@given(steps())
def test_write_read_round_trips_exactly(step):
    text = write_step(step)
    again = parse_step(text)
    assert again == step
    assert write_step(again) == text


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=300))
def test_arbitrary_text_never_escapes_as_another_error(text):
    try:
        parse_step(text)
    except GripFileError:
        pass


@settings(max_examples=100, deadline=None)
@given(st.dictionaries(st.sampled_from(["iState", "iVelocity", "iStartTime", "iSendTime", "x"]),
                       st.text(alphabet="0123456789-+ .ae", max_size=8), max_size=5),
       st.integers(0, 9))
def test_arbitrary_attributes_parse_or_raise_grip_file_error(attrs, digit):
    from xml.sax.saxutils import quoteattr
    body = " ".join(f"{k}={quoteattr(v)}" for k, v in attrs.items())
    try:
        step = parse_step(f"<Digit{digit} {body}/>")
    except GripFileError as exc:
        assert exc.element is not None
    else:
        c = step.commands[0]
        assert 1 <= c.digit <= 6 and 0 <= c.velocity <= 297


def test_grip_directory_round_trip_and_manifest_errors(tmp_path: Path):
    from handctl.grips import load_library

    grip = load_library()["mouse"]
    d = save_grip(grip, tmp_path / "mouse")
    assert load_grip(d) == grip
    assert {p.name for p in d.iterdir()} == set(grip_files(grip))
    (d / "grip.xml").write_text('<Grip name="mouse" title="mouse" category="four-step"/>')
    with pytest.raises(GripFileError) as info:
        load_grip(d)
    assert info.value.field == "category" and info.value.file.endswith("grip.xml")
    (d / "grip.xml").write_text('<Grip name="mouse" title="m" category="passive"/>')
    with pytest.raises(GripFileError, match="passive"):
        load_grip(d)
    with pytest.raises(GripFileError, match="unknown attribute"):
        parse_manifest('<Grip name="x" title="x" category="passive" script="rm"/>')
    with pytest.raises(GripFileError, match="no grip.xml"):
        load_grip(tmp_path)
