"""Typed configuration, loaded from YAML.

The dataclass fields below are the one source of truth: each carries its default, its doc, its unit
and its bounds (`setting`). Loading derives the type coercion from the fields' types and the checks
from their bounds (a few rules that relate two keys are `broken_rules`); configs/default.yaml and
docs/configuration.md are generated from them (`python -m simgrasp.config --yaml`, `--markdown`), and
tests hold the shipped files equal to the generated text.

Unknown keys, wrong types and values out of bounds are input errors naming the file and the key, so
a typo never silently falls back to a default.
"""

from __future__ import annotations

import dataclasses
import textwrap
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from simgrasp.errors import InputError

# Physical limits of the object's settings; beyond them a value is a typo, and k * m * g may overflow.
MAX_FRICTION = 2.0  # Coulomb mu at the jaws is in (0, 2]: rubber on rubber is about 1, 2 is already extreme
MAX_MASS = 1e4  # kg, a given mass (--mass, a run config's objects[].mass) is in (0, 1e4]
MAX_DENSITY = 1e5  # kg/m^3, a density (object.density, --density) is in (0, 1e5]: osmium is 2.26e4


def setting(default: Any = dataclasses.MISSING, *, doc: str, unit: str = "", ge: float | None = None,
            gt: float | None = None, le: float | None = None, lt: float | None = None,
            special: dict[Any, str] | None = None) -> Any:
    """A config field with its documentation: `doc` (what it means), `unit`, and the bounds a given
    value must keep (ge >=, gt >, le <=, lt <; each element of a tuple), `special` the values outside
    them that mean something ({-1: "no limit"}). Loading checks them; default_yaml() and
    configuration_markdown() print them."""
    metadata = {"doc": " ".join(doc.split()), "unit": unit, "ge": ge, "gt": gt, "le": le, "lt": lt,
                "special": special or {}}
    return dataclasses.field(default=default, metadata=metadata)


def section(cls: type) -> Any:
    """A section of the config: the nested dataclass `cls` (its docstring documents the section)."""
    return dataclasses.field(default_factory=cls)


@dataclass(frozen=True)
class ObjectConfig:
    """The object: its mass, its friction, its mesh checks and what it rests on."""

    density: float = setting(500.0, unit="kg/m^3", gt=0, le=MAX_DENSITY,
                             doc="mass = density x volume when no mass is given (--mass, a run config's mass)")
    friction: float = setting(0.35, gt=0, le=MAX_FRICTION,
                              doc="Coulomb friction coefficient mu at the jaw contacts (0.3-0.4 typical for "
                                  "rubber pads); a shipped object's own unless the config sets it")
    repair: bool = setting(False, doc="merge vertices, fill holes and fix the winding before refusing a "
                                      "non-watertight mesh")
    gravity: tuple[float, float, float] = setting(
        (0.0, 0.0, -1.0), doc="a lone object: the direction of gravity in the object frame (a scene's objects take "
                              "the table's -z); must not be zero")
    table: bool = setting(False, doc="a lone object rests on a table plane under it along gravity: the collision "
                                     "checks test every gripper against it and the simulator carries the object on "
                                     "it (1 g while the grippers close, otherwise 0 g until the load); a scene's "
                                     "table (GraspNet-1B frames, composed scenes) is always checked")


@dataclass(frozen=True)
class SDFConfig:
    """The signed distance field of the object's mesh (simgrasp.objects.sdf)."""

    spacing: float = setting(0.002, unit="m", gt=0, doc="grid node spacing (the resolution)")
    padding: float = setting(0.02, unit="m", ge=0, doc="grid margin around the mesh bounds")
    cache_dir: str = setting("~/.cache/simgrasp/sdf",
                             doc="on-disk cache of SDF grids (keyed by mesh content and resolution) and of the "
                                 "checked meshes that sample and pairs load (keyed by the file's bytes); \"\" "
                                 "disables it")


@dataclass(frozen=True)
class NMSConfig:
    """Non-maximum suppression of the grasps: a grasp close to a better one in both is dropped."""

    translation: float = setting(0.03, unit="m", ge=0, doc="grasps closer than this ...")
    rotation_deg: float = setting(30.0, unit="degrees", ge=0, doc="... and within this rotation angle of a better "
                                                                  "grasp are suppressed")


@dataclass(frozen=True)
class PairingConfig:
    """Forming the pairs of two grasps and pruning them by distance (simgrasp.grasps.pairing)."""

    d_c2c_min: float = setting(0.06, unit="m", ge=0, doc="keep pairs with d_c2c > d_c2c_min")
    d_c2c_fallback: float = setting(0.045, unit="m", ge=0, doc="used instead when no pair passes d_c2c_min")
    d_w2w_min: float = setting(0.10, unit="m", ge=0, doc="keep pairs whose wrist points are farther apart than this")
    alpha: float = setting(0.05, unit="m", ge=0, doc="weight of the closing-axis term: d_c2c = |t1 - t2| + alpha "
                                                     "(2/pi) acos(|y1 . y2|)")
    d_approach: float = setting(0.10, unit="m", ge=0, doc="wrist point = t - d_approach x approach")
    chunk_rows: int = setting(256, gt=0, doc="grasps per row block when forming pairs; bounds memory at "
                                             "chunk_rows x N")
    distance_pruning: bool = setting(True, doc="false: skip the d_c2c / d_w2w thresholds, every pair goes on to "
                                               "the collision checks")


@dataclass(frozen=True)
class ContactConfig:
    """Where each jaw touches the object (simgrasp.forceclosure.contacts); docs/pipeline.md."""

    tolerance: float = setting(1e-4, unit="m", gt=0, doc="bisection refines each zero crossing to this")
    step_fraction: float = setting(0.5, gt=0, doc="march step along each line, as a fraction of sdf.spacing")
    jaw: Literal["pad", "line"] = setting(
        "pad", doc="pad: the finger's flat jaw face (length x height) closes on the object and touches where both "
                   "jaws press a common patch; line: the jaw line only (a point finger)")
    pad_spacing: float = setting(0.002, unit="m", gt=0, doc="spacing of the parallel lines that cover the jaw face")
    pad_tolerance: float = setting(0.0005, unit="m", ge=0, doc="crossings this close to the first touch of both "
                                                               "jaws form the contact patch")
    max_lag: float = setting(0.003, unit="m", ge=0,
                             doc="a grasp whose jaws meet the common patch this far after one of them first "
                                 "touches elsewhere would push or turn the object while closing: unbalanced, no "
                                 "contacts")
    max_offset: float = setting(0.015, unit="m", gt=0,
                                doc="a jaw that first touches the object farther than this from the patch both jaws "
                                    "press (in the jaw's plane) presses there, on another feature: elsewhere, no "
                                    "contacts; the simulator's sim.patch_tolerance, beyond which a pad is displaced")
    normals: Literal["pad", "seat", "mesh", "rigid", "sdf"] = setting(
        "rigid", doc="rigid: the normal of the body that is smooth where the two touch: the jaw face's where the "
                     "object meets it inside its rim (a tangent point, or an edge, corner or rib of the object), "
                     "the mesh normal where the face's rim meets a surface that rises past it (a tapered face "
                     "pushes back along it); mesh: the closest triangle facing the jaw, smoothed over its "
                     "neighbours, everywhere; pad: the jaw face's normal (a flat jaw presses along it once the "
                     "object seats); seat: that where the object can seat on the jaw, else the mesh normal; sdf: "
                     "-grad(phi) (bent on thin walls); pad and seat need jaw: pad (with jaw: line, a point "
                     "finger, rigid is mesh)")
    feature_angle_deg: float = setting(30.0, unit="degrees", gt=0,
                                       doc="mesh, seat and rigid normals: neighbouring faces that turn less than this are "
                                           "smoothed together")
    seat_angle_deg: float = setting(5.0, unit="degrees", gt=0,
                                    doc="seat and rigid normals: a surface turned less than this against the jaw seats "
                                        "flat on it (seat: within seat_depth of the first touch; rigid: past the "
                                        "face's rim); else the contact keeps its own normal (a tilted flat face on "
                                        "the jaw's edge)")
    seat_depth: float = setting(0.01, unit="m", gt=0, doc="seat normals: the depth below the first touch that "
                                                          "seat_angle_deg looks at")
    seat_turn_deg: float = setting(10.0, unit="degrees", ge=0, lt=45,
                                   doc="pad model: squeezed between the two jaws, the object turns up to this to lie "
                                       "flush with them, and the patch is taken there (0: where the jaws first "
                                       "touch); the same turn as sim.push_rotation_deg, beyond which a trial counts "
                                       "as pushed")


@dataclass(frozen=True)
class ForceClosureConfig:
    """The analytic check: does the pair's four contacts hold k times the object's weight (docs/force-closure.md)."""

    k: float = setting(10.0, unit="weights", gt=0, doc="the load is k x the object's weight, along gravity")
    g: float = setting(9.81, unit="m/s^2", gt=0, doc="gravity's magnitude")
    fmax: float | None = setting(None, unit="N", gt=0,
                                 doc="the force limit F; null: the gripper's squeeze force (actuator.squeeze_force, "
                                     "60 N for compact_pj)")
    force_limit: Literal["normal", "norm", "gripper"] = setting(
        "gripper", doc="gripper: each gripper's two jaws' normal forces together at most 2F, friction on top "
                       "(|f_t| <= mu f_n): coupled fingers squeezed with F, as the simulated gripper's; normal: each "
                       "jaw's normal force at most F; norm: each contact force's norm at most F")
    eps: float = setting(1e-5, gt=0, doc="a pair passes when min |G f + w_ext| < eps")
    rank_tol: float = setting(1e-6, gt=0, lt=1, doc="rank(G) = 6 needs every singular value > rank_tol x the "
                                                    "largest")
    solver: Literal["reference", "fast"] = setting(
        "fast", doc="fast: the batched certified first-order solver (numba); reference: cvxpy + Clarabel")
    quality: bool = setting(True, doc="also compute k*, the largest multiple of the weight the pair holds")
    max_iter: int = setting(3000, gt=0, doc="fast: iterations per pair before an undecided pair goes to the "
                                            "reference solver")
    quality_rtol: float = setting(1e-3, gt=0, doc="fast: k* is bracketed to this relative width (the midpoint is "
                                                  "stored)")
    threads: int = setting(0, ge=0, doc="fast: compiled threads; 0 uses every core")


@dataclass(frozen=True)
class GripperConfig:
    """The parallel-jaw gripper (simgrasp.gripper): its model and how far it opens."""

    max_width: float = setting(0.10, unit="m", gt=0, doc="the maximum jaw opening; wider grasps are rejected as bad "
                                                         "input; at most the model's max_opening")
    opening_margin: float = setting(0.01, unit="m", ge=0,
                                    doc="each gripper is placed open at width + opening_margin (capped at its "
                                        "max_opening): where the collision checks put it and where the simulated "
                                        "gripper starts")
    model: str = setting("compact_pj", doc="gripper definition: a name in models/grippers/ or a path to a "
                                           "gripper.yaml")


@dataclass(frozen=True)
class CollisionConfig:
    """Exact checks after distance pruning (simgrasp.collision.rules); docs/gripper.md."""

    enabled: bool = setting(True, doc="false: skip them all, every distance-pruned pair goes on to the contacts")
    penetration_tolerance: float = setting(
        0.0005, unit="m", gt=0, doc="a part may sink this deep into the object, the table or a neighbour (the "
                                    "simulator's hulls lie within ~1 mm of the mesh: a deeper graze is a collision "
                                    "there)")
    clearance: float = setting(0.0, unit="m", ge=0, doc="two grippers of a pair must stay this far apart (0: they "
                                                        "may touch)")
    approach_distance: float = setting(0.10, unit="m", ge=0, doc="the gripper's straight path back along -x over this "
                                                                 "distance must be free too")
    approach_clearance: float = setting(
        0.001, unit="m", ge=0, doc="... and, but for its last approach_arrival, clear the object and the neighbours "
                                   "by this much: a graze at approach speed knocks a free object away (the "
                                   "simulator's hulls lie within ~1 mm of the mesh); 0: only penetration_tolerance")
    approach_arrival: float = setting(0.003, unit="m", ge=0, doc="the last stretch of the approach, slow in arriving, "
                                                                 "held to penetration_tolerance alone")


@dataclass(frozen=True)
class SamplerConfig:
    """The built-in antipodal grasp sampler (simgrasp.sampler) for meshes without labels; its grasps pass the
    collision rules with the configured gripper."""

    grasps: int = setting(500, gt=0, doc="grasps per object after NMS: the best by score (1.1 - mu_min, GraspNet's "
                                         "score)")
    surface_samples: int = setting(1000, gt=0, doc="area-weighted surface points per sampling round")
    max_rounds: int = setting(10, gt=0, doc="rounds of sampling before settling for fewer than `grasps`")
    approach_angles: int = setting(12, gt=0, doc="approach directions swept about each closing axis (evenly spaced, "
                                                 "random phase)")
    axis_jitter_deg: float = setting(10.0, unit="degrees", ge=0, lt=45,
                                     doc="closing directions are drawn in this cone about the inward normal (0: "
                                         "along it)")
    width_margin: float = setting(0.01, unit="m", ge=0, doc="jaw opening = contact distance + width_margin (jaws "
                                                            "start margin/2 off the surface)")
    depth: float = setting(0.02, unit="m", gt=0, doc="fingertips reach this far beyond the grasp centre along the "
                                                     "approach")
    contact_match: float = setting(0.001, unit="m", gt=0, doc="the SDF jaw contacts must lie within this of the "
                                                              "ray-cast contacts")


@dataclass(frozen=True)
class CoACDConfig:
    """Convex decomposition of the object for the simulator (simgrasp.sim.decomposition). Below CoACD's
    bounds here it hangs (resolution, mcts_iterations), aborts the process (preprocess_resolution) or
    cannot form a hull (max_ch_vertex); CoACD documents resolution 1e3-1e4, preprocess_resolution
    20-100, mcts_iterations 60-2000."""

    threshold: float = setting(0.03, gt=0, doc="CoACD concavity threshold; lower gives more, tighter hulls (mug: "
                                               "within 0.9 mm)")
    max_convex_hull: int = setting(64, ge=1, special={-1: "no limit"}, doc="at most this many hulls")
    preprocess_mode: Literal["auto", "on", "off"] = setting("auto", doc="CoACD's manifold preprocessing")
    preprocess_resolution: int = setting(30, ge=20, doc="voxel resolution of that preprocessing")
    resolution: int = setting(1000, ge=100, doc="surface samples per hull for the concavity metric")
    mcts_iterations: int = setting(60, ge=10, doc="Monte-Carlo tree-search iterations per cut")
    max_ch_vertex: int = setting(128, ge=4, doc="vertices per hull at most")
    seed: int = setting(0, doc="CoACD's own random seed")
    cache_dir: str = setting("~/.cache/simgrasp/coacd", doc="on-disk cache keyed by mesh content and these "
                                                            "parameters; \"\" disables it")


@dataclass(frozen=True)
class SimConfig:
    """The dynamic double check in MuJoCo (simgrasp.sim.scene, simgrasp.sim.trial); docs/simulation.md."""

    timestep: float = setting(0.002, unit="s", gt=0, doc="the simulator's time step")
    integrator: Literal["implicitfast", "Euler", "RK4", "implicit"] = setting("implicitfast",
                                                                               doc="MuJoCo's integrator")
    iterations: int = setting(50, gt=0, doc="constraint solver iterations")
    impratio: float = setting(10.0, gt=0, doc="frictional-to-normal impedance ratio of the elliptic cones (slip "
                                              "less with > 1)")
    contact_solref: tuple[float, float] = setting((0.005, 1.0), gt=0,
                                                  doc="contact time constant (s) and damping ratio, object and pads")
    backoff: float = setting(0.05, unit="m", ge=0, doc="each gripper starts open (gripper.opening_margin) and backed "
                                                       "off this far along -approach")
    approach_time: float = setting(0.15, unit="s", gt=0, doc="the approach from the backed-off start to the grasp")
    close_speed: float = setting(0.05, unit="m/s", gt=0, doc="each jaw's speed while closing, until both of a "
                                                             "gripper's pads touch (no impact)")
    squeeze_time: float = setting(0.1, unit="s", gt=0, doc="then the squeeze force rises smoothly to F (the "
                                                           "actuator's limit) in this time")
    squeeze_settle: float = setting(0.05, unit="s", ge=0, doc="closing ends once all four pads press at F and the "
                                                              "fingers are still this long")
    close_time: float = setting(0.6, unit="s", gt=0, doc="at most, for the whole closing")
    settle_time: float = setting(0.1, unit="s", ge=0, doc="after gravity becomes 1 g, before the lift (and from the "
                                                          "ramp back to k before the shake)")
    gravity_scale: float = setting(10.0, unit="g", gt=0, doc="the label's load where the trial is given none (sim "
                                                             "takes force_closure.k)")
    lift_height: float = setting(0.10, unit="m", ge=0, doc="how far the grippers lift the object")
    lift_time: float = setting(0.3, unit="s", gt=0, doc="the lift's duration")
    shake_translation: float = setting(0.02, unit="m", ge=0, doc="one minimum-jerk period (0, +A, -A, 0) along each "
                                                                 "of x, y, z in turn ...")
    shake_rotation_deg: float = setting(15.0, unit="degrees", ge=0, doc="... and at the same time about it, through "
                                                                        "the grasp midpoint")
    shake_frequency: float = setting(3.25, unit="Hz", gt=0, doc="so the shake lasts 3 / shake_frequency s; peaks 2 g "
                                                                "and 256 rad/s^2 commanded")
    hold_time: float = setting(0.3, unit="s", gt=0, doc="the still hold at the end")
    ramp_time: float = setting(1.0, unit="s", gt=0, doc="after the lift the load rises geometrically from 1 to "
                                                        "ramp_max weights in this time")
    ramp_max: float = setting(60.0, unit="weights", gt=1, doc="where the ramp ends; k_sim, the load at which the "
                                                              "grasp let go, is ramp_max where it never did")
    dwell_time: float = setting(0.2, unit="s", ge=0, doc="on its way the ramp holds the label's load k this long: "
                                                         "a grasp that lets go meanwhile did not hold k (k_sim = k, "
                                                         "dropped); 0: no pause")
    patch_tolerance: float = setting(0.015, unit="m", gt=0,
                                     doc="\"displaced\": once squeezed, a pad presses this far from its analytic "
                                         "contact patch (in the jaw plane; three quarters of the pad height: on "
                                         "another feature; contacts.max_offset, where the analysis foresees it)")
    push_translation: float = setting(0.01, unit="m", gt=0, doc="\"pushed\": closing moved the object more than "
                                                                "this (or turned it past push_rotation_deg) and "
                                                                "left a pad this far from its analytic patch ...")
    push_rotation_deg: float = setting(10.0, unit="degrees", gt=0, doc="... or turned the load's direction in the "
                                                                       "object frame more than this")
    slip_translation: float = setting(0.005, unit="m", gt=0,
                                      doc="the grasp let go (ends the ramp: k_sim): a gripper's analytic contact "
                                          "point or the object's centre of mass moved this far in that gripper's "
                                          "frame ...")
    slip_grippers: Literal["both", "either"] = setting(
        "both", doc="... relative to both grippers (the pair gave way, the load k* measures) or to either one "
                    "(the first gripper to slip, while the other may still hold the object) ...")
    slip_rotation_deg: float = setting(15.0, unit="degrees", gt=0,
                                       doc="... or the object turned this far relative to a gripper (or a gripper "
                                           "lost all pad contact); \"dropped\": it let go before it had held the "
                                           "label's load k for dwell_time (k_sim <= k)")
    support_fraction: float = setting(0.1, gt=0, doc="\"supported\": palm, wrist or fingertips carried more than "
                                                     "this share of the load (up to k)")
    scene_context: Literal["target", "neighbours"] = setting(
        "target", doc="a composed scene's object: target (its pairs run with the target alone) or neighbours (in "
                      "its scene: the table and the other objects at their settled poses, 1 g from the start); "
                      "files without a stored /scene (lone objects, GraspNet-1B frames) always run the target "
                      "alone; neighbours needs collision.enabled: true (the grasps pruned against the scene)")
    knock_translation: float = setting(0.01, unit="m", gt=0, doc="\"knocked\": a neighbour that a gripper touched "
                                                                 "moved this far from its settled pose ...")
    knock_rotation_deg: float = setting(15.0, unit="degrees", gt=0, doc="... or turned this far (neighbours only)")
    record_rate: float = setting(50.0, unit="Hz", gt=0, doc="trajectory samples kept per trial with --record")
    negatives: Literal["equal", "none"] = setting("equal", doc="default selection: every passing pair plus as many "
                                                               "failing ones (equal) or none")
    workers: int = setting(0, ge=0, doc="trial processes; 0 uses every core")


@dataclass(frozen=True)
class Config:
    """The top level: the run seed and one section per stage."""

    seed: int = setting(0, ge=0, doc="seeds every random choice (demo grasps, sim negatives); same seed, same "
                                     "results")
    object: ObjectConfig = section(ObjectConfig)
    sdf: SDFConfig = section(SDFConfig)
    nms: NMSConfig = section(NMSConfig)
    pairing: PairingConfig = section(PairingConfig)
    contacts: ContactConfig = section(ContactConfig)
    force_closure: ForceClosureConfig = section(ForceClosureConfig)
    gripper: GripperConfig = section(GripperConfig)
    collision: CollisionConfig = section(CollisionConfig)
    sampler: SamplerConfig = section(SamplerConfig)
    coacd: CoACDConfig = section(CoACDConfig)
    sim: SimConfig = section(SimConfig)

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


# ----------------------------------------------------------------------------------------------
# reading: each value coerced by its field's type, then held to the field's bounds


def _number(value: Any, where: str, source: str) -> float:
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


def _coerce(value: Any, hint: Any, where: str, source: str) -> Any:
    """`value` as the type `hint` says (a dataclass from a mapping, a tuple from a list, an int, ...),
    or an InputError naming `where`."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise InputError(source, f"'{where}' must be a mapping")
        return _build(hint, value, where, source)
    if origin is Literal:
        if value not in args:
            raise InputError(source, f"'{where}' must be one of {list(args)}, got {value!r}")
        return value
    if isinstance(hint, types.UnionType):  # X | None: None, or an X
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _coerce(value, inner, where, source)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:  # tuple[X, ...]: any length
            if not isinstance(value, (list, tuple)):
                raise InputError(source, f"'{where}' must be a list")
            return tuple(_coerce(v, args[0], where, source) for v in value)
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            raise InputError(source, f"'{where}' must be a list of {len(args)} numbers")
        return tuple(_coerce(v, a, where, source) for v, a in zip(value, args))
    if hint is float:
        return _number(value, where, source)
    plain = {bool: "true or false", int: "an integer", str: "a string"}
    if hint in plain:
        if not isinstance(value, hint) or (hint is int and isinstance(value, bool)):
            raise InputError(source, f"'{where}' must be {plain[hint]}, got {value!r}")
        return value
    return value


def bounds_text(meta: Mapping[str, Any], integer: bool = False) -> str:
    """A field's bounds as a message says them: '> 0', 'in (0, 2]', 'a non-negative integer', '>= 1, or
    -1 for no limit'; '' when it has none."""
    lo = ("(", meta["gt"]) if meta.get("gt") is not None else ("[", meta["ge"]) if meta.get("ge") is not None else None
    hi = (")", meta["lt"]) if meta.get("lt") is not None else ("]", meta["le"]) if meta.get("le") is not None else None
    if lo and hi:
        text = f"in {lo[0]}{lo[1]:g}, {hi[1]:g}{hi[0]}"
    elif lo:
        text = "a non-negative integer" if integer and lo == ("[", 0) else f"{'>' if lo[0] == '(' else '>='} {lo[1]:g}"
    elif hi:
        text = f"{'<' if hi[0] == ')' else '<='} {hi[1]:g}"
    else:
        return ""
    if meta.get("unit") and not text.startswith("a "):
        text += f" {meta['unit']}"
    return text + "".join(f", or {v} for {meaning}" for v, meaning in meta.get("special", {}).items())


def _within(value: float, meta: Mapping[str, Any]) -> bool:
    if value in meta.get("special", {}):
        return True
    return ((meta.get("gt") is None or value > meta["gt"]) and (meta.get("ge") is None or value >= meta["ge"])
            and (meta.get("lt") is None or value < meta["lt"]) and (meta.get("le") is None or value <= meta["le"]))


def _check_bounds(obj: Any, prefix: str, source: str) -> None:
    """Every field of the dataclass `obj` within the bounds its metadata gives (each element of a tuple)."""
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        values = value if isinstance(value, tuple) else (value,)
        if not f.metadata or not bounds_text(f.metadata) or value is None:
            continue
        if not all(_within(v, f.metadata) for v in values):
            where = f"{prefix}.{f.name}" if prefix else f.name
            shown = list(value) if isinstance(value, tuple) else value
            each = " (each)" if isinstance(value, tuple) else ""
            raise InputError(source, f"'{where}' must be {bounds_text(f.metadata, hints[f.name] is int)}{each}, "
                                     f"got {shown}")


def _build(cls: type, data: dict[str, Any], prefix: str, source: str) -> Any:
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        where = f"{prefix}.{unknown[0]}" if prefix else unknown[0]
        moved = f" (now '{MOVED[where]}')" if where in MOVED else ""
        raise InputError(source, f"unknown config key '{where}'{moved}")
    kwargs = {}
    for key, value in data.items():
        kwargs[key] = _coerce(value, hints[key], f"{prefix}.{key}" if prefix else key, source)
    obj = cls(**kwargs)
    _check_bounds(obj, prefix, source)
    return obj


def typed_from_mapping(cls: type, data: dict[str, Any], source: str, prefix: str = "") -> Any:
    """A frozen dataclass from a YAML mapping: unknown keys, wrong types and values outside a field's
    bounds (`setting`) are InputErrors naming the key."""
    if not isinstance(data, dict):
        raise InputError(source, f"'{prefix or 'top level'}' must be a mapping")
    return _build(cls, data, prefix, source)


def broken_rules(cfg: Config) -> list[str]:
    """What a field's bounds cannot say: one option that needs another, values that must not vanish."""
    broken = []
    if not any(cfg.object.gravity):
        broken.append("'object.gravity' must be a non-zero vector")
    if not cfg.gripper.model:
        broken.append("'gripper.model' must name a gripper")
    if cfg.contacts.normals in ("pad", "seat") and cfg.contacts.jaw != "pad":
        broken.append(f"'contacts.normals: {cfg.contacts.normals}' needs 'contacts.jaw: pad' (a jaw line has no "
                      "face); use 'mesh' or 'sdf'")
    if cfg.sim.scene_context == "neighbours" and not cfg.collision.enabled:
        broken.append("'sim.scene_context: neighbours' needs 'collision.enabled: true': the trial's table and "
                      "neighbours are there, so the grasps must be pruned against them")
    return broken


# Keys that were two for one quantity, as files written before the merge store them: a stored config
# (`config_from_dict(..., stored=True)`) is read with both spellings folded into the one key, which
# they must agree on; a config file naming one is refused, naming the key that replaced it.
MOVED = {"collision.opening_margin": "gripper.opening_margin", "sim.opening_margin": "gripper.opening_margin",
         "collision.table": "object.table", "sim.table": "object.table"}


def _fold_moved(data: dict[str, Any], source: str) -> dict[str, Any]:
    """A stored config's mapping with the keys of MOVED under their new name (InputError where two disagree)."""
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    found: dict[str, tuple[str, Any]] = {}
    for old, new in MOVED.items():
        section, _, name = old.partition(".")
        if not isinstance(out.get(section), dict) or name not in out[section]:
            continue
        value = out[section].pop(name)
        if new in found and found[new][1] != value:
            raise InputError(source, f"'{found[new][0]}' ({found[new][1]!r}) and '{old}' ({value!r}) differ; "
                                     f"they are one key now, '{new}'")
        found.setdefault(new, (old, value))
    for new, (_, value) in found.items():
        section, _, name = new.partition(".")
        target = out.setdefault(section, {})
        if isinstance(target, dict):
            target.setdefault(name, value)
    return out


def config_from_dict(data: dict[str, Any], source: str = "<config>", stored: bool = False) -> Config:
    """The Config a mapping gives (missing keys take their defaults), checked; `stored`: the mapping is
    a dataset file's stored config, which may spell a merged key the old way (MOVED)."""
    cfg = _build(Config, _fold_moved(data, source) if stored else data, "", source)
    broken = broken_rules(cfg)
    if broken:
        raise InputError(source, broken[0])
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


# ----------------------------------------------------------------------------------------------
# writing: configs/default.yaml and docs/configuration.md from the fields


@dataclass(frozen=True)
class KeyDoc:
    """One config key as the generated files show it."""

    key: str  # dotted: 'sim.ramp_max'
    default: Any  # plain (a list for a tuple)
    hint: Any  # the field's type
    meta: Mapping[str, Any]  # the field's metadata (`setting`)

    @property
    def name(self) -> str:
        return self.key.rpartition(".")[2]

    @property
    def choices(self) -> tuple[Any, ...]:
        return typing.get_args(self.hint) if typing.get_origin(self.hint) is Literal else ()


def _section_doc(cls: type) -> str:
    return " ".join((cls.__doc__ or "").split())


def sections() -> list[tuple[str, type, list[KeyDoc]]]:
    """('', Config, top-level keys), then (name, class, keys) for each section, in the fields' order."""
    def keys(cls: type, prefix: str) -> list[KeyDoc]:
        hints = typing.get_type_hints(cls)
        return [KeyDoc(prefix + f.name, _to_plain(f.default), hints[f.name], f.metadata)
                for f in dataclasses.fields(cls) if not dataclasses.is_dataclass(hints[f.name])]

    hints = typing.get_type_hints(Config)
    nested = [(f.name, hints[f.name]) for f in dataclasses.fields(Config) if dataclasses.is_dataclass(hints[f.name])]
    return [("", Config, keys(Config, ""))] + [(name, cls, keys(cls, f"{name}.")) for name, cls in nested]


def _yaml_value(value: Any) -> str:
    return yaml.safe_dump(value, default_flow_style=True, width=10**6).removesuffix("\n...\n").strip()


COMMENT_COLUMN = 29
WIDTH = 118


def _commented(text: str, comment: str) -> list[str]:
    """`text` with `comment` beside it from COMMENT_COLUMN, wrapped within WIDTH."""
    column = max(COMMENT_COLUMN, len(text) + 2)
    lines = textwrap.wrap(comment, WIDTH - column - 2, break_on_hyphens=False) or [""]
    return [f"{text:<{column}}# {lines[0]}"] + [f"{'':<{column}}# {line}" for line in lines[1:]]


YAML_HEADER = """\
# simgrasp default configuration. Every key is optional; a missing key takes the value shown here.
# Units are SI (m, kg, N, s). Unknown keys are an error.
# Generated from the fields of simgrasp/config.py by `python -m simgrasp.config --yaml`: edit them, not this file.
"""


def default_yaml() -> str:
    """configs/default.yaml: every key with its default, its unit and its doc as a comment."""
    out = [YAML_HEADER]
    for name, cls, keys in sections():
        indent = "  " if name else ""
        if name:
            out += [""] + _commented(f"{name}:", _section_doc(cls))
        for k in keys:
            comment = f"{k.meta['unit']}, {k.meta['doc']}" if k.meta["unit"] else k.meta["doc"]
            out += _commented(f"{indent}{k.name}: {_yaml_value(k.default)}", comment)
    return "\n".join(out) + "\n"


def _meaning(k: KeyDoc) -> str:
    """The markdown table's meaning: the doc, then the unit, the bounds and the choices."""
    bounds = bounds_text({**k.meta, "unit": ""}, k.hint is int)
    extra = [f"each {bounds}" if bounds and typing.get_origin(k.hint) is tuple else bounds]
    if k.choices:
        extra.append("one of " + ", ".join(f"`{c}`" for c in k.choices))
    extra = [e for e in extra if e]
    if k.meta["unit"]:
        extra.insert(0, k.meta["unit"])
    return k.meta["doc"] + (f" ({'; '.join(extra)})" if extra else "")


MARKDOWN_HEADER = """\
# Configuration

Every key of a pipeline config with its default and what it means. A config file (`--config`, a
run config's `config:`) needs only the keys it changes; a missing key takes its default. An unknown
key, a value of the wrong type or one outside its bounds is an error naming the file and the key.
The resolved config is stored in each HDF5 file (root attribute `config`).

```
simgrasp pairs --mesh mug.obj --grasps mug_grasps.npy --mass 0.35 --out mug.h5 --config my.yaml
```

```yaml
# my.yaml: only what changes
object:
  friction: 0.5
force_closure:
  force_limit: normal
```

Units are SI: m, kg, N, s; angles in degrees where the key says `_deg`. The fields of
`simgrasp/config.py` are the one source of truth: this page and `configs/default.yaml` (every key
with its default, documented; the `--config` help of each verb names its path, also in an installed
wheel) are generated from them by `python -m simgrasp.config --markdown` and `--yaml`, and tests
hold both equal to the generated text.
"""

MARKDOWN_FOOTER = """\
Which keys a stored trial depends on (and so which a re-run must match) is on the
[Simulation](simulation.md#selection-and-re-runs) page.
"""


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def configuration_markdown() -> str:
    """docs/configuration.md: one table per section, | key | default | meaning |."""
    out = [MARKDOWN_HEADER]
    for name, cls, keys in sections():
        out += [f"## `{name}`" if name else "## Top level", "", _section_doc(cls), "",
                "| key | default | meaning |", "|---|---|---|"]
        out += [f"| `{k.key}` | `{_cell(_yaml_value(k.default))}` | {_cell(_meaning(k))} |" for k in keys]
        out.append("")
    return "\n".join(out + [MARKDOWN_FOOTER])


def main(argv: list[str] | None = None) -> int:
    import argparse
    import sys

    parser = argparse.ArgumentParser(prog="python -m simgrasp.config",
                                     description="Print the config's generated files.")
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--yaml", action="store_true", help="configs/default.yaml")
    what.add_argument("--markdown", action="store_true", help="docs/configuration.md")
    args = parser.parse_args(argv)
    sys.stdout.write(default_yaml() if args.yaml else configuration_markdown())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
