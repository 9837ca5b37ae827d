"""Structural rules from DESIGN.md: layering, light import, no pickle."""

import ast
import subprocess
import sys
from pathlib import Path

import handctl

PKG = Path(handctl.__file__).parent
NOT_ALGORITHMS = {"drivers", "sim", "testing", "cli"}
HEAVY = ["cv2", "can", "serial", "sklearn", "pyrealsense2", "pylsl", "matplotlib", "smbus2", "pyzbar"]


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0 and node.module:
                names.append(node.module)
            elif node.level > 0:
                # resolve relative imports against the file's package
                base = path.relative_to(PKG.parent).with_suffix("").parts[: -node.level]
                names.append(".".join([*base, node.module] if node.module else base))
                names += [".".join([*base, a.name]) for a in node.names if not node.module]
    return names


def test_algorithms_never_import_drivers_or_sim() -> None:
    offenders = []
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG)
        if len(rel.parts) < 2 or rel.parts[0] in NOT_ALGORITHMS:
            continue
        for name in _imports(path):
            if name.startswith(("handctl.drivers", "handctl.sim")):
                offenders.append(f"{rel} imports {name}")
    assert not offenders, "algorithm packages must depend on interfaces only:\n" + "\n".join(offenders)


def test_drivers_never_import_sim() -> None:
    offenders = [f"{p.relative_to(PKG)} imports {n}" for p in (PKG / "drivers").rglob("*.py")
                 for n in _imports(p) if n.startswith("handctl.sim")] if (PKG / "drivers").exists() else []
    assert not offenders, "\n".join(offenders)


def test_import_handctl_is_light() -> None:
    probe = f"import sys, handctl; print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"import handctl pulled in: {out.stdout.strip()}"


def test_no_pickle_in_library_code() -> None:
    bad = []
    for path in PKG.rglob("*.py"):
        for name in _imports(path):
            if name.split(".")[0] in {"pickle", "joblib", "dill", "cloudpickle"}:
                bad.append(f"{path.relative_to(PKG)} imports {name}")
        if "allow_pickle=True" in path.read_text(encoding="utf-8"):
            bad.append(f"{path.relative_to(PKG)} loads with allow_pickle=True")
    assert not bad, "\n".join(bad)


def test_library_never_reads_the_wall_clock_or_global_random_state() -> None:
    allowed = {PKG / "clock.py"}
    bad = []
    for path in PKG.rglob("*.py"):
        if path in allowed or "cli" in path.relative_to(PKG).parts or path.name.startswith("bench"):
            continue
        text = path.read_text(encoding="utf-8")
        for needle in ("time.time(", "time.monotonic(", "time.perf_counter(", "np.random.seed(", "np.random.rand",
                       "np.random.normal(", "random.random("):
            if needle in text:
                bad.append(f"{path.relative_to(PKG)} uses {needle}")
    assert not bad, "library code must take a clock and a seeded Generator:\n" + "\n".join(bad)
