"""VersionedModel files: round trip, and every failure a DataFileError naming the file."""

from pathlib import Path
from typing import ClassVar

import pytest

from handctl.config import VersionedModel
from handctl.errors import DataFileError


class Gains(VersionedModel):
    SCHEMA: ClassVar[str] = "test.gains"
    SCHEMA_VERSION: ClassVar[int] = 2

    gain_v_per_n: float = 1.0


def test_save_and_load_round_trip(tmp_path: Path) -> None:
    path = Gains(gain_v_per_n=0.25).save(tmp_path / "g.json")
    loaded = Gains.load(path)
    assert loaded.gain_v_per_n == 0.25 and loaded.schema_name == "test.gains" and loaded.schema_version == 2
    assert not (tmp_path / "g.json.tmp").exists()


def test_save_to_a_missing_directory_names_the_file(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match="no-dir"):
        Gains().save(tmp_path / "no-dir" / "g.json")


@pytest.mark.parametrize(("text", "why"), [
    ("{", "not valid JSON"),
    ("[1]", "expected a JSON object"),
    ('{"schema_name": "other"}', "schema_name"),
    ('{"schema_name": "test.gains", "schema_version": 3}', "schema_version 3"),
    ('{"gain_v_per_n": "x"}', "gain_v_per_n"),
    ('{"gian_v_per_n": 1}', "gian_v_per_n"),
])
def test_bad_files_name_the_file_and_the_problem(tmp_path: Path, text: str, why: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(DataFileError, match="bad.json") as err:
        Gains.load(path)
    assert why in str(err.value)
