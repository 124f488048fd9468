"""The dynamic double check in MuJoCo: CoACD hulls, the two-gripper scene, one trial, a run over a file.

- outcomes: the outcome codes of /pairs/sim/outcome (aliases of simgrasp.fileio.schema's Outcome; no MuJoCo)
- decomposition: convex_parts (CoACD, cached)
- scene: build_scene (mujoco.MjSpec)
- trial: run_trial, TrialResult, Trajectory: the named phases approach, close, load, ramp, shake, hold
- motion: the commanded motion (minimum jerk, the lift and shake, the load ramp)
- contact_table: ContactTable, one per check step (pads, support, forces)
- check_kernels: the check step's compiled loops (the contact table, the slip) and their warm-up
- classify: TrialMeasures, classify (the outcome rules, no MuJoCo)
- poses: pose and slip arithmetic
- agreement: Agreement, the analytic label against the outcome with every trial counted (no MuJoCo)
- checkpoint: finished trials saved beside the file while sim runs, merged by the next run after a kill
- run: simulate_file, run_sim, select_pairs (bounded by default), merge_trials (re-runs), sim_summary_lines

May import: simgrasp.errors, simgrasp.config, simgrasp.fileio, simgrasp.objects, simgrasp.grasps, simgrasp.gripper.
"""

DEFAULT_SELECT = "200"  # `simgrasp sim` without --select: a bounded, balanced, seeded sample (here, so --help is quick)
