"""The dataset file's schema: every group, dataset and attribute a simgrasp HDF5 file can hold.

One entry (`Node`) per HDF5 path: its kind, dtype, symbolic shape ("(M, 4, 3)"), unit, frame, doc,
code table where it holds codes, and the attributes it carries (`Attr`). Every stage reads and writes
the file through these entries (`node.key` is the path h5py takes, `str(node)` the one messages
name), so no other module spells an HDF5 path; `python -m simgrasp.fileio.schema --markdown` writes the
docs' dataset page (docs/dataset.md) from them.

The trial outcome codes are `Outcome` (an IntEnum) and their table `OUTCOME_TABLE`, the text the
file stores in `outcome_codes`; `parse_code_table` reads a stored table back. The codes of
/grasp_jaw_status, /grasp_collision and /pairs/fc/status are the IntEnums of the stages that make
them (JawContact, Rule, FCStatus); their tables are spelled here (tests hold the two equal), so that
this module imports nothing of simgrasp and every stage may import it.

Paths under a numbered group are templates: /scene/object_{i}, /cameras/view_{j}.
"""

from __future__ import annotations

import json
import re
import sys
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Iterable, Iterator


class Outcome(IntEnum):
    """A trial's outcome, /pairs/sim/outcome. Codes 0-2 never change meaning; NOT_RUN: not simulated."""

    NOT_RUN = -1
    DROPPED = 0
    HELD = 1
    SIM_ERROR = 2
    SUPPORTED = 3
    PUSHED = 4
    KNOCKED = 5
    DISPLACED = 6

    @property
    def label(self) -> str:
        """The name the code table gives it: 'not run', 'sim error', 'held'."""
        return self.name.lower().replace("_", " ")


def code_text(codes: Iterable[tuple[int, str]]) -> str:
    """'0 ok, 1 missed, ...': (code, name) pairs as the text of a code table attribute."""
    return ", ".join(f"{int(code)} {name}" for code, name in codes)


OUTCOME_CODES = {int(o): o.label for o in sorted(Outcome)}  # the table of /pairs/sim/outcome, NOT_RUN first
OUTCOME_TABLE = code_text(OUTCOME_CODES.items())  # '-1 not run, 0 dropped, 1 held, 2 sim error, ...'
# codes -1 to 2, which never change meaning (what a file without a readable table is taken to hold)
STABLE_CODES = {int(c): OUTCOME_CODES[c] for c in (Outcome.NOT_RUN, Outcome.DROPPED, Outcome.HELD, Outcome.SIM_ERROR)}
# the code tables of the stages' IntEnums, as code_table() of simgrasp.store.dataset writes them
JAW_STATUS_CODES = "0 ok, 1 missed, 2 starts_inside, 3 no_normal, 4 unbalanced, 5 elsewhere"  # forceclosure.contacts.JawContact
COLLISION_CODES = "0 free, 1 object, 2 empty, 3 table, 4 scene, 5 approach, 6 gripper_gripper"  # collision.rules.Rule
FC_STATUS_CODES = ("0 optimal, 1 inaccurate, 2 solver_error, 3 unexpected, 4 cert_accept, "
                   "5 cert_reject")  # forceclosure.problem.FCStatus


def parse_code_table(value: Any) -> dict[int, str] | None:
    """The code table of a stored attribute (`codes`, `outcome_codes`), or None when it cannot be read.

    Accepts the form simgrasp writes ("-1 not run, 0 dropped, 1 held, 2 sim error"), items
    separated by commas, semicolons or new lines and written "CODE NAME", "CODE: NAME",
    "CODE=NAME" or "NAME=CODE"; a JSON object (code -> name or name -> code); or an array of such items.
    """
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    if hasattr(value, "reshape") and hasattr(value, "dtype"):  # a numpy array of items
        items = [v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v) for v in value.reshape(-1)]
        return _parse_items(items)
    if not isinstance(value, str):
        return None
    text = value.strip()
    if text.startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError:
            return None
        return _from_mapping(data) if isinstance(data, dict) else None
    return _parse_items(re.split(r"[,;\n]", text))


def _from_mapping(data: dict[Any, Any]) -> dict[int, str] | None:
    table: dict[int, str] = {}
    for k, v in data.items():
        try:
            table[int(k)] = str(v)
        except (TypeError, ValueError):
            try:
                table[int(v)] = str(k)
            except (TypeError, ValueError):
                return None
    return table or None


_CODE_FIRST = re.compile(r"^\s*(-?\d+)\s*[:=]?\s*(\S.*?)\s*$")
_NAME_FIRST = re.compile(r"^\s*(\S.*?)\s*[:=]\s*(-?\d+)\s*$")


def _parse_items(items: Iterable[str]) -> dict[int, str] | None:
    table: dict[int, str] = {}
    for item in items:
        if not item.strip():
            continue
        if m := _CODE_FIRST.match(item):
            table[int(m.group(1))] = m.group(2)
        elif m := _NAME_FIRST.match(item):
            table[int(m.group(2))] = m.group(1)
        else:
            return None
    return table or None


# ----------------------------------------------------------------------------------------------
# entries


@dataclass(frozen=True)
class Attr:
    """An attribute a group or dataset carries: its name (a template such as collision_grasps_{rule}),
    dtype, unit, doc; `value`: the text it always holds, where it is fixed; `when`: "" where every
    file has it, else when it is there."""

    name: str
    dtype: str
    doc: str
    unit: str | None = None
    value: str | None = None
    when: str = ""

    def matches(self, name: str) -> bool:
        return _template(self.name).fullmatch(name) is not None


@dataclass(frozen=True)
class Node:
    """A group or dataset of the file. A dataset stores `unit` as its attribute `units`, `frame` (if
    any) as `frame`, `codes` (if any) as `codes`, and `doc` as the attribute `doc_attr` (None: the doc
    is the page's only), in that order, then its other `attrs`."""

    path: str  # absolute, "/pairs/fc/passed"; numbered groups as templates, "/scene/object_{i}"
    kind: str  # "group" or "dataset"
    doc: str
    dtype: str = ""
    shape: str = ""  # symbolic, "(M, 4, 3)"; "()" one number
    unit: str | None = None
    frame: str | None = None
    codes: str | None = None
    attrs: tuple[Attr, ...] = ()
    doc_attr: str | None = "doc"
    when: str = ""  # "" where every file from `pairs` has it, else when it is there
    writer: str = "pairs"  # the command that writes it: pairs, sim, generate

    def __str__(self) -> str:
        return self.path

    @property
    def key(self) -> str:
        """The path as h5py takes it from the file: 'pairs/fc/passed'."""
        return self.path.lstrip("/")

    @property
    def name(self) -> str:
        """The last part of the path, as its parent group takes it: 'passed'."""
        return self.path.rpartition("/")[2]

    @property
    def parent(self) -> str:
        return self.path.rpartition("/")[0] or "/"

    def at(self, **fields: int) -> str:
        """The key with its template filled in: SCENE_OBJECT.at(i=2) -> 'scene/object_2'."""
        return self.key.format(**fields)

    def named(self, **fields: int) -> str:
        """The last part of the path with its template filled in: 'object_2'."""
        return self.name.format(**fields)

    def attr(self, name: str) -> Attr:
        """The attribute `name` (a declared name or one its template matches); KeyError if undeclared."""
        for a in self.attrs:
            if a.name == name or a.matches(name):
                return a
        raise KeyError(f"{self.path} declares no attribute {name!r}")

    def value(self, name: str) -> str:
        """The fixed text of the attribute `name`."""
        fixed = self.attr(name).value
        if fixed is None:
            raise KeyError(f"{self.path} attribute {name!r} has no fixed value")
        return fixed

    def described(self, **fields: object) -> dict[str, str]:
        """The attributes that describe a dataset, in the order they are written: units, frame,
        codes, the doc (its template filled in with `fields`)."""
        out: dict[str, str] = {}
        if self.unit is not None:
            out["units"] = self.unit
        if self.frame is not None:
            out["frame"] = self.frame
        if self.codes is not None:
            out["codes"] = self.codes
        if self.doc_attr is not None:
            out[self.doc_attr] = self.doc.format(**fields) if fields else self.doc
        return out

    def attribute_names(self) -> tuple[str, ...]:
        """Every attribute this entry declares (the describing ones included)."""
        return tuple(self.described()) + tuple(a.name for a in self.attrs)

    def pair_shape(self) -> tuple[int, ...]:
        """The shape per pair of an (M, ...) dataset: (M, 4, 3) -> (4, 3), (M,) -> ()."""
        dims = [d.strip() for d in self.shape.strip("()").split(",") if d.strip()]
        if not dims or dims[0] != "M":
            raise ValueError(f"{self.path} is not one row per pair: {self.shape}")
        return tuple(int(d) for d in dims[1:])

    def matches(self, path: str) -> bool:
        return _template(self.path).fullmatch("/" + path.lstrip("/")) is not None


def _template(text: str) -> re.Pattern[str]:
    """A path or attribute template as a pattern: {i}, {j} a number, any other {field} a word."""
    parts = re.split(r"(\{\w+\})", text)
    return re.compile("".join((r"\d+" if p in ("{i}", "{j}") else r"[a-z0-9_]+") if p.startswith("{")
                              else re.escape(p) for p in parts))


def group(path: str, doc: str, *attrs: Attr, when: str = "", writer: str = "pairs") -> Node:
    return Node(path, "group", doc, attrs=attrs, doc_attr=None, when=when, writer=writer)


def dataset(path: str, dtype: str, shape: str, unit: str, doc: str, frame: str | None = None,
            codes: str | None = None, attrs: tuple[Attr, ...] = (), doc_attr: str | None = "doc",
            when: str = "", writer: str = "pairs") -> Node:
    return Node(path, "dataset", doc, dtype, shape, unit, frame, codes, attrs, doc_attr, when, writer)


@dataclass(frozen=True)
class Body:
    """The datasets of a rigid body's group (/object, /scene/object_{i}): mesh and mass properties."""

    vertices: Node
    faces: Node
    mass: Node
    com: Node
    inertia: Node
    friction: Node

    def __iter__(self) -> Iterator[Node]:
        return iter((self.vertices, self.faces, self.mass, self.com, self.inertia, self.friction))


def body(at: str, vertices_doc: str, when: str = "", writer: str = "pairs") -> Body:
    """The body datasets under the group `at`, in its own object frame, in the order they are written."""
    def ds(name: str, *args: Any, **kw: Any) -> Node:
        return dataset(f"{at}/{name}", *args, when=when, writer=writer, **kw)

    return Body(
        ds("vertices", "float64", "(V, 3)", "m", vertices_doc, frame="object"),
        ds("faces", "int32", "(F, 3)", "1", "(F, 3) vertex indices, outward winding"),
        ds("mass", "float64", "()", "kg", "the mass", doc_attr=None),
        ds("com", "float64", "(3,)", "m", "(3,) centre of mass", frame="object"),
        ds("inertia", "float64", "(3, 3)", "kg m^2", "the inertia tensor about the centre of mass",
           frame="object axes about the centre of mass", doc_attr=None),
        ds("friction", "float64", "()", "1", "Coulomb coefficient mu"),
    )


_STR, _INT, _FLOAT = "str", "int64", "float64"

ROOT = group(
    "/", "The file: one object's grasps, pairs, labels and trials.",
    Attr("schema_version", _STR, "the version of this schema"),
    Attr("simgrasp_version", _STR, "the simgrasp that wrote the file"),
    Attr("config", _STR, "the resolved config the file was made with (YAML)"),
    Attr("source", _STR, "what the grasps came from (a .npy file, a GraspNet-1B frame, a generate shard)"),
    Attr("created", _STR, "a wall-clock time; no longer written, so that the same inputs give the same bytes",
         when="files of earlier simgrasp versions"),
)
OBJECT = group(
    "/object", "The object, in its own frame (the mesh frame, metres): the mesh the pipeline used, so the "
    "file is self-contained, and its mass properties.",
    Attr("name", _STR, "the object's name"),
    Attr("mesh_path", _STR, "the mesh file it was made from"),
    Attr("scale", _FLOAT, "the scale applied to the mesh file"),
    Attr("mesh_sha256", _STR, "SHA-256 of the float64 vertices then the int64 faces (/object/vertices, faces)"),
    Attr("frame", _STR, "the object frame", value="object: the mesh frame, metres"),
)
OBJECT_BODY = body("/object", "(V, 3) the mesh as the pipeline used it (scaled, repaired, merged), so the file is "
                              "self-contained")
OBJECT_GRAVITY = dataset("/object/gravity", "float64", "(3,)", "1", "(3,) unit direction of gravity", frame="object")
OBJECT_WORLD_T_OBJECT = dataset(
    "/object/world_T_object", "float64", "(4, 4)", "m", "(4, 4) maps object-frame points into the world (table, z "
    "up) frame", frame="world (table) <- object", when="GraspNet-1B input and composed scenes")

GRASP_COLUMNS = ("score", "width", "height", "depth", "r00", "r01", "r02", "r10", "r11", "r12", "r20", "r21",
                 "r22", "tx", "ty", "tz", "object_id")
GRASPS = dataset(
    "/grasps", "float64", "(N, 17)", "m (width, height, depth, t), 1 (score, R, object_id)",
    "(N, 17) GraspNet-1B rows after NMS; R's columns: approach x, closing y, z = x cross y", frame="object",
    attrs=(Attr("columns", "str (17,)", "the names of the 17 columns: " + ", ".join(GRASP_COLUMNS)),))
GRASP_JAW_STATUS = dataset("/grasp_jaw_status", "uint8", "(N, 2)", "code", "(N, 2) contact search per jaw",
                           codes=JAW_STATUS_CODES)
GRASP_COLLISION = dataset("/grasp_collision", "uint8", "(N,)", "code",
                          "(N,) the first collision rule each grasp failed", codes=COLLISION_CODES)

PAIRS = group("/pairs", "The pairs of grasps that reached force closure, passed or failed: M rows.")
PAIRS_INDEX = dataset("/pairs/index", "int32", "(M, 2)", "1", "(M, 2) rows of /grasps")
PAIRS_D_C2C = dataset("/pairs/d_c2c", "float64", "(M,)", "m",
                      "(M,) centre distance plus alpha times the closing-axis term")
PAIRS_D_W2W = dataset("/pairs/d_w2w", "float64", "(M,)", "m", "(M,) wrist distance")
PAIRS_CONTACTS = dataset("/pairs/contacts", "float64", "(M, 4, 3)", "m",
                         "(M, 4, 3) jaw contacts; 0, 1 of grasp index[:, 0], 2, 3 of index[:, 1]", frame="object")
PAIRS_NORMALS = dataset("/pairs/normals", "float64", "(M, 4, 3)", "1",
                        "(M, 4, 3) unit normals pointing into the object", frame="object")
PAIRS_PATCHES = dataset(
    "/pairs/patches", "float64", "(M, 4, V, 3)", "m", "(M, 4, V, 3) the points of each jaw's contact patch that "
    "force closure uses (its extremes along the pad's length and height); jaws as in contacts", frame="object",
    when="the pad contact model")

FORCE_LIMIT_MEANING = {
    "normal": "each contact: |f_t| <= mu f_n and 0 <= f_n <= fmax (N), fmax the gripper's squeeze force per jaw",
    "norm": "each contact: |f_t| <= mu f_n and |f| <= fmax (N)",
    "gripper": "each contact: |f_t| <= mu f_n and f_n >= 0; each gripper's two jaws: f_n1 + f_n2 <= 2 fmax (N), "
               "coupled fingers squeezing with fmax each",
}
FC = group(
    "/pairs/fc", "Force closure of each pair against k m g.",
    Attr("force_limit", _STR, "the force limit: " + ", ".join(FORCE_LIMIT_MEANING)),
    Attr("fmax", _FLOAT, "the gripper's squeeze force F", unit="N"),
    Attr("force_limit_meaning", _STR, "the force limit in words: " + "; ".join(
        f"{k}: {v}" for k, v in FORCE_LIMIT_MEANING.items())),
)
_RESIDUAL = "N, N m (wrench residual norm)"
FC_LOSS = dataset("/pairs/fc/loss", "float64", "(M,)", _RESIDUAL,
                  "(M,) ||G f + w_ext|| of the stored forces: the upper end of the certified bracket of "
                  "min ||G f + w_ext||, whose lower end is loss_lower")
FC_LOSS_LOWER = dataset("/pairs/fc/loss_lower", "float64", "(M,)", _RESIDUAL,
                        "(M,) a certified lower bound of min ||G f + w_ext|| (weak duality; equal to loss where the "
                        "solver returned the optimum)")
FC_PASSED = dataset("/pairs/fc/passed", "bool", "(M,)", "1", "(M,) force closure against k m g")
FC_FORCES = dataset("/pairs/fc/forces", "float64", "(M, 4, 3)", "N",
                    "(M, 4, 3) contact forces applied to the object (a patch's total force)", frame="object")
FC_STATUS = dataset("/pairs/fc/status", "uint8", "(M,)", "code", "(M,) the solver's outcome for the decision",
                    codes=FC_STATUS_CODES)
FC_RANK = dataset("/pairs/fc/rank", "int8", "(M,)", "1", "(M,) rank of the grasp map G")
FC_QUALITY = dataset("/pairs/fc/quality", "float64", "(M,)", "multiples of the object's weight",
                     "(M,) k*, the largest load along gravity the contacts hold (0 when rank(G) < 6)")
FC_QUALITY_STATUS = dataset("/pairs/fc/quality_status", "uint8", "(M,)", "code",
                            "(M,) the solver's outcome for k*", codes=FC_STATUS_CODES)
PAIRS_DATASETS = (PAIRS_INDEX, PAIRS_D_C2C, PAIRS_D_W2W, PAIRS_CONTACTS, PAIRS_NORMALS, PAIRS_PATCHES)
FC_DATASETS = (FC_LOSS, FC_LOSS_LOWER, FC_PASSED, FC_FORCES, FC_STATUS, FC_RANK, FC_QUALITY, FC_QUALITY_STATUS)

SIM = group(
    "/pairs/sim", "The dynamic double check: `simgrasp pairs` writes the outcome alone, -1 (not run) throughout; "
    "`simgrasp sim` replaces the group with the outcome and every figure, NaN where the pair was not simulated.",
    Attr("outcome_codes", _STR, "the code table of /pairs/sim/outcome (also on the dataset)", value=OUTCOME_TABLE),
    Attr("trial_config", _STR, "the trial config (YAML) the stored trials ran with, which a re-run must match to "
                               "merge", when="after `simgrasp sim`"),
    Attr("record_dir", _STR, "where `sim --record` wrote index.json (absolute)", when="after `simgrasp sim --record`"),
)
SIM_OUTCOME = dataset("/pairs/sim/outcome", "int8", "(M,)", "code", "(M,) `simgrasp sim` fills it", codes=OUTCOME_TABLE,
                      attrs=(Attr("outcome_codes", _STR, "the code table again (older readers look for it)",
                                  value=OUTCOME_TABLE),))
SIM_OUTCOME_ATTRS = ("outcome_codes", "codes", "units")  # as `simgrasp sim` rewrites the outcome (with no doc)


def figure(name: str, unit: str, doc: str, shape: str = "(M,)") -> Node:
    """A trial figure, /pairs/sim/<name>: float64, one row per pair, its doc stored as `meaning`."""
    return dataset(f"/pairs/sim/{name}", "float64", shape, unit, doc, doc_attr="meaning", writer="sim")


# the trial's figures, in the order `simgrasp sim` writes them (TrialResult has a field of each name)
FIGURES = (
    figure("slip_close_translation", "m", "the object's motion while the grippers close, the largest of its four "
                                          "analytic contact points' (world frame; the grippers stand still)"),
    figure("slip_close_rotation", "rad", "the object's rotation while the grippers close"),
    figure("slip_shake_translation", "m", "the largest slip in the shake and hold: a gripper's analytic contact point "
                                          "moving in its frame, from the start of the shake; NaN: not shaken"),
    figure("slip_shake_rotation", "rad", "the largest rotation of the object relative to a gripper in the shake and "
                                         "hold"),
    figure("final_slip_translation", "m", "at the end of the trial, the slip since closing (the largest contact-point "
                                          "motion in its gripper's frame)"),
    figure("final_slip_rotation", "rad", "at the end of the trial, the object's rotation relative to a gripper since "
                                         "closing"),
    figure("time_contact_lost", "s", "from the start of the load until a gripper stopped gripping (both pads); NaN if "
                                     "never"),
    figure("peak_penetration", "m", "the deepest object-gripper contact once the squeeze has settled (under load)"),
    figure("sim_time", "s", "time simulated"),
    figure("close_penetration", "m", "the deepest object-gripper contact while closing"),
    figure("squeeze_penetration", "m", "the deepest pad contact when the squeeze has settled, before the load"),
    figure("pad_contact_distance", "m", "(M, 4) each pad's force-weighted contact centroid to its analytic contact "
                                        "(/pairs/contacts order), object frame, in the jaw's plane, when the squeeze "
                                        "has settled; NaN: no contact", "(M, 4)"),
    figure("peak_acceleration", "m/s^2", "the object's largest centre-of-mass acceleration in the shake and hold, "
                                         "world frame, 10 ms means, gravity excluded"),
    figure("support_fraction", "1", "mean share of the load carried by palm, wrist, fingertip or finger-side contacts "
                                    "(their net force against gravity over the load), from the load phase up to the "
                                    "label's load k in the ramp"),
    figure("close_time", "s", "how long closing took: approach of the jaws, squeeze ramp, settling"),
    figure("approach_motion", "m", "the object's motion while the grippers approach, before closing (a collision), "
                                   "at its analytic contact points"),
    figure("pad_contact_centroid", "m", "(M, 4, 3) each pad's force-weighted contact centroid, object frame, when the "
                                        "squeeze has settled; NaN: no contact", "(M, 4, 3)"),
    figure("centre_shift", "m", "(M, 2) how far each gripper was moved along its closing axis to close centred on its "
                                "two analytic contacts (left, right)", "(M, 2)"),
    figure("pad_patch_distance", "m", "(M, 4) each pad's force-weighted contact centroid to its jaw's analytic contact "
                                      "patch (the hull of /pairs/patches), object frame, in the jaw's plane; 0 inside",
           "(M, 4)"),
    figure("knock_translation", "m", "in its scene: the largest distance of a neighbour that a gripper touched from "
                                     "its settled pose (its centre of mass), through the trial; 0: no neighbour "
                                     "touched; NaN: simulated without neighbours"),
    figure("knock_rotation", "rad", "in its scene: the largest rotation of a neighbour that a gripper touched from "
                                    "its settled pose; NaN: simulated without neighbours"),
    figure("neighbour_motion", "m", "in its scene: the largest distance of any neighbour from its settled pose, "
                                    "whatever moved it (the carried target too); NaN: simulated without neighbours"),
    figure("k_sim", "1", "the load, in weights, at which the grasp let go in the slow ramp (slipped past the slip "
                         "limit relative to both grippers (sim.slip_grippers), turned past the rotation limit or lost "
                         "a gripper's pads): the dynamic counterpart of k*; sim.ramp_max where it never let go, k "
                         "(force_closure.k) where it let go while the ramp held the label's load (sim.dwell_time), 0 "
                         "where it let go under its bare weight before the ramp, NaN where not run"),
    figure("shake_held", "1", "1 where the grasp, back at k weights after the ramp, came through the shake and hold "
                              "within the slip limits, 0 where it did not, NaN where not shaken (k_sim <= k; pushed or "
                              "displaced with no neighbours to knock; not run)"),
    figure("close_load_turn", "rad", "how far closing turned the load's direction (gravity) in the object frame; a "
                                     "turn about the load's own axis is none"),
)
FIGURE = {node.name: node for node in FIGURES}

_COUNT = "a count"
STATS = group(
    "/stats", "Counts at every stage, one integer attribute each.",
    *(Attr(name, _INT, doc) for name, doc in (
        ("grasps_in", "grasps given"), ("grasps_after_nms", "grasps after NMS (N)"),
        ("pairs_formed", "candidate pairs"), ("pruned_d_c2c", "pairs pruned by d_c2c"),
        ("pruned_d_w2w", "pairs pruned by d_w2w"), ("used_fallback_threshold", "1 where pairing used its fallback "
                                                                                "distance threshold"),
        ("pairs_after_distance", "pairs kept by distance"), ("collision_enabled", "1 where the collision stage ran"),
        ("collision_failed_grasps", "grasps that failed a collision rule"),
        ("collision_grasps_{rule}", "grasps that failed the rule (object, empty, table, scene, approach)"),
        ("pruned_collision_{rule}", "pairs pruned by the rule (those of grasps, and gripper_gripper)"),
        ("pairs_after_collision", "pairs kept by collision"),
        ("contact_failed_grasps", "grasps whose contact search failed on a jaw"),
        ("contact_{reason}_jaws", "jaws whose contact search failed so (missed, start_inside, no_normal, unbalanced, "
                                   "elsewhere)"),
        ("pruned_contact", "pairs pruned for a failed contact search"), ("fc_input", "pairs given force closure (M)"),
        ("fc_rank_deficient", "pairs with rank(G) < 6"), ("fc_solver_failed", "pairs the solver failed on"),
        ("fc_undecided_fallback", "pairs the fast path left to the reference solver"),
        ("fc_quality_fallback", "pairs whose k* the fast path left to the reference solver"),
        ("fc_passed", "pairs that passed"), ("sim_run", "pairs simulated"), ("sim_held", "trials held"),
        ("sim_dropped", "trials dropped"), ("sim_error", "trials that failed in the simulator"),
        ("sim_supported", "trials supported"), ("sim_pushed", "trials pushed"), ("sim_knocked", "trials knocked"))),
)
# the sim counts of /stats, in the order `simgrasp sim` writes them: (attribute, the outcome it counts; None: any)
SIM_COUNTS: tuple[tuple[str, Outcome | None], ...] = (
    ("sim_run", None), ("sim_held", Outcome.HELD), ("sim_dropped", Outcome.DROPPED), ("sim_error", Outcome.SIM_ERROR),
    ("sim_supported", Outcome.SUPPORTED), ("sim_pushed", Outcome.PUSHED), ("sim_knocked", Outcome.KNOCKED))

_SCENE_DOC = "the composed scene this object was taken from, at rest on the table (z up, top at z = 0)"
_SCENES = "composed-scene shards of `simgrasp generate`"
SCENE = group(
    "/scene", "The composed scene around the object, so that `simgrasp sim` can simulate its pairs among its "
    "neighbours from the file alone.",
    Attr("names", _STR, "every object of the scene, comma-separated, in scene order"),
    Attr("target", _INT, "this object's index in names"),
    Attr("seed", _INT, "the scene's seed"),
    Attr("doc", _STR, "what the group holds", value=_SCENE_DOC),
    when=_SCENES, writer="generate")
SCENE_TABLE_T_OBJECT = dataset("/scene/table_T_object", "float64", "(k, 4, 4)", "m",
                               "(k, 4, 4) every object's settled pose, in the order of the names attribute",
                               frame="table <- object", when=_SCENES, writer="generate")
SCENE_OBJECT = group("/scene/object_{i}", "Neighbour i (every object of the scene but the target), in its own "
                                          "object frame.", Attr("name", _STR, "the neighbour's name"),
                     when=_SCENES, writer="generate")
NEIGHBOUR_BODY = body("/scene/object_{i}", "(V, 3) the neighbour's mesh, its own object frame", when=_SCENES,
                      writer="generate")
CAMERAS = group("/cameras", "The object seen by the scene's cameras.",
                Attr("sensor", _STR, "the name of the cameras' intrinsics"),
                Attr("scene_objects", _STR, "every object of the scene, comma-separated"), when=_SCENES,
                writer="generate")
CAMERA_VIEW = group("/cameras/view_{j}", "Camera j.", when=_SCENES, writer="generate")


def _view(name: str, dtype: str, shape: str, unit: str, doc: str, **kw: Any) -> Node:
    return dataset(f"/cameras/view_{{j}}/{name}", dtype, shape, unit, doc, when=_SCENES, writer="generate", **kw)


VIEW_INTRINSICS = _view("intrinsics", "float64", "(3, 3)", "px", "(3, 3) K of a {width} x {height} image")
VIEW_TABLE_T_CAMERA = _view("table_T_camera", "float64", "(4, 4)", "m", "the camera's pose",
                            frame="table <- camera (OpenCV: x right, y down)", doc_attr=None)
VIEW_GRASPS = _view("grasps", "float64", "(N, 17)", "as /grasps", "(N, 17) /grasps in this camera's frame",
                    frame="camera")
VIEW_CONTACT_VISIBLE = _view("contact_visible", "bool", "(N, 2)", "1",
                             "(N, 2) each jaw contact of each grasp is seen in this view")
VIEW_GRASP_VISIBLE = _view("grasp_visible", "bool", "(N,)", "1", "(N,) both jaw contacts are seen in this view")

# every entry, in the order of the page (and, within a group, of writing)
NODES: tuple[Node, ...] = (
    ROOT, GRASPS, GRASP_JAW_STATUS, GRASP_COLLISION,
    OBJECT, *OBJECT_BODY, OBJECT_GRAVITY, OBJECT_WORLD_T_OBJECT,
    PAIRS, *PAIRS_DATASETS, FC, *FC_DATASETS, SIM, SIM_OUTCOME, *FIGURES, STATS,
    SCENE, SCENE_TABLE_T_OBJECT, SCENE_OBJECT, *NEIGHBOUR_BODY,
    CAMERAS, CAMERA_VIEW, VIEW_INTRINSICS, VIEW_TABLE_T_CAMERA, VIEW_GRASPS, VIEW_CONTACT_VISIBLE, VIEW_GRASP_VISIBLE,
)
# what a trial's outcome depends on in the file (simgrasp.sim.checkpoint's file identity): these datasets ...
TRIAL_INPUTS = (GRASPS, PAIRS_INDEX, FC_PASSED, PAIRS_CONTACTS, PAIRS_PATCHES, OBJECT_BODY.mass, OBJECT_BODY.com,
                OBJECT_BODY.inertia, OBJECT_BODY.friction, OBJECT_GRAVITY, OBJECT_WORLD_T_OBJECT,
                OBJECT_BODY.vertices, OBJECT_BODY.faces)
TRIAL_INPUT_ATTRS = ("mesh_path", "scale", "mesh_sha256")  # ... these attributes of /object ...
TRIAL_INPUT_GROUPS = (SCENE,)  # ... and every dataset under these


def find(path: str) -> Node | None:
    """The entry of an HDF5 path ('pairs/fc/passed', '/scene/object_2/mass'), or None."""
    for node in NODES:
        if node.matches(path):
            return node
    return None


# ----------------------------------------------------------------------------------------------
# the docs' dataset page (docs/dataset.md), from the entries above

_INTRO = """\
# Dataset format

<!-- written by `python -m simgrasp.fileio.schema --markdown > docs/dataset.md`, from simgrasp/fileio/schema.py; edit that -->

One HDF5 file per object, written by `simgrasp pairs` (or a `simgrasp generate` shard) and filled
in by `simgrasp sim`. The file holds the mesh it was made from, so it is self-contained. It is
written atomically (a temporary file, then a rename) and reproducibly: no creation times and no
wall-clock attribute, so the same inputs give the same bytes. Every path below is an entry of
`simgrasp.fileio.schema`, which every stage reads and writes the file through.

## Conventions

SI units (m, kg, N, s). A transform `a_T_b` is a 4 × 4 matrix that maps points of frame b into
frame a. A grasp row is GraspNet-1B's 17 floats
`[score, width, height, depth, R (9, row-major), t (3), object_id]`; R's columns are the gripper
axes x (approach), y (closing, jaw 1 at −y) and z = x × y. Normals point into the object, torques
are about the centre of mass, and gravity is a unit vector in the object frame (−z for a lone
object; from the table frame in a scene). N is the number of grasps after NMS, M the number of pairs
that reached force closure (every one of them is stored, passed or failed), V and F a mesh's vertices
and faces, k the objects of a composed scene.

Every dataset carries its unit as the attribute `units`, its frame (where the tables give one) as
`frame`, its code table (where it holds codes, [Code tables](#code-tables)) as `codes`, and its doc as
`doc`; the trial's figures under `/pairs/sim` carry theirs as `meaning`. A doc marked *(this page
only)* is not stored in the file. Paths with `{i}` or `{j}` stand for numbered groups.
"""

_READING = """\
## Reading a file

```python
import h5py

with h5py.File("mug.h5") as h5:
    grasps = h5["grasps"][()]                      # (N, 17)
    pairs = h5["pairs/index"][()]                  # (M, 2) rows of grasps
    passed = h5["pairs/fc/passed"][()]             # (M,) analytic label
    k_star = h5["pairs/fc/quality"][()]            # (M,)
    outcome = h5["pairs/sim/outcome"][()]          # (M,) -1 where not simulated
    codes = h5["pairs/sim/outcome"].attrs["outcome_codes"]
```

In Python, `simgrasp.fileio.schema` names every path (`simgrasp.fileio.schema.FC_PASSED.key == "pairs/fc/passed"`),
and `simgrasp.fileio.schema.parse_code_table` reads a stored code table. A whole `simgrasp generate` run
reads with `simgrasp.store.run.open_run` ([Generating datasets](generate.md#reading-a-run)).
"""

# the page's sections: a heading, and the groups whose datasets and attributes its tables list
_SECTIONS: tuple[tuple[str, tuple[Node, ...]], ...] = (
    ("The file", (ROOT,)), ("Object", (OBJECT,)), ("Pairs", (PAIRS,)), ("Force closure", (FC,)),
    ("Simulation", (SIM,)), ("Counts", (STATS,)), ("Composed scenes", (SCENE, SCENE_OBJECT, CAMERAS, CAMERA_VIEW)),
)


def _cell(text: str) -> str:
    """Text for a markdown table cell: pipes, asterisks and angle brackets escaped."""
    return (text.replace("\\", "\\\\").replace("|", "\\|").replace("*", "\\*").replace("<", "&lt;")
            .replace(">", "&gt;"))


def _page_doc(node: Node) -> str:
    """A dataset's doc for its row: without the leading shape its column shows, with its extra
    attributes, its code table and when it is there."""
    doc = node.doc[len(node.shape) + 1:] if node.doc.startswith(node.shape + " ") else node.doc
    text = _cell(doc) + (" *(this page only)*" if node.doc_attr is None else "")
    if node.codes is not None:
        text += f"; codes: {_cell(node.codes)}"
    for a in node.attrs:
        text += f"; attribute `{a.name}`: {_cell(a.doc)}"
    group = find(node.parent)
    if node.when and (group is None or node.when != group.when):  # a group's own `when` is said once, above
        text += f" (only: {_cell(node.when)})"
    return text


def _children(parent: Node) -> list[Node]:
    return [n for n in NODES if n.kind == "dataset" and n.parent == parent.path]


def _group_markdown(node: Node) -> list[str]:
    """A group's subsection: what it holds, a table of its attributes, a table of its datasets."""
    lines = [f"### `{node.path}`", "", node.doc + (f" Only in {node.when}." if node.when else ""), ""]
    if node.attrs:
        lines += ["| attribute | dtype | unit | doc |", "|---|---|---|---|"]
        for a in node.attrs:
            doc = _cell(a.doc) + (f" (always \"{_cell(a.value)}\")" if a.value is not None else "")
            doc += f" (only: {_cell(a.when)})" if a.when else ""
            lines.append(f"| `{a.name}` | {a.dtype} | {_cell(a.unit or '')} | {doc} |")
        lines.append("")
    children = _children(node)
    if children:
        lines += ["| path | dtype | shape | unit | frame | doc |", "|---|---|---|---|---|---|"]
        for n in children:
            lines.append(f"| `{n.path}` | {n.dtype} | {n.shape} | {_cell(n.unit or '')} | {_cell(n.frame or '')} "
                         f"| {_page_doc(n)} |")
        lines.append("")
    return lines


def _code_tables() -> list[str]:
    """Each code table once, with the datasets that hold it."""
    lines = ["## Code tables", ""]
    tables: dict[str, list[Node]] = {}
    for n in NODES:
        if n.codes is not None:
            tables.setdefault(n.codes, []).append(n)
    for text, nodes in tables.items():
        lines += [", ".join(f"`{n.path}`" for n in nodes) + ":", "", "| code | name |", "|---|---|"]
        lines += [f"| {code} | {_cell(name)} |" for code, name in (parse_code_table(text) or {}).items()]
        lines.append("")
    return lines


def dataset_markdown() -> str:
    """The docs' dataset page (docs/dataset.md): a table per group, then the code tables."""
    lines = _INTRO.splitlines() + [""]
    for title, groups in _SECTIONS:
        lines += [f"## {title}", ""]
        for node in groups:
            lines += _group_markdown(node)
    lines += _code_tables() + _READING.splitlines()
    return "\n".join(lines).rstrip("\n") + "\n"


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m simgrasp.fileio.schema", description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", action="store_true", help="print the docs' dataset page (docs/dataset.md)")
    args = parser.parse_args(argv)
    if not args.markdown:
        parser.print_help()
        return 2
    sys.stdout.write(dataset_markdown())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
