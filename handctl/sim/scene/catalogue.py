"""Object specifications: ``kind:key=value,...`` strings and the P2GI object sets.

Sizes in a spec are millimetres, angles degrees::

    sphere:d=50                       cylinder:d=50,h=120          box:l=57,w=57,h=57
    sphere:d=20,stand=60              (resting on a 60 mm post, as the training spheres do)
    plate:t=10,w=80,h=120             (a plate stands with its thin side along world y)
    cylinder:d=20,h=120,lying=1       (axis horizontal, along world y)

Placement keys for any kind: ``px``, ``py`` (mm on the table, default 350, 0), ``yaw``
(deg about the vertical). Named objects: the P2GI training set of seed 000, Fig. 4
(``SS MS LS`` spheres and ``SC MC LC`` cylinders of 20/50/80 mm, ``PL`` the 10 mm plate)
and stand-ins for its unknown test objects (``can jar rubiks pencil card file``).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import ConfigError
from ...hands.frames import rot_x, rot_z
from .shapes import Box, Cylinder, Primitive, SceneObject, Sphere

__all__ = ["parse_object", "TRAINING_OBJECTS", "TEST_OBJECTS", "NAMED_OBJECTS"]

#: seed 000, Fig. 4: the seven training objects
TRAINING_OBJECTS: dict[str, str] = {
    "SS": "sphere:d=20,stand=60", "MS": "sphere:d=50,stand=60", "LS": "sphere:d=80,stand=60",
    "SC": "cylinder:d=20,h=120", "MC": "cylinder:d=50,h=120", "LC": "cylinder:d=80,h=120",
    "PL": "plate:t=10,w=80,h=120",
}
#: seed 000, Fig. 5 (ADL objects), as composites of primitives with everyday sizes
TEST_OBJECTS: tuple[str, ...] = ("can", "jar", "rubiks", "pencil", "card", "file")
NAMED_OBJECTS = tuple(TRAINING_OBJECTS) + TEST_OBJECTS

_KEYS = {
    "sphere": {"d", "stand"},
    "cylinder": {"d", "h", "lying"},
    "box": {"l", "w", "h"},
    "plate": {"t", "w", "h"},
}
_PLACE = {"px", "py", "yaw", "tilt"}


def _named(name: str) -> tuple[list[Primitive], int, float]:
    mm = 1e-3
    if name == "can":  # 330 ml drink can
        return [Cylinder(radius=33 * mm, height=122 * mm)], 0, 66 * mm
    if name == "jar":  # mayonnaise jar: body and a narrower lid
        return [Cylinder(radius=40 * mm, height=110 * mm),
                Cylinder(radius=35 * mm, height=18 * mm, pos=np.array([0.0, 0.0, 110 * mm]))], 0, 80 * mm
    if name == "rubiks":
        return [Box(size=(57 * mm, 57 * mm, 57 * mm))], 0, 57 * mm
    if name == "pencil":  # pencil standing in a pen holder, leaning 5 degrees
        lean = rot_x(math.radians(5.0))
        return [Cylinder(radius=3.5 * mm, height=190 * mm, rot=lean, pos=np.array([0.0, 0.0, 5 * mm])),
                Cylinder(radius=36 * mm, height=60 * mm)], 0, 7 * mm
    if name == "card":  # business card standing in a holder (thin side along y)
        return [Box(size=(90 * mm, 1.0 * mm, 55 * mm), pos=np.array([0.0, 0.0, 20 * mm])),
                Box(size=(60 * mm, 30 * mm, 22 * mm))], 0, 1.0 * mm
    if name == "file":  # a ring file upright in a file holder
        return [Box(size=(240 * mm, 25 * mm, 300 * mm), pos=np.array([0.0, 0.0, 8 * mm])),
                Box(size=(250 * mm, 90 * mm, 8 * mm))], 0, 25 * mm
    raise KeyError(name)


def parse_object(spec: str, *, table_z: float = 0.0) -> SceneObject:
    """Build the object of ``spec`` standing on a table whose top is at ``table_z`` m.

    :raises ConfigError: for an unknown kind, key or a non-positive size, naming the forms.
    """
    text = spec.strip()
    if text in TRAINING_OBJECTS:
        return _rename(parse_object(TRAINING_OBJECTS[text], table_z=table_z), text)
    kind, _, args = text.partition(":")
    values: dict[str, float] = {}
    for item in filter(None, (a.strip() for a in args.split(","))):
        key, eq, raw = item.partition("=")
        try:
            if not eq:
                raise ValueError
            values[key.strip()] = float(raw)
        except ValueError:
            raise ConfigError(f"object {spec!r}: expected key=number, got {item!r}") from None
    place = {k: values.pop(k) for k in list(values) if k in _PLACE}
    mm = 1e-3
    size = float("nan")
    grasp = 0
    if kind in TEST_OBJECTS:
        if values:
            raise ConfigError(f"object {spec!r}: {kind} takes only placement keys {sorted(_PLACE)}")
        parts, grasp, size = _named(kind)
    elif kind in _KEYS:
        unknown = set(values) - _KEYS[kind]
        if unknown:
            raise ConfigError(f"object {spec!r}: unknown keys {sorted(unknown)}; {kind} takes "
                              f"{sorted(_KEYS[kind] | _PLACE)}")
        if any(v <= 0 for k, v in values.items() if k != "lying"):
            raise ConfigError(f"object {spec!r}: sizes must be positive millimetres")
        if kind == "sphere":
            size = values.get("d", 50.0) * mm
            stand = values.get("stand", 0.0) * mm
            parts = [Sphere(radius=size / 2, pos=np.array([0.0, 0.0, stand]))]
            if stand > 0:  # a post under the sphere (the grasp still aims at the sphere)
                parts.append(Cylinder(radius=min(0.006, size / 4), height=stand + size / 4))
        elif kind == "cylinder":
            size = values.get("d", 50.0) * mm
            h = values.get("h", 120.0) * mm
            if values.get("lying", 0.0):
                # axis along world y, resting on its side
                parts = [Cylinder(radius=size / 2, height=h, rot=rot_x(-math.pi / 2),
                                  pos=np.array([0.0, -h / 2, size / 2]))]
            else:
                parts = [Cylinder(radius=size / 2, height=h)]
        elif kind == "box":
            dims = (values.get("l", 57.0) * mm, values.get("w", 57.0) * mm, values.get("h", 57.0) * mm)
            size = min(dims[:2])
            parts = [Box(size=dims)]
        else:  # plate
            size = values.get("t", 10.0) * mm
            parts = [Box(size=(values.get("w", 80.0) * mm, size, values.get("h", 120.0) * mm))]
    else:
        raise ConfigError(f"unknown object {spec!r}; expected one of {sorted(_KEYS)} with key=value sizes in mm, "
                          f"or a named object {list(NAMED_OBJECTS)}")
    tilt = place.get("tilt", 0.0)
    if tilt:
        if not -60.0 <= tilt <= 60.0:
            raise ConfigError(f"object {spec!r}: tilt must be within +-60 degrees, got {tilt:g}")
        # the grasped part leans about the world x axis through its base (a pencil in a holder)
        parts[grasp] = parts[grasp].placed(rot_x(math.radians(tilt)), np.zeros(3))
    rot = rot_z(math.radians(place.get("yaw", 0.0)))
    pos = np.array([place.get("px", 350.0) * mm, place.get("py", 0.0) * mm, table_z])
    return SceneObject(text, tuple(p.placed(rot, pos) for p in parts), grasp, size)


def _rename(obj: SceneObject, name: str) -> SceneObject:
    return SceneObject(name, obj.parts, obj.grasp_part, obj.size_m)
