"""Backends by URL: a lazy table of ``(module, class)`` strings plus the
``handctl.backends`` entry-point group.

A URL picks a backend the way pyserial's ``serial_for_url`` does::

    sim://emg?channels=2&seed=3            # in-process fake, chosen by host
    robolimb+can://pcan/PCAN_USBBUS1       # real hardware, chosen by scheme
    vl6180x+i2c:///dev/i2c-1?mux=0x70

The table key is ``scheme://host`` for fakes (``sim://emg``) and the bare scheme for
everything else. No backend module is imported until that backend is chosen, so a
missing optional dependency only matters to the user who needs it, and then raises
:class:`~handctl.errors.BackendUnavailableError` naming the extra to install.

Third-party backends register an entry point in the ``handctl.backends`` group whose
name is the table key and whose value is ``"package.module:Class"``. The class needs
class attributes ``interface`` (``"Hand"``, ``"EMGChannel"``...), ``url_form`` and
``description``, and a ``from_url(url, **kwargs)`` classmethod (see
:func:`config_from_url`).
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeVar
from urllib.parse import parse_qsl, unquote, urlsplit

from .errors import BackendUnavailableError, ConfigError
from .interfaces import INTERFACES

if TYPE_CHECKING:  # pydantic and the config models load with the first backend, not with handctl
    from .config import BackendConfig

__all__ = [
    "BackendSpec",
    "BackendURL",
    "BUILTIN_BACKENDS",
    "parse_url",
    "backends",
    "find_backend",
    "open_device",
    "config_from_url",
    "url_form_of",
]

ENTRY_POINT_GROUP = "handctl.backends"
_C = TypeVar("_C", bound="BackendConfig")


@dataclass(frozen=True)
class BackendSpec:
    """One row of the backend table.

    :ivar key: ``"sim://emg"`` or ``"robolimb+can"``.
    :ivar interface: name of the interface the backend implements (``"*"``: decided by
        what it opens, e.g. a replayed recording).
    :ivar target: ``"module:Class"``, imported only when the backend is opened.
    :ivar url_form: the URL with its options, quoted in errors and ``handctl devices``.
    :ivar requires: import names of optional dependencies (checked without importing).
    :ivar extra: the ``handctl[...]`` extra that provides ``requires``.
    :ivar aliases: older keys that still open this backend (listed, not advertised).
    :ivar python_max: newest Python ``(major, minor)`` the optional dependency has releases
        for (the extra carries the matching marker and installs nothing on a newer Python).
    """

    key: str
    interface: str
    target: str
    url_form: str
    description: str
    requires: tuple[str, ...] = ()
    extra: str | None = None
    source: str = "builtin"
    aliases: tuple[str, ...] = ()
    python_max: tuple[int, int] | None = None

    def missing(self) -> list[str]:
        """Optional dependencies of this backend that are not installed."""
        return [name for name in self.requires if importlib.util.find_spec(name) is None]

    @property
    def available(self) -> bool:
        return not self.missing()

    def install_hint(self) -> str:
        """How to install the optional dependencies on the running Python (or why no extra can)."""
        names = " ".join(self.requires)
        here = sys.version_info[:2]
        if self.python_max is not None and here > self.python_max:
            newest = f"{self.python_max[0]}.{self.python_max[1]}"
            return (f"{names} has no release for Python {here[0]}.{here[1]}, so 'handctl[{self.extra}]' installs "
                    f"nothing here; use a Python <= {newest} environment (or build {names} from source)")
        return f"pip install 'handctl[{self.extra}]'" if self.extra else f"pip install {names}"

    def load(self) -> type:
        """Import and return the backend class.

        :raises BackendUnavailableError: when an optional dependency is missing.
        """
        missing = self.missing()
        if missing:
            raise BackendUnavailableError(
                f"backend {self.key} needs {', '.join(missing)}, which is not installed: {self.install_hint()}",
                extra=self.extra,
                name=missing[0],
            )
        module_name, _, class_name = self.target.partition(":")
        module = importlib.import_module(module_name)
        return getattr(module, class_name)  # type: ignore[no-any-return]


@dataclass(frozen=True)
class BackendURL:
    """A parsed backend URL. ``query`` holds each option once (repeats are rejected)."""

    raw: str
    scheme: str
    host: str
    path: str
    query: Mapping[str, str] = field(default_factory=dict)

    @property
    def key(self) -> str:
        return f"{self.scheme}://{self.host}" if self.host else self.scheme

    @property
    def candidate_keys(self) -> tuple[str, ...]:
        """Table keys this URL may name, most specific first: a fake's variant
        (``sim://hand/allegro``), then ``scheme://host``, then the bare scheme."""
        keys = []
        segment = self.path.strip("/").split("/")[0] if self.host else ""
        if segment:
            keys.append(f"{self.key}/{segment}")
        keys += [self.key, self.scheme]
        return tuple(dict.fromkeys(keys))


def parse_url(url: str) -> BackendURL:
    """Split a backend URL.

    :raises ConfigError: for a URL without a scheme or with a repeated option.
    """
    if not isinstance(url, str) or "://" not in url:
        raise ConfigError(f"expected a backend URL like 'sim://hand' or 'robolimb+can://pcan/PCAN_USBBUS1', got {url!r}")
    parts = urlsplit(url)
    query: dict[str, str] = {}
    for name, value in parse_qsl(parts.query, keep_blank_values=True, strict_parsing=False):
        if name in query:
            raise ConfigError(f"option {name!r} is given twice in {url!r}")
        query[name] = value
    return BackendURL(url, parts.scheme.lower(), parts.netloc, unquote(parts.path), query)


BUILTIN_BACKENDS: tuple[BackendSpec, ...] = (
    BackendSpec("sim://hand", "Hand", "handctl.sim.fakes.hand:SimHand",
                "sim://hand?seed=0&watchdog_s=0.5",
                "fake 6-digit velocity-mode hand (Robo-Limb digit layout) on the SimWorld"),
    BackendSpec("sim://robolimb", "Hand", "handctl.sim.robolimb.hand:SimRoboLimb",
                "sim://robolimb?seed=0&watchdog_s=0.5&unit_variation=0",
                "Robo-Limb firmware emulator on a virtual CAN bus, driven by the real robolimb+can driver"),
    BackendSpec("robolimb+can", "Hand", "handctl.drivers.robolimb.driver:RoboLimbHand",
                "robolimb+can://pcan/PCAN_USBBUS1?bitrate=1000000&watchdog_s=0.5",
                "Touch Bionics Robo-Limb over CAN (python-can: pcan, socketcan, virtual...)", requires=("can",)),
    BackendSpec("sim://emg", "EMGChannel", "handctl.sim.fakes.emg:SimEMG",
                "sim://emg?channels=1&sample_rate_hz=1000&seed=0",
                "fake surface EMG driven by the SimWorld subject's contractions"),
    BackendSpec("sim://fsr", "FSRBand", "handctl.sim.fakes.fsr:SimFSRBand",
                "sim://fsr?sample_rate_hz=1000&excitation_v=0.05&seed=0",
                "fake FSR bands (8 near the elbow, 4 near the wrist) on the SimWorld's simulated forearm"),
    BackendSpec("sim://hand/glove", "Hand", "handctl.sim.fakes.glove:SimSEMGlove",
                "sim://hand/glove?seed=0&watchdog_s=0.5&ramp_per_s=1",
                "in-process SEM Glove fake: assist-force mode, fingertip forces from payload and assistance, ramping watchdog",
                aliases=("sim://glove",)),
    BackendSpec("sim://proximity", "ProximityArray", "handctl.sim.fakes.proximity:SimProximityArray",
                "sim://proximity?sensors=16&period_s=0.01&model=auto&seed=0",
                "fake 16-sensor VL6180X array ray-casting the SimWorld's hand-object scene"),
    BackendSpec("sim://pose", "PoseTracker", "handctl.sim.fakes.pose:SimPoseTracker",
                "sim://pose?rate_hz=200&model=auto&seed=0",
                "fake wrist pose tracker following the SimWorld wrist (T265 error model with a scene)"),
    BackendSpec("sim://hand/allegro", "Hand", "handctl.sim.fakes.allegro:SimAllegroHand",
                "sim://hand/allegro?seed=0&watchdog_s=0.5&max_velocity_rad_s=4",
                "fake 16-joint Allegro hand (joint positions) moving the scene's sensors",
                aliases=("sim://allegro",)),
    BackendSpec("sim://camera", "Camera", "handctl.sim.fakes.camera:SimCamera",
                "sim://camera?width=320&height=240&fps=30&seed=0",
                "fake camera rendering the SimWorld's camera scene"),
    BackendSpec("fsrband+serial", "FSRBand", "handctl.drivers.fsrband.driver:FSRBandSerial",
                "fsrband+serial:///dev/ttyACM0?baud=921600&sample_rate_hz=1000&elbow_sensors=8&wrist_sensors=4",
                "FSR-402 sensor bands SBe (8) + SBw (4) behind a handctl serial bridge"),
    BackendSpec("semglove+serial", "Hand", "handctl.drivers.semglove.driver:SEMGloveSerial",
                "semglove+serial:///dev/ttyACM1?baud=115200&state_rate_hz=100&watchdog_s=0.5&ramp_down_s=0.5",
                "SEM Glove soft hand exoskeleton (assist force) behind a handctl serial bridge"),
    BackendSpec("sim://fsrband", "FSRBand", "handctl.sim.fsrband.emulator:SimFSRBandBridge",
                "sim://fsrband?sample_rate_hz=1000&excitation_v=0.1&corrupt_p=0&drop_p=0&seed=0",
                "the real fsrband+serial driver on an emulated bridge behind an emulated serial port"),
    BackendSpec("sim://semglove", "Hand", "handctl.sim.semglove.emulator:SimSEMGloveBridge",
                "sim://semglove?state_rate_hz=100&watchdog_s=0.5&ramp_down_s=0.5&corrupt_p=0&drop_p=0&seed=0",
                "the real semglove+serial driver on an emulated bridge behind an emulated serial port"),
    BackendSpec("vl6180x+i2c", "ProximityArray", "handctl.drivers.vl6180x.driver:VL6180XArray",
                "vl6180x+i2c:///dev/i2c-1?sensors=16&first_address=0x30&period_ms=20 (or mux=0x70,0x71, or layout=FILE)",
                "VL6180X time-of-flight sensors on Linux i2c-dev (CE-pin addressing, TCA9548A or a layout file)",
                requires=("smbus2",), extra="i2c"),
    BackendSpec("sim://vl6180x", "ProximityArray", "handctl.sim.vl6180x.backend:SimVL6180XArray",
                "sim://vl6180x?sensors=16&period_ms=20&wiring=ce&irq=false&readout=lean&reflectance=0.5&noise_mm=1&seed=0",
                "the real vl6180x+i2c driver on a simulated I2C bus of VL6180X register models ray-casting the scene"),
    BackendSpec("t265", "PoseTracker", "handctl.drivers.t265.driver:T265PoseTracker",
                "t265://[SERIAL]?min_confidence=2&frame_timeout_s=1",
                "Intel RealSense T265 pose tracker (pyrealsense2 <= 2.53.1)",
                requires=("pyrealsense2",), extra="realsense", python_max=(3, 10)),
    BackendSpec("replay", "*", "handctl.recording.replay:ReplaySensor",
                "replay:///path/to/file.hrec?speed=1&loop=false (or /path/to/file.xdf?stream=NAME)",
                "play a handctl recording back through the interface it was recorded from"),
    BackendSpec("lsl", "EMGChannel", "handctl.drivers.lsl.emg:LSLEMGChannel",
                "lsl://<stream name>?source_id=<id>&hostname=<host>&type=EMG&channels=8&sample_rate_hz=1000&unit=uV&resolve_timeout_s=1&max_buffer_s=2",
                "EMG from a Lab Streaming Layer stream, matched by name and source id",
                requires=("pylsl",), extra="lsl"),
    BackendSpec("lsl+fsr", "FSRBand", "handctl.drivers.lsl.inlet:LSLFSRBand",
                "lsl+fsr://<stream name>?source_id=<id>&hostname=<host>&channels=24&resolve_timeout_s=1&max_buffer_s=10&dejitter=false&recover=true",
                "FSR bands published on LSL by handctl stream, matched by name and source id", requires=("pylsl",), extra="lsl"),
    BackendSpec("lsl+proximity", "ProximityArray", "handctl.drivers.lsl.inlet:LSLProximityArray",
                "lsl+proximity://<stream name>?source_id=<id>&hostname=<host>&channels=32&resolve_timeout_s=1&max_buffer_s=10&dejitter=false&recover=true",
                "a proximity array published on LSL by handctl stream, matched by name and source id", requires=("pylsl",), extra="lsl"),
    BackendSpec("lsl+pose", "PoseTracker", "handctl.drivers.lsl.inlet:LSLPoseTracker",
                "lsl+pose://<stream name>?source_id=<id>&hostname=<host>&resolve_timeout_s=1&max_buffer_s=10&dejitter=false&recover=true",
                "a pose tracker published on LSL by handctl stream, matched by name and source id", requires=("pylsl",), extra="lsl"),
    BackendSpec("lsl+hand", "Hand", "handctl.drivers.lsl.inlet:LSLHandMirror",
                "lsl+hand://<stream name>?source_id=<id>&hostname=<host>&resolve_timeout_s=1&max_buffer_s=10&recover=true",
                "read-only mirror of a hand's state published on LSL (commands are refused)", requires=("pylsl",), extra="lsl"),
    BackendSpec("opencv", "Camera", "handctl.drivers.opencv.driver:OpenCVCamera",
                "opencv://0?width=640&height=480&fps=30",
                "camera, video file or stream through OpenCV VideoCapture",
                requires=("cv2",), extra="vision"),
    BackendSpec("emg+serial", "EMGChannel", "handctl.drivers.emg.driver:EMGSerial",
                "emg+serial:///dev/ttyACM0?baud=921600&channels=1&sample_rate_hz=2000&samples_per_packet=16&pga_gain=1",
                "serial ADC sEMG front end (1-16 channels, 1-4 kHz) behind a handctl serial bridge"),
    BackendSpec("sim://emgbridge", "EMGChannel", "handctl.sim.emgbridge.emulator:SimEMGBridge",
                "sim://emgbridge?channels=1&sample_rate_hz=2000&samples_per_packet=16&corrupt_p=0&drop_p=0&seed=0",
                "the real emg+serial driver on an emulated EMG bridge (band-power subject) behind an emulated serial port"),
    BackendSpec("sim://arm", "Arm", "handctl.sim.fakes.arm:SimArm",
                "sim://arm?seed=0&watchdog_s=0.5&stiffness_n_m=1500&damping_ratio=1",
                "fake Cartesian impedance arm (spring-damper toward the set-point) stepped at 1 kHz on the SimClock"),
    BackendSpec("lsl-arm", "Arm", "handctl.drivers.lsl.arm:LSLArm",
                "lsl-arm://<stream name>?source_id=<id>&watchdog_s=0.5&workspace=0.2,0.9,-0.6,0.6,-0.2,0.8",
                "publish Cartesian arm set-points as an LSL stream for an external robot controller (ROS, vendor SDK)",
                requires=("pylsl",), extra="lsl"),
)


def _builtin_table() -> dict[str, BackendSpec]:
    table = {spec.key: spec for spec in BUILTIN_BACKENDS}
    table.update({alias: spec for spec in BUILTIN_BACKENDS for alias in spec.aliases})
    return table


def url_form_of(key: str) -> str:
    """The URL form of the built-in backend ``key``: the one copy, which the backend
    classes quote in their errors and ``handctl devices`` lists.

    :raises KeyError: for a key that is not in the built-in table (a programming error).
    """
    return _builtin_table()[key].url_form


def _entry_point_specs() -> list[BackendSpec]:
    import importlib.metadata  # ~40 ms: read only when a URL is not in the built-in table, or on listing

    specs = []
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        # The class is only imported when listed or opened; a broken plug-in must not
        # break handctl for everyone, so failures here surface only for that backend.
        try:
            cls = ep.load()
            specs.append(BackendSpec(ep.name, str(cls.interface), ep.value, str(cls.url_form),
                                     str(getattr(cls, "description", "")), source=ep.dist.name if ep.dist else "entry point"))
        except Exception as exc:
            specs.append(BackendSpec(ep.name, "?", ep.value, ep.name + "://", f"failed to load: {exc}", source="entry point"))
    return specs


def backends() -> list[BackendSpec]:
    """Every backend: the built-in table, then registered entry points."""
    return list(BUILTIN_BACKENDS) + _entry_point_specs()


def find_backend(url: BackendURL) -> BackendSpec:
    """The table row for ``url``.

    :raises ConfigError: naming the known URL forms.
    """
    table = _builtin_table()
    for key in url.candidate_keys:
        if key in table:
            return table[key]
    for spec in _entry_point_specs():
        if spec.key in url.candidate_keys:
            return spec
    specs = backends()
    known = ", ".join(sorted(s.url_form.split("?")[0] for s in specs))
    keys = sorted({k for s in specs for k in (s.key, *s.aliases)})
    raise ConfigError(f"no backend for {url.raw!r}{_did_you_mean(url.key, keys)}; known forms: {known}")


def _did_you_mean(word: str, choices: list[str]) -> str:
    import difflib

    close = difflib.get_close_matches(word, choices, n=2, cutoff=0.6)
    return f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""


def config_from_url(config_cls: type[_C], url: BackendURL, url_form: str, **fixed: Any) -> _C:
    """Validate ``url.query`` (plus ``fixed`` fields taken from host/path) into ``config_cls``.

    :raises ConfigError: quoting ``url_form`` and naming the bad or unknown option.
    """
    from pydantic import ValidationError

    from .config import format_validation_error

    data: dict[str, Any] = dict(url.query)
    overlap = set(data) & set(fixed)
    if overlap:
        raise ConfigError(f"{url.raw!r}: {sorted(overlap)} come from the URL path, not the query; expected {url_form}")
    data.update(fixed)
    fields = sorted(config_cls.model_fields)
    unknown = [name for name in url.query if name not in config_cls.model_fields]
    if unknown:
        hints = "; ".join(f"unknown option {name!r}{_did_you_mean(name, fields)}" for name in unknown)
        raise ConfigError(f"{url.raw!r}: {hints}; options are {', '.join(fields)}; expected {url_form}")
    try:
        return config_cls.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"{url.raw!r}: {format_validation_error(exc)}; expected {url_form}") from exc


def open_device(url: str, *, interface: str | None = None, do_not_open: bool = False, **kwargs: Any) -> Any:
    """Create the backend for ``url`` and (unless ``do_not_open``) open it.

    :param interface: when given, the backend must implement this interface.
    :param kwargs: passed to the backend (``clock=``, ``world=`` for fakes, ``bus=``...).
    :raises ConfigError: unknown scheme, bad option, or wrong interface.
    :raises BackendUnavailableError: an optional dependency is missing.
    """
    parsed = parse_url(url)
    spec = find_backend(parsed)
    if interface is not None and interface not in INTERFACES:
        raise ConfigError(f"unknown interface {interface!r}; expected one of {sorted(INTERFACES)}")
    if interface is not None and spec.interface not in (interface, "*"):
        raise ConfigError(f"{parsed.raw!r} is a {spec.interface} backend, not a {interface}")
    cls: Any = spec.load()
    device = cls.from_url(parsed, **kwargs)
    if interface is not None and device.info.interface != interface:
        raise ConfigError(f"{parsed.raw!r} opens a {device.info.interface}, not a {interface}")
    if not do_not_open:
        device.open()
    return device
