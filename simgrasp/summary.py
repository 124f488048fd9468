"""The run summary that `simgrasp pairs` and `simgrasp demo` print: the funnel and the force-closure counts."""

from __future__ import annotations

from pathlib import Path

from simgrasp.pipeline import PairsResult

COLLISION_RULES = ("object", "empty", "table", "scene", "approach")


def funnel_lines(s: dict[str, int]) -> list[str]:
    """The pair funnel: the pairs formed, kept by the distance rules, kept by the collision rules;
    then the pairs each rule removed."""
    collision = s.get("collision_enabled", 0)
    after = s.get("pairs_after_collision", s["pairs_after_distance"])
    lines = [f"pairs formed {s['pairs_formed']} -> kept by distance {s['pairs_after_distance']} -> "
             f"kept by collision {after if collision else '(checks off)'}",
             f"  removed by distance: d_c2c {s['pruned_d_c2c']}, d_w2w {s['pruned_d_w2w']}"
             f"{' (fallback threshold)' if s['used_fallback_threshold'] else ''}"]
    if collision:
        rules = ", ".join(f"{r} {s[f'pruned_collision_{r}']}" for r in COLLISION_RULES)
        lines.append(f"  removed by collision: {rules}, gripper-gripper {s['pruned_collision_gripper_gripper']} "
                     f"pairs; {s['collision_failed_grasps']} of {s['grasps_after_nms']} grasps rejected")
    return lines


def format_mass(kg: float) -> str:
    """'0.253 kg', '0.0442 kg', '2.5e-05 kg': four significant digits, whatever the size."""
    return f"{kg:.4g} kg"


def print_summary(result: PairsResult, out: Path) -> None:
    s = result.stats
    print(f"object {result.obj.name}: mass {format_mass(result.obj.mass)}, friction {result.obj.friction}")
    print(f"  grasps in {s['grasps_in']} -> after NMS {s['grasps_after_nms']}")
    for line in funnel_lines(s):
        print(f"  {line}")
    print(f"  contact failures: {s['contact_failed_grasps']} grasps, {s['pruned_contact']} pairs dropped")
    print(f"  force closure: {s['fc_input']} pairs, {s['fc_passed']} passed, "
          f"{s['fc_rank_deficient']} rank-deficient, {s['fc_solver_failed']} solver failures")
    stages = ", ".join(f"{k} {v:.2f}s" for k, v in result.timings.items())
    print(f"  time: {stages}")
    print(f"wrote {out}")
