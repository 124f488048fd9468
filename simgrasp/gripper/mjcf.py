"""The MuJoCo model of a gripper, generated from its YAML (`simgrasp.gripper.geometry`).

    python -m simgrasp.gripper.mjcf [NAME ...] [--check]

writes ``models/grippers/<NAME>/gripper.xml`` (with --check: exits 1 if the committed file is stale).

Layout, following MuJoCo Menagerie's conventions:
- a default class named after the model, with child classes ``visual`` (contype 0, conaffinity 0,
  group 2) and ``collision`` (group 3), and ``pad`` under ``collision`` for the finger boxes
  (friction, priority and condim from the YAML);
- body ``base`` at the palm's back face (the wrist flange), axes as the grasp frame (x approach,
  y closing, z = x × y): the palm box, the wrist capsule behind it, and the ``tcp`` site at the
  fingertip centre (the grasp point t of a depth-0 grasp; a grasp of depth d has t = tcp − d·x);
- bodies ``finger_1`` (−y, jaw 1) and ``finger_2`` (+y, jaw 2) on the palm's front face, each on a
  slide joint whose position q ∈ [0, max_opening/2] is the distance of its jaw face from the
  mid-plane, so the opening is q1 + q2; the two fingers do not collide with each other;
- the fingers are coupled as a rack and pinion couples them: a joint equality ``coupling`` keeps
  q2 = q1 (stiff: `COUPLING_SOLREF`, `COUPLING_SOLIMP`), so the jaws stay symmetric about the
  mid-plane whatever pushes on one of them;
- one squeeze actuator, ``squeeze``: a position servo (kp, kv) on the fixed tendon ``opening`` =
  q1 + q2, force range ±squeeze_force, control range [−max_opening, max_opening]. A tendon force
  −F puts −F on each finger joint, so each jaw presses with F; a target below the object's width
  by more than F/kp squeezes at exactly F. The joint limits are stiff (`LIMIT_SOLREF`, `LIMIT_SOLIMP`).

Attach copies into a scene with ``MjSpec.attach`` and a prefix (``left/``, ``right/``); the model
sets no global options, so the scene's own apply. Inertias are those of solid boxes: the palm's
dimensions with mass.base for ``base``, the finger's with mass.finger for each finger.
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Iterable, Sequence

from simgrasp.gripper.geometry import GripperGeometry, gripper_path, grippers_dir, load_gripper

# Stiff finger-joint limits: a full squeeze on nothing stops the fingers within a millimetre of
# closed instead of the default soft limit's centimetres (timeconst 5 ms needs timestep <= 2.5 ms).
LIMIT_SOLREF = "0.005 1"
LIMIT_SOLIMP = "0.95 0.99 0.001"
# The finger coupling q2 = q1: as stiff as the timestep allows (timeconst ≥ 2 timesteps at 2 ms), with
# impedance 0.999, so a 60 N difference between the jaws opens under 0.1 mm of asymmetry.
COUPLING_SOLREF = "0.004 1"
COUPLING_SOLIMP = "0.999 0.9999 0.0001"


def _fmt(*values: float) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def _box_inertia(mass: float, x: float, y: float, z: float) -> str:
    return _fmt(mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12)


def _el(parent: ET.Element, tag: str, **attrs: str) -> ET.Element:
    return ET.SubElement(parent, tag, {k.rstrip("_"): v for k, v in attrs.items()})


def gripper_mjcf(g: GripperGeometry) -> str:
    """The MJCF text for gripper g. Deterministic: the same YAML gives the same bytes."""
    f, p, w = g.fingers, g.palm, g.wrist
    half_open = 0.5 * g.max_opening
    root = ET.Element("mujoco", {"model": g.name})
    _el(root, "compiler", angle="radian", autolimits="true")

    defaults = _el(root, "default")
    main = _el(defaults, "default", class_=g.name)
    _el(main, "joint", type="slide", damping=_fmt(g.actuator.damping), armature=_fmt(g.actuator.armature),
        range=_fmt(0.0, half_open), solreflimit=LIMIT_SOLREF, solimplimit=LIMIT_SOLIMP)
    _el(main, "position", kp=_fmt(g.actuator.kp), kv=_fmt(g.actuator.kv),
        ctrlrange=_fmt(-g.max_opening, g.max_opening),
        forcerange=_fmt(-g.actuator.squeeze_force, g.actuator.squeeze_force))
    visual = _el(main, "default", class_="visual")
    _el(visual, "geom", contype="0", conaffinity="0", group="2", rgba="0.25 0.25 0.28 1")
    collision = _el(main, "default", class_="collision")
    _el(collision, "geom", group="3")
    pad = _el(collision, "default", class_="pad")
    _el(pad, "geom", type="box", friction=_fmt(*g.pads.friction), priority=str(g.pads.priority),
        condim=str(g.pads.condim))

    world = _el(root, "worldbody")
    base = _el(world, "body", name="base", childclass=g.name)
    _el(base, "inertial", pos=_fmt(0.5 * p.depth, 0, 0), mass=_fmt(g.mass.base),
        diaginertia=_box_inertia(g.mass.base, p.depth, p.width, p.height))
    palm = {"type": "box", "pos": _fmt(0.5 * p.depth, 0, 0), "size": _fmt(0.5 * p.depth, 0.5 * p.width, 0.5 * p.height)}
    wrist = {"type": "capsule", "fromto": _fmt(-w.radius, 0, 0, -(w.length - w.radius), 0, 0), "size": _fmt(w.radius)}
    _el(base, "geom", name="palm_visual", class_="visual", **palm)
    _el(base, "geom", name="palm", class_="collision", **palm)
    _el(base, "geom", name="wrist_visual", class_="visual", **wrist)
    _el(base, "geom", name="wrist", class_="collision", **wrist)
    _el(base, "site", name="tcp", pos=_fmt(p.depth + f.length, 0, 0), size="0.004", rgba="1 0.3 0.3 1", group="4")
    for name, side in (("finger_1", -1.0), ("finger_2", 1.0)):
        body = _el(base, "body", name=name, pos=_fmt(p.depth, 0, 0))
        centre = _fmt(0.5 * f.length, side * 0.5 * f.thickness, 0)
        _el(body, "inertial", pos=centre, mass=_fmt(g.mass.finger),
            diaginertia=_box_inertia(g.mass.finger, f.length, f.thickness, f.height))
        _el(body, "joint", name=name, axis=_fmt(0, side, 0))
        size = _fmt(0.5 * f.length, 0.5 * f.thickness, 0.5 * f.height)
        _el(body, "geom", name=f"{name}_visual", class_="visual", type="box", pos=centre, size=size)
        _el(body, "geom", name=f"{name}_pad", class_="pad", pos=centre, size=size)

    contact = _el(root, "contact")
    _el(contact, "exclude", body1="finger_1", body2="finger_2")
    tendon = _el(root, "tendon")
    opening = _el(tendon, "fixed", name="opening")
    for name in ("finger_1", "finger_2"):
        _el(opening, "joint", joint=name, coef="1")
    equality = _el(root, "equality")
    _el(equality, "joint", name="coupling", joint1="finger_2", joint2="finger_1", polycoef="0 1 0 0 0",
        solref=COUPLING_SOLREF, solimp=COUPLING_SOLIMP)
    actuators = _el(root, "actuator")
    _el(actuators, "position", name="squeeze", class_=g.name, tendon="opening")

    ET.indent(root, space="  ")
    header = (f"<!-- {g.name}: generated from gripper.yaml by `python -m simgrasp.gripper.mjcf {g.name}`;"
              " do not edit by hand. -->\n")
    return header + ET.tostring(root, encoding="unicode") + "\n"


def mjcf_path(g: GripperGeometry) -> Path:
    """Where the generated model lives: beside the gripper's YAML."""
    return Path(g.source).parent / "gripper.xml" if g.source else grippers_dir() / g.name / "gripper.xml"


def write_gripper_mjcf(g: GripperGeometry, path: str | Path | None = None) -> Path:
    out = Path(path) if path is not None else mjcf_path(g)
    out.write_text(gripper_mjcf(g))
    return out


def _names(given: Sequence[str]) -> Iterable[str]:
    if given:
        return given
    return sorted(d.name for d in grippers_dir().iterdir() if (d / "gripper.yaml").is_file())


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Generate gripper.xml from gripper.yaml")
    parser.add_argument("names", nargs="*", help="gripper names or YAML paths (default: every shipped gripper)")
    parser.add_argument("--check", action="store_true", help="only check that the committed files are current")
    args = parser.parse_args(argv)
    stale = 0
    for name in _names(args.names):
        g = load_gripper(gripper_path(name))
        path = mjcf_path(g)
        text = gripper_mjcf(g)
        if args.check:
            if not path.is_file() or path.read_text() != text:
                print(f"stale: {path}")
                stale += 1
        else:
            path.write_text(text)
            print(f"wrote {path}")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
