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


def test_drivers_never_import_algorithm_packages() -> None:
    """A driver needs only the interfaces, types, clock and device data (top-level modules such
    as robolimb_table); what an algorithm would give it is injected through a small Protocol
    (e.g. the Robo-Limb's ClosureEstimator). Three packages are not algorithms and sit below
    the drivers: ``hands`` (hand descriptions as data: kinematics, sensor mounts),
    ``recording`` (the frame <-> channel layout recordings, XDF and LSL share; its replay
    backend is itself a backend) and ``robolimb_listener`` (the current listener the
    Robo-Limb driver runs to report closure: pure computation on the feedback stream, one
    package only because it is too long for one module)."""
    packages = {p.name for p in PKG.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    allowed = {"drivers", "hands", "recording", "robolimb_listener"}
    offenders = []
    for path in (PKG / "drivers").rglob("*.py"):
        for name in _imports(path):
            parts = name.split(".")
            if parts[0] == "handctl" and len(parts) > 1 and parts[1] in packages - allowed:
                offenders.append(f"{path.relative_to(PKG)} imports {name}")
    assert not offenders, "drivers must not import algorithm (or sim, cli) packages:\n" + "\n".join(offenders)


def test_no_getattr_probing_for_hand_methods() -> None:
    """The fault contract is in the Hand interface: nothing probes a hand for methods outside it."""
    probes = ("clear_stall", '"clock"', "'clock'", '"call_at"', "'call_at'")
    offenders = [f"{p.relative_to(PKG)}: {line.strip()}" for p in PKG.rglob("*.py")
                 for line in p.read_text(encoding="utf-8").splitlines()
                 if "getattr(" in line and any(x in line for x in probes) and p.parent.name != "testing"]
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


WALL_CLOCK = {"time", "time_ns", "monotonic", "monotonic_ns", "perf_counter", "perf_counter_ns", "process_time",
              "process_time_ns", "now", "utcnow", "today"}
# numpy.random names that build an explicit generator; every other attribute is the global state
SEEDED_NP = {"default_rng", "Generator", "SeedSequence", "Philox", "PCG64", "PCG64DXSM", "MT19937", "SFC64", "BitGenerator"}


def _clock_and_random_misuse(tree: ast.AST) -> list[str]:
    """Names a module uses to read real time or global random state, found in the syntax tree."""
    bad: list[str] = []
    # names the modules are bound to in this file (`import time as t`, `import numpy.random as npr`)
    time_names, np_random_names = {"time"}, set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name == "time":
                    time_names.add(a.asname or "time")
                elif a.name == "numpy.random" and a.asname:
                    np_random_names.add(a.asname)
        elif isinstance(node, ast.ImportFrom) and node.module == "numpy" and any(a.name == "random" for a in node.names):
            np_random_names.update(a.asname or "random" for a in node.names if a.name == "random")
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            bad += [f"import {a.name}" for a in node.names if a.name == "random"]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = {a.name for a in node.names}
            if node.module == "random":
                bad.append("from random import ...")
            elif node.module == "time" and names & WALL_CLOCK:
                bad.append(f"from time import {sorted(names & WALL_CLOCK)}")
            elif node.module == "datetime" and names & {"datetime", "date"}:
                bad.append("from datetime import ...")
            elif node.module == "numpy.random" and names - SEEDED_NP:
                bad.append(f"from numpy.random import {sorted(names - SEEDED_NP)}")
        elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            if node.value.id in time_names and node.attr in WALL_CLOCK:
                bad.append(f"time.{node.attr}")
            elif node.value.id in np_random_names and node.attr not in SEEDED_NP:
                bad.append(f"np.random.{node.attr}")
            elif node.value.id in {"datetime", "date"} and node.attr in {"now", "utcnow", "today"}:
                bad.append(f"{node.value.id}.{node.attr}")
        elif (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Attribute)
              and isinstance(node.value.value, ast.Name) and node.value.value.id in {"np", "numpy"}
              and node.value.attr == "random" and node.attr not in SEEDED_NP):
            bad.append(f"np.random.{node.attr}")
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "default_rng"
                and (not node.args or (isinstance(node.args[0], ast.Constant) and node.args[0].value is None))):
            bad.append("default_rng() without a seed")
    return bad


def test_clock_and_random_scan_catches_the_usual_spellings() -> None:
    samples = ["from time import monotonic", "import random", "from random import uniform", "x = time.time_ns()",
               "rng = np.random.default_rng()", "rng = np.random.default_rng(None)", "np.random.choice(3)",
               "from numpy.random import rand", "t = datetime.now()", "t = time.perf_counter()",
               "import time as _t\n_t.monotonic()", "import numpy.random as npr\nnpr.uniform()",
               "from numpy import random as r\nr.normal()"]
    for sample in samples:
        assert _clock_and_random_misuse(ast.parse(sample)), sample
    for fine in ["rng = np.random.default_rng(seed)", "np.random.Generator(np.random.Philox(key=1))",
                 "from time import sleep", "clock.time()"]:
        assert not _clock_and_random_misuse(ast.parse(fine)), fine


def test_library_never_reads_the_wall_clock_or_global_random_state() -> None:
    # clock.py is the one place real time is read; cli/ benchmarks measure wall time on purpose
    allowed = {PKG / "clock.py"}
    bad = []
    for path in PKG.rglob("*.py"):
        if path in allowed:
            continue
        in_cli = "cli" in path.relative_to(PKG).parts
        for use in _clock_and_random_misuse(ast.parse(path.read_text(encoding="utf-8"))):
            if in_cli and use.startswith(("time.", "from time")):
                continue  # demo/evaluate output must still be seed-determined, so only wall time is allowed here
            bad.append(f"{path.relative_to(PKG)} uses {use}")
    assert not bad, "library code must take a clock and a seeded Generator:\n" + "\n".join(bad)


def test_no_module_imports_an_optional_extra_at_import_time() -> None:
    # `import handctl` alone is not enough: a user importing handctl.vision or a driver module
    # without the extra installed must still get a clear error only when the backend is used
    optional = ["cv2", "sklearn", "pylsl", "matplotlib", "smbus2", "pyzbar", "pyrealsense2", "segno"]
    probe = ("import sys, importlib, pkgutil, handctl\n"
             "for info in pkgutil.walk_packages(handctl.__path__, 'handctl.'):\n"
             "    if not info.name.endswith('__main__'):  # runs the CLI\n"
             "        importlib.import_module(info.name)\n"
             f"print(' '.join(m for m in {optional!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"importing handctl's modules pulled in: {out.stdout.strip()}"


def test_errors_raised_are_handctl_errors() -> None:
    """errors.py promises that everything handctl raises derives from HandctlError (and a builtin,
    so ``except ValueError`` still works). A bare ValueError or RuntimeError may only be raised
    inside a pydantic validator, where pydantic turns it into a ValidationError that handctl then
    reports as ConfigError/DataFileError. (Lookups raising KeyError and type checks raising
    TypeError remain, as Python's own protocols do.)"""
    offenders = []
    for path in PKG.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))

        def visit(node: ast.AST, in_validator: bool, path: Path = path) -> None:
            for child in ast.iter_child_nodes(node):
                inside = in_validator
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    inside = inside or any("validator" in ast.unparse(d) for d in child.decorator_list)
                if (isinstance(child, ast.Raise) and isinstance(child.exc, ast.Call) and isinstance(child.exc.func, ast.Name)
                        and child.exc.func.id in {"ValueError", "RuntimeError", "Exception"} and not inside):
                    offenders.append(f"{path.relative_to(PKG)}:{child.lineno} raises {child.exc.func.id}")
                visit(child, inside, path)

        visit(tree, False)
    assert not offenders, "raise a handctl.errors class instead:\n" + "\n".join(sorted(offenders))
