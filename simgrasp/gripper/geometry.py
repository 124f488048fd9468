"""The gripper definition: one YAML of dimensions in ``models/grippers/<name>/gripper.yaml``.

This module only reads and checks that file. Where the parts sit for a given grasp is
`simgrasp.gripper.placement`; the MuJoCo model generated from the same numbers is `simgrasp.gripper.mjcf`.

Frame (the grasp frame of a GraspNet-1B row): x approach (wrist toward the object), y closing axis
(jaw 1 at −y, jaw 2 at +y), z = x × y. Lengths in m, masses in kg, forces in N.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from simgrasp.errors import InputError
from simgrasp.fileio.models import models_dir
from simgrasp.fileio.yaml_mapping import read_yaml_mapping

DEFAULT_GRIPPER = "compact_pj"


def grippers_dir() -> Path:
    """`$SIMGRASP_MODELS/grippers`, else `models/grippers` beside the simgrasp package folder."""
    return models_dir() / "grippers"


@dataclass(frozen=True)
class Fingers:
    length: float  # along x, palm front face → fingertip
    thickness: float  # along y, jaw face → outer face
    height: float  # along z


@dataclass(frozen=True)
class Palm:
    width: float  # along y
    depth: float  # along x, front face (finger roots) → back face (wrist flange)
    height: float  # along z


@dataclass(frozen=True)
class Wrist:
    shape: str  # "capsule"
    length: float  # overall, along −x from the palm's back face, end caps included
    radius: float


@dataclass(frozen=True)
class Pads:
    friction: tuple[float, float, float]  # MuJoCo sliding, torsional, rolling
    priority: int
    condim: int


@dataclass(frozen=True)
class Mass:
    base: float  # palm + wrist proxy
    finger: float  # each finger


@dataclass(frozen=True)
class Actuator:
    squeeze_force: float  # N, F: each jaw's normal force when the gripper squeezes
    kp: float  # N/m, position gain on the opening (q1 + q2)
    kv: float  # N s/m, velocity gain on the opening
    damping: float  # N s/m, per finger joint
    armature: float  # kg, per finger joint


@dataclass(frozen=True)
class GripperGeometry:
    """A parallel-jaw gripper: dimensions for the collision checks, and what MuJoCo also needs."""

    name: str
    max_opening: float  # largest distance between the finger inner faces
    fingers: Fingers
    palm: Palm
    wrist: Wrist
    pads: Pads
    mass: Mass
    actuator: Actuator
    source: str = ""  # the YAML file it came from

    @property
    def reach(self) -> float:
        """Overall length along x, fingertips to the back of the wrist proxy."""
        return self.fingers.length + self.palm.depth + self.wrist.length


def gripper_path(name_or_path: str | Path) -> Path:
    """A gripper name (a folder of models/grippers/) or a path to a YAML file or its folder."""
    text = str(name_or_path)
    path = Path(text).expanduser()
    if path.suffix in (".yaml", ".yml"):
        return path
    if path.is_dir():
        return path / "gripper.yaml"
    if "/" not in text and "\\" not in text:
        return grippers_dir() / text / "gripper.yaml"
    return path / "gripper.yaml"


def load_gripper(name_or_path: str | Path = DEFAULT_GRIPPER) -> GripperGeometry:
    """Read and check a gripper YAML. Any problem is an InputError naming the file."""
    path = gripper_path(name_or_path)
    data = read_yaml_mapping(path, "gripper definition",
                             f"gripper definition not found (looked for '{name_or_path}')")
    geometry = _build(GripperGeometry, data, "", str(path), skip=frozenset({"source"}))
    geometry = dataclasses.replace(geometry, source=str(path))
    check_gripper(geometry, str(path))
    return geometry


def _build(cls: type, data: dict[str, Any], prefix: str, source: str, skip: frozenset[str] = frozenset()) -> Any:
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.name not in skip]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise InputError(source, f"unknown key '{prefix}{unknown[0]}'")
    missing = [n for n in names if n not in data]
    if missing:
        raise InputError(source, f"missing key '{prefix}{missing[0]}'")
    kwargs: dict[str, Any] = {}
    for name in names:
        kwargs[name] = _value(data[name], hints[name], f"{prefix}{name}", source)
    return cls(**kwargs)


def _value(value: Any, hint: Any, where: str, source: str) -> Any:
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise InputError(source, f"'{where}' must be a mapping")
        return _build(hint, value, f"{where}.", source)  # type: ignore[arg-type]
    if typing.get_origin(hint) is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            raise InputError(source, f"'{where}' must be a list of {len(args)} numbers")
        return tuple(_value(v, a, where, source) for v, a in zip(value, args))
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InputError(source, f"'{where}' must be a finite number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(source, f"'{where}' must be an integer, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise InputError(source, f"'{where}' must be a string, got {value!r}")
        return value
    raise TypeError(f"unsupported field type {hint!r}")  # a programming error, not bad input


def check_gripper(g: GripperGeometry, source: str) -> None:
    """The dimensions must describe a gripper that can exist: positive sizes, fingers on the palm."""
    positive = {
        "max_opening": g.max_opening,
        "fingers.length": g.fingers.length, "fingers.thickness": g.fingers.thickness,
        "fingers.height": g.fingers.height,
        "palm.width": g.palm.width, "palm.depth": g.palm.depth, "palm.height": g.palm.height,
        "wrist.length": g.wrist.length, "wrist.radius": g.wrist.radius,
        "mass.base": g.mass.base, "mass.finger": g.mass.finger,
        "actuator.squeeze_force": g.actuator.squeeze_force, "actuator.kp": g.actuator.kp,
    }
    for key, value in positive.items():
        if not value > 0:
            raise InputError(source, f"'{key}' must be > 0, got {value}")
    for key, value in {"actuator.kv": g.actuator.kv, "actuator.damping": g.actuator.damping,
                       "actuator.armature": g.actuator.armature}.items():
        if value < 0:
            raise InputError(source, f"'{key}' must be >= 0, got {value}")
    if not g.name or not g.name.replace("_", "").replace("-", "").isalnum():
        raise InputError(source, f"'name' must be a plain identifier, got {g.name!r}")
    if g.wrist.shape != "capsule":
        raise InputError(source, f"'wrist.shape' must be 'capsule', got {g.wrist.shape!r}")
    if g.wrist.length < 2 * g.wrist.radius:
        raise InputError(source, f"'wrist.length' ({g.wrist.length}) must be at least twice 'wrist.radius' "
                         f"({g.wrist.radius}): it includes both end caps")
    open_span = g.max_opening + 2 * g.fingers.thickness
    if g.palm.width < open_span:
        raise InputError(source, f"'palm.width' ({g.palm.width}) must cover the fully open fingers "
                         f"(max_opening + 2 x fingers.thickness = {open_span:.4g})")
    if g.pads.condim not in (1, 3, 4, 6):
        raise InputError(source, f"'pads.condim' must be 1, 3, 4 or 6, got {g.pads.condim}")
    if any(f < 0 for f in g.pads.friction) or not g.pads.friction[0] > 0:
        raise InputError(source, "'pads.friction' must be non-negative with sliding friction > 0")


def gripper_for(model: str, max_width: float, source: str = "<config>") -> GripperGeometry:
    """The configured gripper, checked against the config: `max_width` may not exceed its max opening."""
    gripper = load_gripper(model)
    if max_width > gripper.max_opening + 1e-12:
        raise InputError(source, f"'gripper.max_width' ({max_width}) exceeds the maximum opening "
                         f"{gripper.max_opening} of gripper '{gripper.name}' ({gripper.source})")
    return gripper


def squeeze_force(gripper: GripperGeometry, override: float | None = None) -> float:
    """F (N): the force each jaw squeezes with, the analytic force limit and the simulated actuator's.

    The gripper's own `actuator.squeeze_force`, unless the config overrides it (`force_closure.fmax`).
    """
    return float(override) if override is not None else float(gripper.actuator.squeeze_force)
