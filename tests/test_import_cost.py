"""``import handctl`` loads numpy and handctl's own plain modules, nothing else (issue 16).

Counted in modules, not seconds: a timing test would be flaky on a loaded machine, while a
module that sneaks into the import path shows up here every time.
"""

from __future__ import annotations

import json
import subprocess
import sys

PROBE = """
import json, sys
import handctl
third_party = sorted({m.split('.')[0] for m in sys.modules} - set(sys.stdlib_module_names)
                     - {'handctl', '__main__', '_distutils_hack'} )
print(json.dumps({'third_party': [m for m in third_party if not m.startswith('__editable__')],
                  'metadata': 'importlib.metadata' in sys.modules,
                  'handctl': sorted(m for m in sys.modules if m.startswith('handctl'))}))
"""


def _probe() -> dict[str, object]:
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)  # type: ignore[no-any-return]


def test_only_numpy_is_loaded_eagerly() -> None:
    probe = _probe()
    assert probe["third_party"] == ["numpy"], probe["third_party"]
    assert probe["metadata"] is False, "entry points are read when a backend is looked up, not at import"


def test_the_backend_table_and_config_models_load_on_first_use() -> None:
    loaded = set(_probe()["handctl"])  # type: ignore[arg-type]
    assert "handctl.registry" not in loaded and "handctl.config" not in loaded, sorted(loaded)
    assert not any(m.startswith(("handctl.sim", "handctl.drivers", "handctl.cli")) for m in loaded), sorted(loaded)


def test_opening_a_device_still_works_after_the_lazy_import() -> None:
    import handctl

    with handctl.open_hand("sim://hand") as hand:
        assert hand.info.interface == "Hand"
    assert any(spec.key == "sim://hand" for spec in handctl.backends())
