import sys
import textwrap
from pathlib import Path

import pytest

import handctl
from handctl.errors import BackendUnavailableError, ConfigError
from handctl.registry import BackendSpec, BackendURL, parse_url


def test_parse_url_splits_scheme_host_path_and_query() -> None:
    url = parse_url("vl6180x+i2c:///dev/i2c-1?mux=0x70")
    assert (url.scheme, url.host, url.path, dict(url.query)) == ("vl6180x+i2c", "", "/dev/i2c-1", {"mux": "0x70"})
    assert parse_url("sim://emg?channels=2").key == "sim://emg"


@pytest.mark.parametrize("bad", ["", "hand", "sim:/hand", 42])
def test_parse_url_rejects_non_urls(bad: object) -> None:
    with pytest.raises(ConfigError, match="expected a backend URL"):
        parse_url(bad)  # type: ignore[arg-type]


def test_repeated_option_is_rejected() -> None:
    with pytest.raises(ConfigError, match="twice"):
        parse_url("sim://emg?channels=1&channels=2")


def test_unknown_scheme_lists_known_forms() -> None:
    with pytest.raises(ConfigError, match="known forms: .*sim://hand"):
        handctl.open("nosuch://x")


def test_unknown_option_quotes_expected_form() -> None:
    with pytest.raises(ConfigError, match=r"chanels.*expected sim://emg\?channels="):
        handctl.open_emg("sim://emg?chanels=2")


def test_bad_option_value_names_the_field() -> None:
    with pytest.raises(ConfigError, match="channels"):
        handctl.open_emg("sim://emg?channels=zero")
    with pytest.raises(ConfigError, match="watchdog_s"):
        handctl.open_hand("sim://hand?watchdog_s=-1")


def test_wrong_interface_is_refused() -> None:
    with pytest.raises(ConfigError, match="EMGChannel backend, not a Hand"):
        handctl.open_hand("sim://emg")


def test_missing_optional_dependency_names_the_extra() -> None:
    spec = BackendSpec("fake+x", "Hand", "nowhere:Nothing", "fake+x://", "test", requires=("no_such_module_xyz",), extra="i2c")
    assert not spec.available
    with pytest.raises(BackendUnavailableError, match=r"pip install 'handctl\[i2c\]'") as info:
        spec.load()
    assert info.value.extra == "i2c"
    assert isinstance(info.value, ImportError)


def test_open_does_not_open_with_do_not_open() -> None:
    hand = handctl.open_hand("sim://hand", do_not_open=True)
    assert not hand.is_open
    with hand:
        assert hand.is_open


def test_entry_point_backend_is_found(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A third-party package registers a backend through the handctl.backends group."""
    pkg = tmp_path / "thirdparty_hand.py"
    pkg.write_text(textwrap.dedent("""
        from handctl.sim.fakes.hand import SimHand

        class VendorHand(SimHand):
            url_form = "vendor://hand"
            description = "a third-party hand"

            @classmethod
            def from_url(cls, url, **kwargs):
                return cls(**kwargs)
    """))
    dist = tmp_path / "thirdparty_hand-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: thirdparty-hand\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[handctl.backends]\nvendor = thirdparty_hand:VendorHand\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    keys = {s.key: s for s in handctl.backends()}
    assert keys["vendor"].interface == "Hand" and keys["vendor"].source == "thirdparty-hand"
    hand = handctl.open_hand("vendor://hand")
    try:
        assert hand.is_open and type(hand).__name__ == "VendorHand"
    finally:
        hand.close()
    sys.modules.pop("thirdparty_hand", None)


def test_backend_url_key_prefers_host_for_fakes() -> None:
    assert BackendURL("sim://hand", "sim", "hand", "").key == "sim://hand"
    assert BackendURL("t265://", "t265", "", "").key == "t265"


def test_each_builtin_class_quotes_the_registry_url_form() -> None:
    """One copy of every URL form: the class a row loads quotes exactly the row's form."""
    from handctl.registry import BUILTIN_BACKENDS

    for spec in BUILTIN_BACKENDS:
        if spec.missing():
            continue
        assert spec.load().url_form == spec.url_form, spec.key


def test_fake_variants_and_old_names_open_the_same_fake() -> None:
    import handctl
    from handctl.errors import ConfigError
    from handctl.sim import SimWorld

    for canonical, old in (("sim://hand/allegro", "sim://allegro"), ("sim://hand/glove", "sim://glove")):
        with handctl.open_hand(canonical, world=SimWorld(seed=0)) as a, handctl.open_hand(old, world=SimWorld(seed=0)) as b:
            assert type(a) is type(b)
            assert a.info.backend == b.info.backend == canonical
    with pytest.raises(ConfigError, match="variant"):
        handctl.open_hand("sim://hand/nonexistent")


@pytest.mark.parametrize(("url", "suggestion"), [
    ("sim://hnd", "'sim://hand'"),
    ("sim://fsrbnd", "'sim://fsrband'"),
    ("robolimb+cna://pcan/PCAN_USBBUS1", "'robolimb+can'"),
])
def test_a_misspelled_backend_gets_a_suggestion(url: str, suggestion: str) -> None:
    import handctl
    from handctl.errors import ConfigError

    with pytest.raises(ConfigError, match="did you mean") as err:
        handctl.open(url)
    assert suggestion in str(err.value)


def test_a_misspelled_option_gets_a_suggestion_and_the_list_of_options() -> None:
    import handctl
    from handctl.errors import ConfigError

    with pytest.raises(ConfigError) as err:
        handctl.open_emg("sim://emg?chanels=2")
    text = str(err.value)
    assert "unknown option 'chanels'" in text and "did you mean 'channels'" in text
    assert "sample_rate_hz" in text  # the options that do exist are listed


def test_an_option_far_from_any_gets_no_guess() -> None:
    import handctl
    from handctl.errors import ConfigError

    with pytest.raises(ConfigError) as err:
        handctl.open_emg("sim://emg?zzzzzz=1")
    assert "did you mean" not in str(err.value)
