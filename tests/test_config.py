"""The config from its fields: each field's doc, unit and bounds (simgrasp.config.setting) drive the
loading checks and the generated configs/default.yaml and docs/configuration.md."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import typing
from pathlib import Path

import pytest
import yaml

from simgrasp.config import (Config, config_from_dict, configuration_markdown, default_yaml, flatten, load_config,
                             sections, typed_from_mapping)
from simgrasp.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
KEYS = [k for _, _, keys in sections() for k in keys]


def test_the_shipped_default_yaml_is_the_generated_text():
    assert (ROOT / "configs" / "default.yaml").read_text() == default_yaml(), \
        "configs/default.yaml is stale: python -m simgrasp.config --yaml > configs/default.yaml"
    assert load_config(ROOT / "configs" / "default.yaml") == Config()


def test_the_configuration_page_is_the_generated_text():
    assert (ROOT / "docs" / "configuration.md").read_text() == configuration_markdown(), \
        "docs/configuration.md is stale: python -m simgrasp.config --markdown > docs/configuration.md"


def test_the_module_prints_both_files():
    for flag, text in (("--yaml", default_yaml()), ("--markdown", configuration_markdown())):
        done = subprocess.run([sys.executable, "-m", "simgrasp.config", flag], capture_output=True, text=True,
                              check=True)
        assert done.stdout == text


def test_every_key_has_a_doc_and_every_page_row_names_its_key():
    assert {k.key for k in KEYS} == set(flatten(Config().to_dict()))
    assert all(k.meta.get("doc") for k in KEYS), [k.key for k in KEYS if not k.meta.get("doc")]
    page = configuration_markdown()
    for k in KEYS:
        assert f"| `{k.key}` |" in page
    sections_in_page = page.count("| key | default | meaning |")
    assert sections_in_page == len(sections())


def _number_type(hint: typing.Any) -> type | None:
    """int or float for a number field (X | None, or a tuple of X: X), else None."""
    (inner, *_) = [a for a in typing.get_args(hint) if a is not type(None)] or [hint]
    if typing.get_origin(hint) is tuple:
        inner = typing.get_args(hint)[0]
    return inner if inner in (int, float) else None


def _bounded() -> list[tuple[str, str, typing.Any, typing.Any]]:
    """(key, bound, value, hint) for each bound of each key: the value just outside it."""
    out = []
    for k in KEYS:
        number = _number_type(k.hint)
        for bound in ("gt", "ge", "lt", "le"):
            limit = k.meta.get(bound)
            if number is None or limit is None:
                continue
            nudge = 1 if number is int else max(abs(limit) * 1e-9, 1e-12)
            value = {"gt": limit, "lt": limit, "ge": limit - nudge, "le": limit + nudge}[bound]
            out.append((k.key, bound, number(value), k.hint))
    return out


def _nested(key: str, value: typing.Any) -> dict[str, typing.Any]:
    section, _, name = key.rpartition(".")
    return {section: {name: value}} if section else {name: value}


@pytest.mark.parametrize("key,bound,value,hint", _bounded(), ids=lambda v: str(v))
def test_a_value_beyond_a_bound_is_refused_naming_the_file_and_key(key, bound, value, hint):
    given = [value, 1.0] if typing.get_origin(hint) is tuple else value
    with pytest.raises(InputError) as info:
        config_from_dict(_nested(key, given), "c.yaml")
    text = str(info.value)
    assert text.startswith(f"c.yaml: '{key}' must be ") and "\n" not in text


@pytest.mark.parametrize("key", [k.key for k in KEYS if any(k.meta.get(b) is not None for b in ("ge", "le"))])
def test_a_value_on_a_closed_bound_is_accepted(key):
    (k,) = [k for k in KEYS if k.key == key]
    for bound in ("ge", "le"):
        if k.meta.get(bound) is not None:
            value = (int if k.hint is int else float)(k.meta[bound])
            section, _, name = key.rpartition(".")
            cfg = config_from_dict(_nested(key, value), "c.yaml")
            assert getattr(getattr(cfg, section) if section else cfg, name) == value


def test_messages_say_the_bounds_and_the_special_values():
    cases = [(("seed", -1), "'seed' must be a non-negative integer, got -1"),
             (("object.density", 1e6), "'object.density' must be in (0, 100000] kg/m^3, got 1000000.0"),
             (("contacts.seat_turn_deg", 45.0), "'contacts.seat_turn_deg' must be in [0, 45) degrees, got 45.0"),
             (("coacd.max_convex_hull", 0), "'coacd.max_convex_hull' must be >= 1, or -1 for no limit, got 0"),
             (("sim.ramp_max", 1.0), "'sim.ramp_max' must be > 1 weights, got 1.0"),
             (("force_closure.fmax", 0.0), "'force_closure.fmax' must be > 0 N, got 0.0"),
             (("sim.contact_solref", [0.005, -1.0]), "'sim.contact_solref' must be > 0 (each), got [0.005, -1.0]")]
    for (key, value), message in cases:
        with pytest.raises(InputError) as info:
            config_from_dict(_nested(key, value), "c.yaml")
        assert str(info.value) == f"c.yaml: {message}"
    assert config_from_dict({"coacd": {"max_convex_hull": -1}}).coacd.max_convex_hull == -1
    assert config_from_dict({"force_closure": {"fmax": None}}).force_closure.fmax is None


@pytest.mark.parametrize("data,message", [
    ({"object": {"gravity": [0, 0, 0]}}, "'object.gravity' must be a non-zero vector"),
    ({"gripper": {"model": ""}}, "'gripper.model' must name a gripper"),
    ({"contacts": {"jaw": "line", "normals": "seat"}}, "'contacts.normals: seat' needs 'contacts.jaw: pad'"),
    ({"sim": {"scene_context": "neighbours"}, "collision": {"enabled": False}},
     "'sim.scene_context: neighbours' needs 'collision.enabled: true'"),
])
def test_the_rules_that_relate_keys(data, message):
    with pytest.raises(InputError, match=message):
        config_from_dict(data, "c.yaml")


def test_one_key_per_quantity_and_the_old_spellings():
    cfg = Config()
    assert not hasattr(cfg.collision, "opening_margin") and not hasattr(cfg.sim, "opening_margin")
    assert not hasattr(cfg.collision, "table") and not hasattr(cfg.sim, "table")
    # a config file that names an old key is told the new one
    for old, new in (("sim.table", "object.table"), ("collision.opening_margin", "gripper.opening_margin")):
        with pytest.raises(InputError, match=rf"unknown config key '{old}' \(now '{new}'\)"):
            config_from_dict(_nested(old, 0.01 if "margin" in old else True), "c.yaml")
    # a dataset file's stored config written before the merge reads, both spellings folded into one
    old = yaml.safe_load(Config().to_yaml())
    old["collision"].update(opening_margin=0.02, table=True)
    old["sim"].update(opening_margin=0.02, table=True)
    old["gripper"].pop("opening_margin")
    old["object"].pop("table")
    cfg = config_from_dict(old, "f.h5 (stored config)", stored=True)
    assert cfg.gripper.opening_margin == 0.02 and cfg.object.table is True
    old["sim"]["table"] = False  # ... where they agree
    with pytest.raises(InputError, match=r"'collision.table' \(True\) and 'sim.table' \(False\) differ; "
                                         r"they are one key now, 'object.table'"):
        config_from_dict(old, "f.h5 (stored config)", stored=True)


def test_run_config_objects_absent_is_none():
    from simgrasp.generate.spec import GraspNetEntry, MeshEntry

    for cls in (MeshEntry, GraspNetEntry):
        entry = cls()
        assert entry.mass is None and entry.density is None
    assert MeshEntry().friction is None and MeshEntry().grasps is None
    with pytest.raises(InputError, match=r"r.yaml: 'objects\[0\].mass' must be in \(0, 10000\] kg, got 0.0"):
        typed_from_mapping(MeshEntry, {"shipped": "box", "mass": 0}, "r.yaml", "objects[0]")
    fields = {f.name: f for f in dataclasses.fields(MeshEntry)}
    assert fields["mass"].metadata["gt"] == 0 and fields["mass"].metadata["unit"] == "kg"
