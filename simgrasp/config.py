"""Typed configuration, loaded from YAML.

The defaults are the dataclass fields below, the one source of truth; configs/default.yaml lists
every key with the same value and documents it (a test holds them equal, key by key).

Unknown keys and wrong types are input errors, so a typo never silently falls back to a default.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from simgrasp.errors import InputError

# Physical limits of the object's settings; beyond them a value is a typo, and k * m * g may overflow.
MAX_FRICTION = 2.0  # Coulomb mu at the jaws is in (0, 2]: rubber on rubber is about 1, 2 is already extreme
MAX_MASS = 1e4  # kg, a given mass (--mass, a run config's objects[].mass) is in (0, 1e4]
MAX_DENSITY = 1e5  # kg/m^3, a density (object.density, --density) is in (0, 1e5]: osmium is 2.26e4
# CoACD's settings: below these it hangs (resolution 0, mcts_iterations 1), aborts the process
# (preprocess_resolution < 5) or cannot form a hull (max_ch_vertex < 4). CoACD documents resolution
# 1e3-1e4, preprocess_resolution 20-100, mcts_iterations 60-2000.
COACD_MINIMA = {"resolution": 100, "preprocess_resolution": 20, "mcts_iterations": 10, "max_ch_vertex": 4}


@dataclass(frozen=True)
class ObjectConfig:
    density: float = 500.0  # kg/m^3, used when no mass is given
    friction: float = 0.35  # Coulomb friction coefficient mu at the jaw contacts, in (0, 2] (MAX_FRICTION)
    repair: bool = False  # fill holes / fix winding before refusing a non-watertight mesh
    gravity: tuple[float, float, float] = (0.0, 0.0, -1.0)  # lone object: direction in object frame


@dataclass(frozen=True)
class SDFConfig:
    spacing: float = 0.002  # m, grid node spacing
    padding: float = 0.02  # m, margin around the mesh bounds
    cache_dir: str = "~/.cache/simgrasp/sdf"  # SDF grids and checked meshes (`objects.model.load_solid`); "" disables it


@dataclass(frozen=True)
class NMSConfig:
    translation: float = 0.03  # m
    rotation_deg: float = 30.0  # degrees


@dataclass(frozen=True)
class PairingConfig:
    d_c2c_min: float = 0.06  # m, keep pairs with d_c2c > this
    d_c2c_fallback: float = 0.045  # m, used when no pair passes d_c2c_min
    d_w2w_min: float = 0.10  # m, keep pairs with wrist-to-wrist distance > this
    alpha: float = 0.05  # m, weight of the closing-axis term in d_c2c
    d_approach: float = 0.10  # m, wrist point is t - d_approach * x
    chunk_rows: int = 256  # grasps per row block when forming pairs (bounds memory)
    distance_pruning: bool = True  # false: every pair goes on to the collision checks


@dataclass(frozen=True)
class ContactConfig:
    tolerance: float = 1e-4  # m, bisection refinement of the zero crossing
    step_fraction: float = 0.5  # march step as a fraction of the SDF spacing
    jaw: Literal["pad", "line"] = "pad"  # pad: the finger's flat jaw face touches; line: the jaw line (point finger)
    pad_spacing: float = 0.002  # m, spacing of the lines that cover the jaw face
    pad_tolerance: float = 0.0005  # m, crossings this close to the first touch form the contact
    max_lag: float = 0.003  # m, jaws whose common contact lags a first touch by more than this are unbalanced
    normals: Literal["pad", "seat", "mesh", "sdf"] = "mesh"  # mesh: the closest facing triangle's smoothed normal,
    # the normal the surface really presents under a rigidly held jaw; pad: the jaw face's normal (jaw: pad only);
    # seat: the face's where the object seats on it, else the mesh's; sdf: -grad(phi)
    feature_angle_deg: float = 30.0  # degrees, faces that turn less than this are smoothed together
    seat_angle_deg: float = 5.0  # degrees, pad normals: the object seats on the jaw face where its surface is this parallel
    seat_depth: float = 0.01  # m, ... within this of the jaw's first touch
    seat_turn_deg: float = 10.0  # degrees, pad model: the object may turn up to this to seat between the two jaws


@dataclass(frozen=True)
class ForceClosureConfig:
    k: float = 10.0  # external load is k * m * g along gravity
    g: float = 9.81  # m/s^2
    fmax: float | None = None  # N, the force limit F; None: the gripper's squeeze force (actuator.squeeze_force)
    force_limit: Literal["normal", "norm", "gripper"] = "gripper"  # gripper: f_n1 + f_n2 <= 2F per gripper (coupled
    # fingers squeezed with F, as simulated); normal: 0 <= f_n <= F per jaw; norm: |f| <= F
    eps: float = 1e-5  # pass when the wrench residual is below eps
    rank_tol: float = 1e-6  # relative singular-value threshold for rank(G) = 6
    solver: Literal["reference", "fast"] = "fast"
    quality: bool = True  # compute k*, the largest multiple of the weight that is held
    max_iter: int = 3000  # fast path: iterations per pair before the reference solver takes over
    quality_rtol: float = 1e-3  # fast path: k* is bracketed to this relative width
    threads: int = 0  # fast path: compiled threads; 0 uses every core


@dataclass(frozen=True)
class GripperConfig:
    max_width: float = 0.10  # m, the maximum jaw opening
    model: str = "compact_pj"  # a name in models/grippers/ or a path to a gripper.yaml


@dataclass(frozen=True)
class CollisionConfig:
    enabled: bool = True  # the exact collision checks after distance pruning
    opening_margin: float = 0.01  # m, the gripper closes from width + margin (capped at its max opening)
    penetration_tolerance: float = 0.0005  # m, deepest allowed penetration of the object, table or scene
    clearance: float = 0.0  # m, the two grippers must stay this far apart
    approach_distance: float = 0.10  # m, the gripper's path back along -x that must be free too
    table: bool = False  # check a table plane (a scene's table, else a plane under the object along gravity)


@dataclass(frozen=True)
class SamplerConfig:
    grasps: int = 500  # grasps per object after NMS (the best by score)
    surface_samples: int = 1000  # surface points per sampling round
    max_rounds: int = 10  # rounds before settling for fewer grasps
    approach_angles: int = 12  # approach directions swept about each closing axis
    axis_jitter_deg: float = 10.0  # closing directions drawn in this cone about the inward normal
    width_margin: float = 0.01  # m, width = contact distance + margin
    depth: float = 0.02  # m, fingertips reach this far beyond t along the approach
    contact_match: float = 0.001  # m, SDF jaw contacts must lie this close to the ray contacts


@dataclass(frozen=True)
class CoACDConfig:
    threshold: float = 0.03  # CoACD concavity threshold: lower gives more, tighter hulls
    max_convex_hull: int = 64  # at most this many hulls (-1: no limit)
    preprocess_mode: Literal["auto", "on", "off"] = "auto"  # CoACD's manifold preprocessing
    preprocess_resolution: int = 30  # voxel resolution of that preprocessing
    resolution: int = 1000  # surface samples per hull for the concavity metric
    mcts_iterations: int = 60  # Monte-Carlo tree search iterations per cut
    max_ch_vertex: int = 128  # vertices per hull at most
    seed: int = 0  # CoACD's own random seed
    cache_dir: str = "~/.cache/simgrasp/coacd"  # "" disables the on-disk cache


@dataclass(frozen=True)
class SimConfig:
    timestep: float = 0.002  # s
    integrator: Literal["implicitfast", "Euler", "RK4", "implicit"] = "implicitfast"
    iterations: int = 50  # constraint solver iterations
    impratio: float = 10.0  # frictional-to-normal impedance ratio (elliptic cones slip less with > 1)
    contact_solref: tuple[float, float] = (0.005, 1.0)  # time constant (s) and damping ratio of contacts
    table: bool = False  # a table plane under the object (gravity 1 g while the grippers close)
    opening_margin: float = 0.01  # m, grippers start open at width + margin
    backoff: float = 0.05  # m, grippers start this far back along -approach
    approach_time: float = 0.15  # s
    close_speed: float = 0.05  # m/s, each jaw's speed while closing, before it touches (no impact)
    squeeze_time: float = 0.1  # s, the squeeze force rises from contact to F in this time
    squeeze_settle: float = 0.05  # s, closing ends once all pads press at F and the fingers are still this long
    close_time: float = 0.6  # s, the longest closing may take
    settle_time: float = 0.1  # s, after gravity becomes gravity_scale x g
    gravity_scale: float = 10.0  # the load during lift, shake and hold, in g
    lift_height: float = 0.10  # m
    lift_time: float = 0.3  # s
    shake_translation: float = 0.02  # m, amplitude along each of x, y, z
    shake_rotation_deg: float = 15.0  # degrees, amplitude about each of x, y, z
    shake_frequency: float = 3.25  # Hz; one period per axis, six axes in turn (peaks 2 g and 256 rad/s²)
    hold_time: float = 0.3  # s
    ramp_time: float = 2.0  # s, the load ramp from 1 to ramp_max weights (geometric) after the lift
    ramp_max: float = 60.0  # weights, where the ramp ends; k_sim = ramp_max for a grasp that never let go
    patch_tolerance: float = 0.015  # m, "displaced": a pad presses this far from its analytic contact patch
    push_translation: float = 0.01  # m, "pushed": closing moved the object more than this ...
    push_rotation_deg: float = 10.0  # degrees ... or turned it more than this
    slip_translation: float = 0.005  # m, the grasp let go: a contact point slipped this far in its gripper's frame ...
    slip_rotation_deg: float = 15.0  # degrees ... or the object turned this far relative to a gripper
    support_fraction: float = 0.1  # "supported": palm, wrist or fingertips carried more than this share of the load
    # a composed scene's object: its pairs run with the target alone (target) or in its scene, the table and the
    # other objects at their settled poses (neighbours); files without a stored scene always run the target alone
    scene_context: Literal["target", "neighbours"] = "target"
    knock_translation: float = 0.01  # m, "knocked": a neighbour a gripper touched moved this far from its rest ...
    knock_rotation_deg: float = 15.0  # degrees ... or turned this far
    record_rate: float = 50.0  # Hz, trajectory samples kept per trial
    negatives: Literal["equal", "none"] = "equal"  # default selection adds as many failing pairs as passing
    workers: int = 0  # processes; 0 uses every core


@dataclass(frozen=True)
class Config:
    seed: int = 0
    object: ObjectConfig = field(default_factory=ObjectConfig)
    sdf: SDFConfig = field(default_factory=SDFConfig)
    nms: NMSConfig = field(default_factory=NMSConfig)
    pairing: PairingConfig = field(default_factory=PairingConfig)
    contacts: ContactConfig = field(default_factory=ContactConfig)
    force_closure: ForceClosureConfig = field(default_factory=ForceClosureConfig)
    gripper: GripperConfig = field(default_factory=GripperConfig)
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    sampler: SamplerConfig = field(default_factory=SamplerConfig)
    coacd: CoACDConfig = field(default_factory=CoACDConfig)
    sim: SimConfig = field(default_factory=SimConfig)

    def to_dict(self) -> dict[str, Any]:
        return _to_plain(dataclasses.asdict(self))

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False)


def _to_plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _to_plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [_to_plain(v) for v in value]
    return value


def _coerce(value: Any, hint: Any, where: str, source: str) -> Any:
    origin = typing.get_origin(hint)
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise InputError(source, f"'{where}' must be a mapping")
        return _build(hint, value, where, source)
    if origin is Literal:
        if value not in typing.get_args(hint):
            raise InputError(source, f"'{where}' must be one of {list(typing.get_args(hint))}, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:  # tuple[X, ...]: any length
            if not isinstance(value, (list, tuple)):
                raise InputError(source, f"'{where}' must be a list")
            return tuple(_coerce(v, args[0], where, source) for v in value)
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            raise InputError(source, f"'{where}' must be a list of {len(args)} numbers")
        return tuple(_coerce(v, a, where, source) for v, a in zip(value, args))
    if hint is bool:
        if not isinstance(value, bool):
            raise InputError(source, f"'{where}' must be true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(source, f"'{where}' must be an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, str):  # PyYAML reads 1e-6 (no dot) as a string
            try:
                value = float(value)
            except ValueError:
                raise InputError(source, f"'{where}' must be a number, got {value!r}") from None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(source, f"'{where}' must be a number, got {value!r}")
        if not np.isfinite(value):
            raise InputError(source, f"'{where}' must be finite, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise InputError(source, f"'{where}' must be a string, got {value!r}")
        return value
    if isinstance(hint, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None and len(args) < len(typing.get_args(hint)):
            return None
        if len(args) == 1:
            return _coerce(value, args[0], where, source)
        return value
    return value


def _build(cls: type, data: dict[str, Any], prefix: str, source: str) -> Any:
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        where = f"{prefix}.{unknown[0]}" if prefix else unknown[0]
        raise InputError(source, f"unknown config key '{where}'")
    kwargs = {}
    for key, value in data.items():
        where = f"{prefix}.{key}" if prefix else key
        kwargs[key] = _coerce(value, hints[key], where, source)
    return cls(**kwargs)


def typed_from_mapping(cls: type, data: dict[str, Any], source: str, prefix: str = "") -> Any:
    """A frozen dataclass from a YAML mapping: unknown keys and wrong types are InputErrors naming the key."""
    if not isinstance(data, dict):
        raise InputError(source, f"'{prefix or 'top level'}' must be a mapping")
    return _build(cls, data, prefix, source)


def config_from_dict(data: dict[str, Any], source: str = "<config>") -> Config:
    cfg = _build(Config, data, "", source)
    validate_config(cfg, source)
    return cfg


def _read_config_file(path: Path) -> dict[str, Any]:
    """The config file's mapping; an unreadable file (permissions, a device error) is an InputError naming it."""
    from simgrasp.fileio.yaml_mapping import read_yaml_mapping

    try:
        return read_yaml_mapping(path, "config", "config file not found")
    except OSError as exc:
        raise InputError(path, f"cannot read config file ({exc.strerror or type(exc).__name__})") from None
    except UnicodeDecodeError:
        raise InputError(path, "config file is not UTF-8 text") from None


def load_config(path: str | Path | None) -> Config:
    """Load a YAML config; missing keys take their defaults. `None` gives the defaults."""
    if path is None:
        return Config()
    path = Path(path)
    return config_from_dict(_read_config_file(path), str(path))


def flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings by dotted key: {'object': {'friction': 0.4}} -> {'object.friction': 0.4}."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        out.update(flatten(value, f"{dotted}.") if isinstance(value, dict) else {dotted: value})
    return out


def config_keys(path: str | Path | None) -> frozenset[str]:
    """The dotted keys a config file sets itself ('object.friction', 'seed'), not the defaulted ones."""
    if path is None:
        return frozenset()
    return frozenset(flatten(_read_config_file(Path(path))))


def check_seed_and_limits(cfg: Config, source: str) -> None:
    """The run seed, the object's physical limits and CoACD's settings (InputError naming the key)."""
    if cfg.seed < 0:
        raise InputError(source, f"'seed' must be a non-negative integer, got {cfg.seed}")
    if not 0 < cfg.object.friction <= MAX_FRICTION:
        raise InputError(source, f"'object.friction' must be in (0, {MAX_FRICTION:g}] (Coulomb mu), "
                         f"got {cfg.object.friction}")
    if not 0 < cfg.object.density <= MAX_DENSITY:
        raise InputError(source, f"'object.density' must be > 0 and at most {MAX_DENSITY:g} kg/m^3, "
                         f"got {cfg.object.density}")
    for name, least in COACD_MINIMA.items():
        if getattr(cfg.coacd, name) < least:
            raise InputError(source, f"'coacd.{name}' must be >= {least}, got {getattr(cfg.coacd, name)}")
    if not (cfg.coacd.max_convex_hull >= 1 or cfg.coacd.max_convex_hull == -1):
        raise InputError(source, f"'coacd.max_convex_hull' must be >= 1, or -1 for no limit, "
                         f"got {cfg.coacd.max_convex_hull}")


def validate_config(cfg: Config, source: str) -> None:
    check_seed_and_limits(cfg, source)
    positive = {
        "object.density": cfg.object.density,
        "sdf.spacing": cfg.sdf.spacing,
        "force_closure.k": cfg.force_closure.k,
        "force_closure.g": cfg.force_closure.g,
        "force_closure.eps": cfg.force_closure.eps,
        "contacts.tolerance": cfg.contacts.tolerance,
        "contacts.step_fraction": cfg.contacts.step_fraction,
        "contacts.pad_spacing": cfg.contacts.pad_spacing,
        "contacts.feature_angle_deg": cfg.contacts.feature_angle_deg,
        "contacts.seat_angle_deg": cfg.contacts.seat_angle_deg,
        "contacts.seat_depth": cfg.contacts.seat_depth,
        "gripper.max_width": cfg.gripper.max_width,
        "pairing.chunk_rows": cfg.pairing.chunk_rows,
        "sampler.grasps": cfg.sampler.grasps,
        "sampler.surface_samples": cfg.sampler.surface_samples,
        "sampler.max_rounds": cfg.sampler.max_rounds,
        "sampler.approach_angles": cfg.sampler.approach_angles,
        "sampler.depth": cfg.sampler.depth,
        "sampler.contact_match": cfg.sampler.contact_match,
        "force_closure.max_iter": cfg.force_closure.max_iter,
        "force_closure.quality_rtol": cfg.force_closure.quality_rtol,
    }
    for name, value in positive.items():
        if not value > 0:
            raise InputError(source, f"'{name}' must be > 0, got {value}")
    if not 0.0 <= cfg.contacts.seat_turn_deg < 45.0:
        raise InputError(source, f"'contacts.seat_turn_deg' must be in [0, 45), got {cfg.contacts.seat_turn_deg}")
    if cfg.contacts.normals in ("pad", "seat") and cfg.contacts.jaw != "pad":
        raise InputError(source, f"'contacts.normals: {cfg.contacts.normals}' needs 'contacts.jaw: pad' (a jaw line "
                         "has no face); use 'mesh' or 'sdf'")
    if cfg.sim.scene_context == "neighbours" and not cfg.collision.enabled:
        raise InputError(source, "'sim.scene_context: neighbours' needs 'collision.enabled: true': the trial's table "
                         "and neighbours are there, so the grasps must be pruned against them")
    if cfg.force_closure.fmax is not None and not cfg.force_closure.fmax > 0:
        raise InputError(source, f"'force_closure.fmax' must be > 0 or null, got {cfg.force_closure.fmax}")
    if not cfg.collision.penetration_tolerance > 0:
        raise InputError(source, "'collision.penetration_tolerance' must be > 0, "
                         f"got {cfg.collision.penetration_tolerance}")
    for name in ("opening_margin", "clearance", "approach_distance"):
        if not getattr(cfg.collision, name) >= 0:
            raise InputError(source, f"'collision.{name}' must be >= 0, got {getattr(cfg.collision, name)}")
    if not cfg.gripper.model:
        raise InputError(source, "'gripper.model' must name a gripper")
    sim_positive = ("timestep", "iterations", "impratio", "approach_time", "close_speed", "squeeze_time", "close_time",
                    "gravity_scale", "lift_time", "shake_frequency", "hold_time", "ramp_time", "push_translation",
                    "push_rotation_deg", "slip_translation", "slip_rotation_deg", "support_fraction", "record_rate",
                    "knock_translation", "knock_rotation_deg", "patch_tolerance")
    for name in sim_positive:
        if not getattr(cfg.sim, name) > 0:
            raise InputError(source, f"'sim.{name}' must be > 0, got {getattr(cfg.sim, name)}")
    if not cfg.sim.ramp_max > 1.0:
        raise InputError(source, f"'sim.ramp_max' must be > 1 (weights), got {cfg.sim.ramp_max}")
    if cfg.sim.workers < 0:
        raise InputError(source, f"'sim.workers' must be >= 0, got {cfg.sim.workers}")
    if not cfg.coacd.threshold > 0:
        raise InputError(source, f"'coacd.threshold' must be > 0, got {cfg.coacd.threshold}")
    non_negative = {
        "sdf.padding": cfg.sdf.padding,
        "nms.translation": cfg.nms.translation,
        "nms.rotation_deg": cfg.nms.rotation_deg,
        "pairing.d_c2c_min": cfg.pairing.d_c2c_min,
        "pairing.d_c2c_fallback": cfg.pairing.d_c2c_fallback,
        "pairing.d_w2w_min": cfg.pairing.d_w2w_min,
        "pairing.alpha": cfg.pairing.alpha,
        "pairing.d_approach": cfg.pairing.d_approach,
        "sim.backoff": cfg.sim.backoff,
        "sim.settle_time": cfg.sim.settle_time,
        "sim.lift_height": cfg.sim.lift_height,
        "sim.shake_translation": cfg.sim.shake_translation,
        "sim.shake_rotation_deg": cfg.sim.shake_rotation_deg,
        "sim.opening_margin": cfg.sim.opening_margin,
        "sim.squeeze_settle": cfg.sim.squeeze_settle,
        "contacts.pad_tolerance": cfg.contacts.pad_tolerance,
        "contacts.max_lag": cfg.contacts.max_lag,
    }
    for name, value in non_negative.items():
        if not value >= 0:
            raise InputError(source, f"'{name}' must be >= 0, got {value}")
    if not 0 < cfg.force_closure.rank_tol < 1:
        raise InputError(source, f"'force_closure.rank_tol' must be in (0, 1), got {cfg.force_closure.rank_tol}")
    if not all(v > 0 for v in cfg.sim.contact_solref):
        raise InputError(source, f"'sim.contact_solref' must be two positive numbers, got {list(cfg.sim.contact_solref)}")
    if cfg.force_closure.threads < 0:
        raise InputError(source, f"'force_closure.threads' must be >= 0, got {cfg.force_closure.threads}")
    if not 0 <= cfg.sampler.axis_jitter_deg < 45:
        raise InputError(source, f"'sampler.axis_jitter_deg' must be in [0, 45), got {cfg.sampler.axis_jitter_deg}")
    if not cfg.sampler.width_margin >= 0:
        raise InputError(source, f"'sampler.width_margin' must be >= 0, got {cfg.sampler.width_margin}")
    if sum(v * v for v in cfg.object.gravity) == 0:
        raise InputError(source, "'object.gravity' must be a non-zero vector")
