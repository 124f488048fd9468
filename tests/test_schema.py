"""One dataset schema: every HDF5 path of a simgrasp file is an entry of simgrasp.fileio.schema, the
docs' dataset page is made from it, and no other module spells a path."""

from __future__ import annotations

import ast
import re
from pathlib import Path
from types import SimpleNamespace

import h5py
import numpy as np
import pytest
import trimesh

from simgrasp.fileio import schema as S

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "simgrasp"
SCHEMA_MODULE = PACKAGE / "fileio" / "schema.py"
TOP = tuple(sorted({n.key.split("/")[0] for n in S.NODES if n.key}))  # object, grasps, pairs, stats, scene, ...


def test_the_outcome_codes_and_their_table():
    assert [(o.name, int(o), o.label) for o in S.Outcome] == [
        ("NOT_RUN", -1, "not run"), ("DROPPED", 0, "dropped"), ("HELD", 1, "held"), ("SIM_ERROR", 2, "sim error"),
        ("SUPPORTED", 3, "supported"), ("PUSHED", 4, "pushed"), ("KNOCKED", 5, "knocked"),
        ("DISPLACED", 6, "displaced")]
    assert S.OUTCOME_TABLE == ("-1 not run, 0 dropped, 1 held, 2 sim error, 3 supported, 4 pushed, 5 knocked, "
                               "6 displaced")
    assert S.parse_code_table(S.OUTCOME_TABLE) == S.OUTCOME_CODES
    assert all(type(code) is int for code in S.OUTCOME_CODES) and all(type(c) is int for c in S.STABLE_CODES)
    # the old names stay importable, the same objects
    from simgrasp.sim import outcomes, run

    assert outcomes.OUTCOME_TABLE is S.OUTCOME_TABLE and outcomes.HELD is S.Outcome.HELD
    assert outcomes.OUTCOME_NAMES == {c: n for c, n in S.OUTCOME_CODES.items() if c != -1}
    assert outcomes.NOT_RUN == -1 and run.parse_outcome_codes(S.OUTCOME_TABLE) == S.OUTCOME_CODES


def test_the_code_tables_are_those_of_the_stages_enums():
    from simgrasp.collision.rules import Rule
    from simgrasp.forceclosure.contacts import JawContact
    from simgrasp.forceclosure.problem import FCStatus
    from simgrasp.store.dataset import code_table

    assert code_table(JawContact) == S.JAW_STATUS_CODES == S.GRASP_JAW_STATUS.codes
    assert code_table(Rule) == S.COLLISION_CODES == S.GRASP_COLLISION.codes
    assert code_table(FCStatus) == S.FC_STATUS_CODES == S.FC_STATUS.codes == S.FC_QUALITY_STATUS.codes


def test_the_trial_figures_come_from_the_schema():
    import dataclasses

    from simgrasp.sim.run import FIGURE_SHAPES, FIGURE_UNITS, FIGURES
    from simgrasp.sim.trial import TrialResult

    assert FIGURES == tuple(n.name for n in S.FIGURES) and len(set(FIGURES)) == len(FIGURES)
    assert {name: (n.unit, n.doc) for name, n in S.FIGURE.items()} == FIGURE_UNITS
    assert FIGURE_SHAPES == {"pad_contact_distance": (4,), "pad_contact_centroid": (4, 3), "centre_shift": (2,),
                             "pad_patch_distance": (4,)}
    assert set(FIGURES) <= {f.name for f in dataclasses.fields(TrialResult)}
    result = TrialResult(S.Outcome.SIM_ERROR, *([np.nan] * 8), 0.0, "error", None)
    assert {name: np.shape(getattr(result, name)) for name in FIGURES} == {n.name: n.pair_shape() for n in S.FIGURES}
    assert all(n.dtype == "float64" and n.doc_attr == "meaning" for n in S.FIGURES)


def test_paths_and_templates_are_found():
    assert S.find("pairs/fc/passed") is S.FC_PASSED and S.find("/pairs/fc/passed") is S.FC_PASSED
    assert S.find("scene/object_3/mass") is S.NEIGHBOUR_BODY.mass and S.find("object/mass") is S.OBJECT_BODY.mass
    assert S.find("cameras/view_12/grasps") is S.VIEW_GRASPS and S.find("cameras/view_x/grasps") is None
    assert S.find("/") is S.ROOT and S.find("pairs/nothing") is None
    assert S.SCENE_OBJECT.at(i=2) == "scene/object_2" and S.FC_PASSED.key == "pairs/fc/passed"
    assert str(S.PAIRS_INDEX) == "/pairs/index" and S.PAIRS_INDEX.name == "index"
    assert S.STATS.attr("collision_grasps_table").name == "collision_grasps_{rule}"
    with pytest.raises(KeyError):
        S.OBJECT.attr("colour")
    assert len({n.path for n in S.NODES}) == len(S.NODES)


def _docs_page() -> str:
    return (ROOT / "docs" / "dataset.md").read_text()


def test_the_docs_dataset_page_is_written_from_the_schema(capsys):
    """docs/dataset.md is `python -m simgrasp.fileio.schema --markdown`; rewrite it with that after an edit."""
    assert S.main(["--markdown"]) == 0
    page = capsys.readouterr().out
    assert page == S.dataset_markdown()
    assert _docs_page() == page, "docs/dataset.md is stale: python -m simgrasp.fileio.schema --markdown > docs/dataset.md"
    for node in S.NODES:
        assert f"`{node.path}`" in page, node.path
        for a in node.attrs:
            assert f"`{a.name}`" in page, (node.path, a.name)
    # every table row has the columns of its header (pipes in the text are escaped)
    for block in re.split(r"\n\n", page):
        rows = [r for r in block.splitlines() if r.startswith("|")]
        cells = {len(re.split(r"(?<!\\)\|", r)) for r in rows}
        assert len(cells) <= 1, block


def _check_against_schema(path: Path, page: str) -> set[str]:
    """Every group, dataset and attribute of the file is an entry of the schema (and named on the page),
    with the schema's dtype, rank and describing attributes; returns the entries' paths seen."""
    seen: set[str] = set()
    with h5py.File(path) as h5:
        assert set(h5.attrs) <= {a.name for a in S.ROOT.attrs}

        def visit(name: str, obj: h5py.Group | h5py.Dataset) -> None:
            node = S.find(name)
            assert node is not None, f"/{name} is not in the schema"
            assert f"`{node.path}`" in page, f"{node.path} is not on the page"
            assert node.kind == ("dataset" if isinstance(obj, h5py.Dataset) else "group"), name
            seen.add(node.path)
            for key in obj.attrs:
                assert key in node.attribute_names() or any(a.matches(key) for a in node.attrs), (name, key)
            if isinstance(obj, h5py.Dataset):
                dtype = "bool" if obj.dtype == bool else str(obj.dtype)
                assert dtype == node.dtype, (name, dtype)
                assert obj.ndim == len([d for d in node.shape.strip("()").split(",") if d.strip()]), name
                described = node.described() if "{" not in node.doc else {}
                for key, value in described.items():
                    if key in obj.attrs:
                        assert obj.attrs[key] == value, (name, key)

        h5.visititems(visit)
    return seen


def test_a_file_from_pairs_then_sim_holds_only_schema_paths(six_pair_file):
    from simgrasp.sim.run import simulate_file

    path, cfg = six_pair_file
    page = _docs_page()
    seen = _check_against_schema(path, page)
    assert S.SIM_OUTCOME.path in seen and not any(n.path in seen for n in S.FIGURES)
    simulate_file(path, cfg, select="2", progress=False)
    seen = _check_against_schema(path, page)
    assert {n.path for n in S.FIGURES} <= seen
    with h5py.File(path) as h5:
        assert set(h5[S.SIM_OUTCOME.key].attrs) == set(S.SIM_OUTCOME_ATTRS)
        assert {k for k, _ in S.SIM_COUNTS} <= set(h5[S.STATS.key].attrs)
        assert dict(h5[S.SIM.key].attrs)["outcome_codes"] == S.OUTCOME_TABLE


def test_a_scene_shards_groups_are_in_the_schema(six_pair_file):
    """/scene and /cameras as a composed-scene shard writes them (a stand-in scene, two objects, one view)."""
    from simgrasp.generate.cameras import REALSENSE_D435
    from simgrasp.generate.render import Observation
    from simgrasp.generate.scenes import SceneViews, write_cameras, write_scene
    from simgrasp.grasps.array import Grasps

    path, _ = six_pair_file
    box = trimesh.creation.box(extents=(0.05, 0.05, 0.1))
    neighbour = SimpleNamespace(name="box", mesh=box, mass=0.2, com=np.zeros(3), inertia=np.eye(3) * 1e-4,
                                friction=0.5)
    scene = SimpleNamespace(names=("target", "box"), seed=3, table_T_object=np.stack([np.eye(4), np.eye(4)]))
    intrinsics = REALSENSE_D435.scaled(0.05)
    obs = Observation(np.zeros((intrinsics.height, intrinsics.width, 3), np.uint8),
                      np.zeros((intrinsics.height, intrinsics.width), np.float32),
                      np.zeros((intrinsics.height, intrinsics.width), np.uint8))
    view = np.eye(4)
    view[2, 3] = 1.0
    sv = SceneViews(scene, [neighbour, neighbour], view[None], intrinsics, [obs])  # type: ignore[arg-type]
    with h5py.File(path) as h5:
        grasps = Grasps(h5[S.GRASPS.key][()])
    write_scene(str(path), sv, 0)
    write_cameras(str(path), sv, 0, grasps, np.zeros((len(grasps), 2, 3)), np.ones(len(grasps), bool))
    seen = _check_against_schema(path, _docs_page())
    assert {S.SCENE.path, S.SCENE_TABLE_T_OBJECT.path, S.SCENE_OBJECT.path, S.CAMERAS.path, S.CAMERA_VIEW.path,
            *(n.path for n in S.NEIGHBOUR_BODY), S.VIEW_INTRINSICS.path, S.VIEW_GRASPS.path} <= seen
    with h5py.File(path) as h5:
        assert h5[S.VIEW_INTRINSICS.at(j=0)].attrs["doc"] == (
            f"(3, 3) K of a {intrinsics.width} x {intrinsics.height} image")


# ----------------------------------------------------------------------------------------------
# no HDF5 path outside the schema module

_PATH = re.compile(r"(?<![\w./<])/?((?:%s)(?:/[A-Za-z_][\w{}]*)+)" % "|".join(TOP))
_H5_CALLS = ("create_group", "create_dataset", "require_group", "require_dataset")


def _docstrings(tree: ast.AST) -> set[int]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                out.add(id(first.value))
    return out


def _is_schema_path(text: str) -> bool:
    """A path of the schema, or a group on the way to one ('pairs/fc', '/scene/object_2/mass')."""
    path = "/" + text.lstrip("/")
    return any(n.matches(path) or n.path.startswith(path + "/") for n in S.NODES)


def _root(expr: ast.expr) -> str:
    """The name an expression starts from: h5 of h5["pairs"].attrs."""
    while isinstance(expr, (ast.Attribute, ast.Subscript, ast.Call)):
        expr = expr.func if isinstance(expr, ast.Call) else expr.value
    return expr.id if isinstance(expr, ast.Name) else ""


def path_literals(source: str) -> list[str]:
    """The HDF5 paths a module's code spells out: a schema path (or a group on the way to one) in any
    string but a docstring, and, in a module that imports h5py, a top-level group or dataset's bare name
    as a subscript of or an `in` test on an open file (`h5`), or the name given to create_group,
    create_dataset."""
    tree = ast.parse(source)
    docs = _docstrings(tree)
    uses_h5py = any(isinstance(n, (ast.Import, ast.ImportFrom)) and "h5py" in ast.dump(n) for n in ast.walk(tree))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            found += [m.group(0) for m in _PATH.finditer(node.value) if _is_schema_path(m.group(1))]
        if not uses_h5py:
            continue
        names: list[ast.expr] = []
        if isinstance(node, ast.Subscript) and _root(node.value) == "h5":
            names.append(node.slice)
        elif (isinstance(node, ast.Compare) and any(isinstance(op, (ast.In, ast.NotIn)) for op in node.ops)
              and _root(node.comparators[0]) == "h5"):
            names.append(node.left)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in _H5_CALLS:
            names += node.args[:1]
        found += [n.value for n in names if isinstance(n, ast.Constant) and n.value in TOP]
    return found


def test_the_path_finder_finds_paths():
    code = ('import h5py\n'
            'def f(h5, npz):\n    """Reads /pairs/index."""\n'
            '    x = h5["pairs/fc/passed"]\n    y = h5["object"]\n    z = "scene" in h5\n'
            '    raise ValueError(f"/pairs/contacts has {len(x)} rows")\n'
            '    g.create_group("cameras")\n    topic = "world/object/analytic"\n    shard = "scene/scene_0001"\n'
            '    rows = npz["pairs"]\n')
    assert sorted(path_literals(code)) == sorted(["pairs/fc/passed", "object", "scene", "/pairs/contacts", "cameras"])


@pytest.mark.parametrize("path", sorted(p.relative_to(PACKAGE).as_posix() for p in PACKAGE.rglob("*.py")
                                        if p != SCHEMA_MODULE))
def test_no_module_but_the_schema_spells_an_hdf5_path(path):
    found = path_literals((PACKAGE / path).read_text())
    assert not found, f"simgrasp/{path} spells HDF5 paths {found}: name them through simgrasp.fileio.schema"
