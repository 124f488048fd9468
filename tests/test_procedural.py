"""Procedural test objects: seeded, closed, one body, household sizes and masses, every family."""

from __future__ import annotations

import re
from collections import Counter

import numpy as np
import pytest
import trimesh

from simgrasp.objects import procedural
from simgrasp.objects.procedural import FAMILIES, MATERIALS, ProceduralObject, generate_objects, make_object


@pytest.fixture(scope="module")
def objects() -> list[ProceduralObject]:
    return generate_objects(0, 40)


@pytest.fixture(scope="module")
def many() -> list[ProceduralObject]:
    """Several seeds, to catch a family whose draws only sometimes break a promise."""
    return [o for seed in range(1, 5) for o in generate_objects(seed, 40)]


def _same(a: ProceduralObject, b: ProceduralObject) -> bool:
    return (a.name == b.name and a.density == b.density
            and np.array_equal(a.mesh.vertices, b.mesh.vertices) and np.array_equal(a.mesh.faces, b.mesh.faces))


def test_same_seed_gives_bit_identical_meshes(objects):
    again = generate_objects(0, 40)
    assert len(again) == len(objects) == 40
    for a, b in zip(objects, again):
        assert _same(a, b), a.name
        assert a.mesh.vertices.tobytes() == b.mesh.vertices.tobytes()


def test_a_shorter_list_is_a_prefix(objects):
    short = generate_objects(0, 11)
    assert all(_same(a, b) for a, b in zip(short, objects[:11]))


def test_a_different_seed_gives_different_meshes(objects):
    other = generate_objects(1, 40)
    assert [o.family for o in other] == [o.family for o in objects]
    differ = [a.mesh.vertices.shape != b.mesh.vertices.shape or not np.allclose(a.mesh.vertices, b.mesh.vertices)
              for a, b in zip(objects, other)]
    assert all(differ)
    assert not np.isclose(sum(o.mass for o in objects), sum(o.mass for o in other))


def test_make_object_is_deterministic_given_the_generator():
    for family in FAMILIES:
        a = make_object(family, np.random.default_rng(42))
        b = make_object(family, np.random.default_rng(42))
        c = make_object(family, np.random.default_rng(43))
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces), family
        assert not (a.vertices.shape == c.vertices.shape and np.allclose(a.vertices, c.vertices)), family
        assert a.is_watertight and a.volume > 0, family


def test_every_family_appears_round_robin(objects):
    counts = Counter(o.family for o in objects)
    assert set(counts) == set(FAMILIES) and len(FAMILIES) >= 8
    assert {"wedge", "revolved", "plate", "bracket", "dumbbell", "pen", "ring", "blob"} <= set(FAMILIES)
    assert min(counts.values()) >= 4
    assert [o.family for o in objects[: len(FAMILIES)]] == list(FAMILIES)
    assert Counter(o.family for o in generate_objects(5, 10))["wedge"] == 2


def test_names_are_unique_and_name_the_family(objects):
    names = [o.name for o in objects]
    assert len(set(names)) == len(names)
    for o in objects:
        assert re.fullmatch(rf"{o.family}_\d{{2}}", o.name), o.name
    assert "wedge_00" in names and "blob_04" in names


@pytest.mark.parametrize("which", ["objects", "many"])
def test_every_mesh_is_one_closed_outward_solid(which, request):
    for o in request.getfixturevalue(which):
        m = o.mesh
        assert isinstance(m, trimesh.Trimesh)
        assert m.is_watertight, o.name
        assert m.is_winding_consistent, o.name
        assert m.volume > 0, o.name
        assert m.body_count == 1, o.name
        assert len(m.faces) <= procedural.MAX_FACES, o.name
        assert np.isfinite(m.vertices).all()


def test_normals_point_outwards(objects):
    """Just outside each face (along its normal) is outside the solid, for nearly every face."""
    rng = np.random.default_rng(0)
    for o in objects:
        m = o.mesh
        pick = rng.choice(len(m.faces), size=min(60, len(m.faces)), replace=False)
        big = m.area_faces[pick] > 1e-7  # slivers in boolean seams are too thin to probe
        centres = m.triangles_center[pick][big]
        normals = m.face_normals[pick][big]
        outside = ~m.contains(centres + 2e-5 * normals)
        inside = m.contains(centres - 2e-5 * normals)
        assert outside.mean() >= 0.97 and inside.mean() >= 0.9, (o.name, outside.mean(), inside.mean())


@pytest.mark.parametrize("which", ["objects", "many"])
def test_placed_on_the_table_centred_over_the_origin(which, request):
    for o in request.getfixturevalue(which):
        m = o.mesh
        assert abs(m.bounds[0, 2]) < 1e-12, o.name
        assert np.abs(m.center_mass[:2]).max() < 1e-9, o.name


@pytest.mark.parametrize("which", ["objects", "many"])
def test_household_sizes_with_a_part_to_close_on(which, request):
    for o in request.getfixturevalue(which):
        ext = o.mesh.extents
        assert 0.01 <= ext.max() <= 0.20, (o.name, ext)
        assert ext.min() >= 0.004, (o.name, ext)  # the thinnest plate
        assert ext.min() <= 0.08, (o.name, ext)  # fits between jaws that open 0.10 m


@pytest.mark.parametrize("which", ["objects", "many"])
def test_masses_and_materials_are_household(which, request):
    for o in request.getfixturevalue(which):
        assert 0.020 <= o.mass <= 0.800, (o.name, o.mass)
        assert o.mass == pytest.approx(o.density * o.mesh.volume)
        lo, hi = MATERIALS[o.material]
        assert lo <= o.density <= hi, (o.name, o.material, o.density)
        if o.material in procedural.METALS:
            assert o.mass <= procedural.METAL_MAX_MASS, o.name


def test_gravity_falls_along_different_object_axes(many):
    """Pens and dumbbells mostly lie down (long axis horizontal); some stand."""
    for family in ("pen", "dumbbell"):
        axes = Counter(int(np.argmax(o.mesh.extents)) for o in many if o.family == family)
        assert axes[0] > 0 and axes[1] > 0, (family, axes)
        assert axes[0] + axes[1] > axes[2], (family, axes)
    standing_pens = [o for o in many if o.family == "pen" and np.argmax(o.mesh.extents) == 2]
    assert standing_pens and all(o.mesh.extents[2] >= 0.10 for o in standing_pens)


def test_wide_plates_have_a_hole_to_hold_them_by(many):
    plates = [o for o in many if o.family == "plate"]
    wide = [o for o in plates if min(o.mesh.extents[:2]) > 0.08]
    assert wide, "no wide plate drawn"
    for o in plates:
        assert o.mesh.extents[2] <= 0.0151, o.name
    for o in wide:
        assert o.mesh.euler_number <= 0, o.name  # genus >= 1: a hole through it


def test_families_have_their_shape(objects, many):
    everything = objects + many
    rings = [o for o in everything if o.family == "ring"]
    assert any(o.mesh.euler_number == 0 for o in rings)  # a torus or washer: genus 1
    pens = [o for o in everything if o.family == "pen"]
    for o in pens:
        e = np.sort(o.mesh.extents)
        assert 0.10 - 1e-9 <= e[2] <= 0.16 + 1e-9 and e[0] <= 0.02, (o.name, e)
    revolved = [o for o in everything if o.family == "revolved"]
    for o in revolved:  # round about z: the same width along x and y (up to the polygon)
        ex, ey, _ = o.mesh.extents
        assert abs(ex - ey) <= 0.05 * max(ex, ey), o.name


def test_unknown_family_raises():
    with pytest.raises(ValueError, match="unknown family"):
        make_object("teapot", np.random.default_rng(0))
    with pytest.raises(ValueError):
        generate_objects(0, -1)
    assert generate_objects(0, 0) == []


def test_a_family_that_never_draws_a_closed_solid_raises(monkeypatch):
    def open_box(rng: np.random.Generator):
        box = trimesh.creation.box(extents=(0.05, 0.05, 0.05))
        box.update_faces(np.arange(len(box.faces) - 1))  # one triangle missing
        return box, ("plastic",)

    calls = []
    monkeypatch.setitem(procedural._BUILDERS, "wedge", lambda rng: (calls.append(1), open_box(rng))[1])
    with pytest.raises(RuntimeError, match="wedge"):
        make_object("wedge", np.random.default_rng(0))
    assert len(calls) == procedural.MAX_TRIES
