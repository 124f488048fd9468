"""README holds what a user needs: it points at nothing outside the repository and its own-object
commands run as written; the configuration page (docs/configuration.md) names every key."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import h5py
import numpy as np
import trimesh

from simgrasp.cli import main
from simgrasp.config import Config, flatten

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
CONFIGURATION = (ROOT / "docs" / "configuration.md").read_text()


def test_readme_links_no_file_outside_the_repository():
    assert "../" not in README
    for target in re.findall(r"\]\(([^)]+)\)", README):  # markdown links
        if re.match(r"[a-z]+://|#|mailto:", target):
            continue
        path = (ROOT / target.split("#")[0]).resolve()
        assert path.is_relative_to(ROOT) and path.exists(), target
    written = {"report.md"}  # files simgrasp writes (`report --format md`), not documents to read
    for name in set(re.findall(r"[\w./-]+\.md\b", README)) - written:  # documents named in the text
        assert (ROOT / name).is_file() or any(ROOT.rglob(Path(name).name)), name
    for path in set(re.findall(r"`((?:simgrasp|scripts|tests|configs)/[\w./-]*[\w/])`", README)):
        if not path.startswith("simgrasp/_data"):  # the wheel's copy of models/ and configs/, made at build time
            assert (ROOT / path).exists(), path


def own_object_commands() -> list[str]:
    """The shell commands of README's "For your own object" block, in order."""
    section = README[README.index("### For your own object"):]
    block = section[section.index("```") + 3:]
    return [line.strip() for line in block[: block.index("```")].strip().splitlines()]


def test_readme_own_object_commands_run_as_written(tmp_path, monkeypatch, capsys):
    commands = own_object_commands()
    assert [shlex.split(c)[1] for c in commands] == ["sample", "pairs", "sim"]
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))  # the default caches go here, not to the real home
    trimesh.creation.cylinder(radius=0.03, height=0.08, sections=24).export(tmp_path / "mug.obj")
    for command in commands:
        argv = shlex.split(command)
        assert argv[0] == "simgrasp"
        assert main(argv[1:]) == 0, command
    out = capsys.readouterr().out
    assert "trials to run" in out and "agreement" in out
    with h5py.File(tmp_path / "mug.h5") as h5:
        selected = int(shlex.split(commands[2])[shlex.split(commands[2]).index("--select") + 1])
        assert np.count_nonzero(h5["pairs/sim/outcome"][()] != -1) == min(selected, len(h5["pairs/index"]))


def documented_config_keys() -> set[str]:
    """The dotted keys the configuration tables of docs/configuration.md name (every table headed
    `| key | default | meaning |`); a row's bare names take the section of its first."""
    keys: set[str] = set()
    header = "| key | default | meaning |"
    assert header in CONFIGURATION
    for part in CONFIGURATION.split(header)[1:]:
        for row in part.split("\n\n", 1)[0].strip().splitlines()[1:]:  # below the |---| row
            section = ""
            for name in re.findall(r"`([\w.*]+)`", row.split("|")[1]):
                if "." in name:
                    section, _, name = name.partition(".")
                keys.add(f"{section}.{name}" if section else name)
    return keys


def test_configuration_page_names_every_key():
    named = documented_config_keys()
    missing = [key for key in flatten(Config().to_dict())
               if key not in named and f"{key.partition('.')[0]}.*" not in named]
    assert missing == []
    unknown = [key for key in named if not key.endswith(".*") and key not in flatten(Config().to_dict())]
    assert unknown == []
