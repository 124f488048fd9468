"""Collision in the pipeline: the funnel on a mug, printed by `simgrasp pairs` and stored in /stats,
and the switches for distance pruning and collision."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import h5py
import numpy as np
import pytest
import trimesh
import yaml
from conftest import grasp_row

from simgrasp.cli import main
from simgrasp.collision.rules import Rule
from simgrasp.config import CollisionConfig, PairingConfig
from simgrasp.grasps.array import Grasps
from simgrasp.objects.model import make_object
from simgrasp.pipeline import run_pairs

SHIPPED_MUG = Path(__file__).resolve().parents[1] / "models" / "objects" / "mug" / "mug.obj"


def built_mug() -> trimesh.Trimesh:
    """A mug like the shipped one: 8 cm across, 9.5 cm tall, base at z = 0, 3.5 mm wall, 6 mm bottom,
    and a D-ring handle of 9 mm section on +x reaching x = 0.0765, z from 0.02 to 0.08."""
    outer = trimesh.creation.cylinder(radius=0.04, height=0.095, sections=64)
    outer.apply_translation([0, 0, 0.0475])
    hollow = trimesh.creation.cylinder(radius=0.0365, height=0.095, sections=64)
    hollow.apply_translation([0, 0, 0.006 + 0.0475])
    handle = trimesh.creation.torus(major_radius=0.0255, minor_radius=0.0045, major_sections=48, minor_sections=16)
    handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    handle.apply_translation([0.0465, 0, 0.05])
    body = trimesh.boolean.union([outer, handle], engine="manifold")
    return trimesh.boolean.difference([body, hollow], engine="manifold")


def mug_grasps() -> tuple[Grasps, list[int]]:
    """Six grasps on the mug (object frame, z up, base at z = 0) and each one's rule, by hand.

    Scores fall down the list, so NMS keeps this order; no two are within 3 cm and 30°.
    """
    down = [0, 0, -1]
    cases = [
        # on the rim at -x, from above, across the wall: the inner finger in the hollow, the outer outside
        (grasp_row([-0.038, 0, 0.09], x=down, y=[1, 0, 0], width=0.03), Rule.FREE),
        # across the whole body from -x, 1 cm past the centre: fingers at |y| = 0.05..0.06, palm 1 cm off the body
        (grasp_row([0, 0, 0.06], x=[1, 0, 0], y=[0, 1, 0], width=0.09, depth=0.01), Rule.FREE),
        # on the rim at -y with jaw 2 right on the 3.5 mm wall: the wall runs through the finger
        (grasp_row([0, -0.055, 0.09], x=down, y=[0, 1, 0], width=0.02), Rule.OBJECT),
        # 11 cm beside the mug: nothing between the fingers
        (grasp_row([0, 0.15, 0.05], x=[1, 0, 0], y=[0, 1, 0], width=0.05), Rule.EMPTY),
        # across the body at its base: the fingers reach 1 cm under the table
        (grasp_row([0, 0, 0.0], x=[1, 0, 0], y=[0, 1, 0], width=0.09, depth=0.01), Rule.TABLE),
        # the handle's outer bar, from +x, closing across its 9 mm
        (grasp_row([0.072, 0, 0.05], x=[-1, 0, 0], y=[0, 1, 0], width=0.02, depth=0.01), Rule.FREE),
    ]
    rows = np.stack([row for row, _ in cases])
    rows[:, 0] = np.linspace(1.0, 0.5, len(rows))
    return Grasps(rows), [int(rule) for _, rule in cases]


def mug_path(kind: str, tmp_path: Path) -> Path:
    if kind == "shipped":
        if not SHIPPED_MUG.is_file():
            pytest.skip("models/objects/mug is not in this checkout")
        return SHIPPED_MUG
    path = tmp_path / "mug.stl"
    built_mug().export(path)
    return path


@pytest.mark.parametrize("kind", ["shipped", "built"])
def test_the_funnel_on_a_mug_is_printed_and_stored(kind, tmp_path, capsys):
    mesh = mug_path(kind, tmp_path)
    grasps, expected = mug_grasps()
    grasps_path = tmp_path / "mug_grasps.npy"
    grasps.save(grasps_path)
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump({"sdf": {"cache_dir": str(tmp_path / "sdf")}, "object": {"table": True}}))
    out = tmp_path / "mug.h5"
    assert main(["pairs", "--mesh", str(mesh), "--grasps", str(grasps_path), "--mass", "0.25",
                 "--config", str(config), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    with h5py.File(out) as h5:
        stats = dict(h5["stats"].attrs)
        assert h5["grasp_collision"][()].tolist() == expected
        stored_pairs = {tuple(p) for p in h5["pairs/index"][()]}
    # 15 pairs; the per-grasp rules leave the three free grasps 0, 1, 5; of their pairs, (0, 1) collide:
    # the body grasp's palm (x -0.09..-0.05, z 0.035..0.085) takes the rim grasp's outer finger
    # (x -0.068..-0.058, z 0.07..0.13); (0, 5) and (1, 5) are free and pass distance pruning
    assert stats["pairs_formed"] == 15
    assert stats["collision_grasps_object"] == 1 and stats["collision_grasps_empty"] == 1
    assert stats["collision_grasps_table"] == 1 and stats["collision_failed_grasps"] == 3
    assert stats["pruned_collision_gripper_gripper"] == 1
    assert stats["pairs_after_collision"] == 2
    removed = sum(stats[f"pruned_collision_{r}"] for r in ("object", "empty", "table", "scene", "approach", "gripper_gripper"))
    assert stats["pairs_after_distance"] - removed == stats["pairs_after_collision"]
    assert stats["pairs_after_collision"] - stats["pruned_contact"] == stats["fc_input"]
    assert stored_pairs <= {(0, 5), (1, 5)}
    funnel = (f"pairs formed 15 -> kept by distance {stats['pairs_after_distance']} -> kept by collision 2")
    assert funnel in printed
    assert "gripper-gripper 1 pairs; 3 of 6 grasps rejected" in printed
    assert f"table {stats['pruned_collision_table']}" in printed


def test_the_built_mug_is_a_closed_solid():
    mug = built_mug()
    assert mug.is_watertight and mug.is_winding_consistent and mug.volume > 0
    assert np.allclose(mug.bounds, [[-0.04, -0.04, 0.0], [0.0765, 0.04, 0.095]], atol=1e-3)


def _box_run(cfg, tall_box, grasps):
    obj = make_object(tall_box, cfg, mass=0.3)
    return run_pairs(obj, grasps, cfg)


def _box_grasps() -> Grasps:
    side = dict(x=[0, 1, 0], y=[1, 0, 0], width=0.07)
    rows = [grasp_row([0, 0, 0.05], **side),  # free
            grasp_row([0, 0, -0.05], x=[1, 0, 0], y=[0, 1, 0], width=0.07),  # free
            grasp_row([0, 0, 0.0], **side, depth=0.04),  # palm 1 cm inside the box
            grasp_row([0, 0.02, 0.09], x=[0, 0, -1], y=[1, 0, 0], width=0.07)]  # from the top: free
    arr = np.stack(rows)
    arr[:, 0] = np.linspace(1, 0.5, len(arr))
    return Grasps(arr)


def test_collision_can_be_switched_off(tall_box, cfg):
    on = _box_run(cfg, tall_box, _box_grasps())
    off = _box_run(dataclasses.replace(cfg, collision=CollisionConfig(enabled=False)), tall_box, _box_grasps())
    assert on.stats["collision_enabled"] == 1 and off.stats["collision_enabled"] == 0
    assert on.stats["collision_grasps_object"] == 1
    assert off.stats["pairs_after_collision"] == off.stats["pairs_after_distance"]
    assert off.collision.grasp_status.tolist() == [0, 0, 0, 0]
    assert on.collision.grasp_status.tolist() == [0, 0, Rule.OBJECT, 0]
    assert all(2 not in pair for pair in on.pairs.index.tolist())
    assert any(2 in pair for pair in off.pairs.index.tolist())
    assert "collision" in on.timings and "pairing" in on.timings


def test_distance_pruning_can_be_switched_off(tall_box, cfg):
    # grasp 3 (top, z = 0.09) and grasp 0 (z = 0.05) are 4.5 cm apart with parallel closing axes:
    # d_c2c prunes them; without distance pruning they reach the collision checks
    no_distance = dataclasses.replace(cfg, pairing=PairingConfig(distance_pruning=False))
    res = _box_run(no_distance, tall_box, _box_grasps())
    assert res.stats["pairs_after_distance"] == res.stats["pairs_formed"] == 6
    assert res.stats["pruned_d_c2c"] == 0 and res.stats["pruned_d_w2w"] == 0
    pruned = _box_run(cfg, tall_box, _box_grasps())
    assert pruned.stats["pairs_after_distance"] < 6
    # every pair the distance rules keep, the collision rules judge the same way either way
    kept = {tuple(p) for p in pruned.pairs.index.tolist()}
    assert kept <= {tuple(p) for p in res.pairs.index.tolist()}


def test_the_collision_checks_test_the_gripper_centred_on_its_contacts(cfg, tall_box, monkeypatch):
    # a grasp across the 6 cm box whose centre sits 8 mm off the box's middle: its jaws touch the faces
    # at x = ±3 cm, so coupled fingers close centred on x = 0, where the simulated gripper closes too
    import simgrasp.pipeline as pipeline
    from simgrasp.gripper.placement import centre_shift, centred

    g1 = grasp_row([0.008, 0, 0.05], x=[0, 1, 0], y=[1, 0, 0], width=0.09)
    g2 = grasp_row([0, 0, -0.05], x=[1, 0, 0], y=[0, 1, 0], width=0.07)
    grasps = Grasps(np.stack([g1, g2]))
    jaws = np.array([[[-0.03, 0, 0.05], [0.03, 0, 0.05]], [[0, -0.03, -0.05], [0, 0.03, -0.05]]])
    assert centre_shift(grasps, jaws) == pytest.approx([-0.008, 0.0])
    assert centred(grasps, centre_shift(grasps, jaws)).translations[0] == pytest.approx([0, 0, 0.05])
    tested = []
    real = pipeline.collision_stage

    def spy(obj, grasps_tested, *args, **kwargs):  # type: ignore[no-untyped-def]
        tested.append(grasps_tested.translations.copy())
        return real(obj, grasps_tested, *args, **kwargs)

    monkeypatch.setattr(pipeline, "collision_stage", spy)
    nms_off = dataclasses.replace(cfg, nms=dataclasses.replace(cfg.nms, translation=0.0, rotation_deg=0.0))
    result = run_pairs(make_object(tall_box, nms_off, mass=0.2), grasps, nms_off)
    assert len(result.grasps) == 2
    (translations,) = tested
    assert translations[0] == pytest.approx([0.0, 0.0, 0.05], abs=5e-4)  # moved onto its contacts' middle
    assert translations[1] == pytest.approx([0.0, 0.0, -0.05], abs=5e-4)
