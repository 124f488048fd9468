# simgrasp default configuration. Every key is optional; a missing key takes the value shown here.
# Units are SI (m, kg, N, s). Unknown keys are an error.
# Generated from the fields of simgrasp/config.py by `python -m simgrasp.config --yaml`: edit them, not this file.

seed: 0                      # seeds every random choice (demo grasps, sim negatives); same seed, same results

object:                      # The object: its mass, its friction, its mesh checks and what it rests on.
  density: 500.0             # kg/m^3, mass = density x volume when no mass is given (--mass, a run config's mass)
  friction: 0.35             # Coulomb friction coefficient mu at the jaw contacts (0.3-0.4 typical for rubber pads);
                             # a shipped object's own unless the config sets it
  repair: false              # merge vertices, fill holes and fix the winding before refusing a non-watertight mesh
  gravity: [0.0, 0.0, -1.0]  # a lone object: the direction of gravity in the object frame (a scene's objects take the
                             # table's -z); must not be zero
  table: false               # a lone object rests on a table plane under it along gravity: the collision checks test
                             # every gripper against it and the simulator carries the object on it (1 g while the
                             # grippers close, otherwise 0 g until the load); a scene's table (GraspNet-1B frames,
                             # composed scenes) is always checked

sdf:                         # The signed distance field of the object's mesh (simgrasp.objects.sdf).
  spacing: 0.002             # m, grid node spacing (the resolution)
  padding: 0.02              # m, grid margin around the mesh bounds
  cache_dir: ~/.cache/simgrasp/sdf  # on-disk cache of SDF grids (keyed by mesh content and resolution) and of the
                                    # checked meshes that sample and pairs load (keyed by the file's bytes); ""
                                    # disables it

nms:                         # Non-maximum suppression of the grasps: a grasp close to a better one in both is
                             # dropped.
  translation: 0.03          # m, grasps closer than this ...
  rotation_deg: 30.0         # degrees, ... and within this rotation angle of a better grasp are suppressed

pairing:                     # Forming the pairs of two grasps and pruning them by distance (simgrasp.grasps.pairing).
  d_c2c_min: 0.06            # m, keep pairs with d_c2c > d_c2c_min
  d_c2c_fallback: 0.045      # m, used instead when no pair passes d_c2c_min
  d_w2w_min: 0.1             # m, keep pairs whose wrist points are farther apart than this
  alpha: 0.05                # m, weight of the closing-axis term: d_c2c = |t1 - t2| + alpha (2/pi) acos(|y1 . y2|)
  d_approach: 0.1            # m, wrist point = t - d_approach x approach
  chunk_rows: 256            # grasps per row block when forming pairs; bounds memory at chunk_rows x N
  distance_pruning: true     # false: skip the d_c2c / d_w2w thresholds, every pair goes on to the collision checks

contacts:                    # Where each jaw touches the object (simgrasp.forceclosure.contacts); docs/pipeline.md.
  tolerance: 0.0001          # m, bisection refines each zero crossing to this
  step_fraction: 0.5         # march step along each line, as a fraction of sdf.spacing
  jaw: pad                   # pad: the finger's flat jaw face (length x height) closes on the object and touches
                             # where both jaws press a common patch; line: the jaw line only (a point finger)
  pad_spacing: 0.002         # m, spacing of the parallel lines that cover the jaw face
  pad_tolerance: 0.0005      # m, crossings this close to the first touch of both jaws form the contact patch
  max_lag: 0.003             # m, a grasp whose jaws meet the common patch this far after one of them first touches
                             # elsewhere would push or turn the object while closing: unbalanced, no contacts
  max_offset: 0.015          # m, a jaw that first touches the object farther than this from the patch both jaws press
                             # (in the jaw's plane) presses there, on another feature: elsewhere, no contacts; the
                             # simulator's sim.patch_tolerance, beyond which a pad is displaced
  normals: rigid             # rigid: the normal of the body that is smooth where the two touch: the jaw face's where
                             # the object meets it inside its rim (a tangent point, or an edge, corner or rib of the
                             # object), the mesh normal where the face's rim meets a surface that rises past it (a
                             # tapered face pushes back along it); mesh: the closest triangle facing the jaw, smoothed
                             # over its neighbours, everywhere; pad: the jaw face's normal (a flat jaw presses along
                             # it once the object seats); seat: that where the object can seat on the jaw, else the
                             # mesh normal; sdf: -grad(phi) (bent on thin walls); pad and seat need jaw: pad (with
                             # jaw: line, a point finger, rigid is mesh)
  feature_angle_deg: 30.0    # degrees, mesh, seat and rigid normals: neighbouring faces that turn less than this are
                             # smoothed together
  seat_angle_deg: 5.0        # degrees, seat and rigid normals: a surface turned less than this against the jaw seats
                             # flat on it (seat: within seat_depth of the first touch; rigid: past the face's rim);
                             # else the contact keeps its own normal (a tilted flat face on the jaw's edge)
  seat_depth: 0.01           # m, seat normals: the depth below the first touch that seat_angle_deg looks at
  seat_turn_deg: 10.0        # degrees, pad model: squeezed between the two jaws, the object turns up to this to lie
                             # flush with them, and the patch is taken there (0: where the jaws first touch); the same
                             # turn as sim.push_rotation_deg, beyond which a trial counts as pushed

force_closure:               # The analytic check: does the pair's four contacts hold k times the object's weight
                             # (docs/force-closure.md).
  k: 10.0                    # weights, the load is k x the object's weight, along gravity
  g: 9.81                    # m/s^2, gravity's magnitude
  fmax: null                 # N, the force limit F; null: the gripper's squeeze force (actuator.squeeze_force, 60 N
                             # for compact_pj)
  force_limit: gripper       # gripper: each gripper's two jaws' normal forces together at most 2F, friction on top
                             # (|f_t| <= mu f_n): coupled fingers squeezed with F, as the simulated gripper's; normal:
                             # each jaw's normal force at most F; norm: each contact force's norm at most F
  eps: 1.0e-05               # a pair passes when min |G f + w_ext| < eps
  rank_tol: 1.0e-06          # rank(G) = 6 needs every singular value > rank_tol x the largest
  solver: fast               # fast: the batched certified first-order solver (numba); reference: cvxpy + Clarabel
  quality: true              # also compute k*, the largest multiple of the weight the pair holds
  max_iter: 3000             # fast: iterations per pair before an undecided pair goes to the reference solver
  quality_rtol: 0.001        # fast: k* is bracketed to this relative width (the midpoint is stored)
  threads: 0                 # fast: compiled threads; 0 uses every core

gripper:                     # The parallel-jaw gripper (simgrasp.gripper): its model and how far it opens.
  max_width: 0.1             # m, the maximum jaw opening; wider grasps are rejected as bad input; at most the model's
                             # max_opening
  opening_margin: 0.01       # m, each gripper is placed open at width + opening_margin (capped at its max_opening):
                             # where the collision checks put it and where the simulated gripper starts
  model: compact_pj          # gripper definition: a name in models/grippers/ or a path to a gripper.yaml

collision:                   # Exact checks after distance pruning (simgrasp.collision.rules); docs/gripper.md.
  enabled: true              # false: skip them all, every distance-pruned pair goes on to the contacts
  penetration_tolerance: 0.0005  # m, a part may sink this deep into the object, the table or a neighbour (the
                                 # simulator's hulls lie within ~1 mm of the mesh: a deeper graze is a collision
                                 # there)
  clearance: 0.0             # m, two grippers of a pair must stay this far apart (0: they may touch)
  approach_distance: 0.1     # m, the gripper's straight path back along -x over this distance must be free too
  approach_clearance: 0.001  # m, ... and, but for its last approach_arrival, clear the object and the neighbours by
                             # this much: a graze at approach speed knocks a free object away (the simulator's hulls
                             # lie within ~1 mm of the mesh); 0: only penetration_tolerance
  approach_arrival: 0.003    # m, the last stretch of the approach, slow in arriving, held to penetration_tolerance
                             # alone

sampler:                     # The built-in antipodal grasp sampler (simgrasp.sampler) for meshes without labels; its
                             # grasps pass the collision rules with the configured gripper.
  grasps: 500                # grasps per object after NMS: the best by score (1.1 - mu_min, GraspNet's score)
  surface_samples: 1000      # area-weighted surface points per sampling round
  max_rounds: 10             # rounds of sampling before settling for fewer than `grasps`
  approach_angles: 12        # approach directions swept about each closing axis (evenly spaced, random phase)
  axis_jitter_deg: 10.0      # degrees, closing directions are drawn in this cone about the inward normal (0: along
                             # it)
  width_margin: 0.01         # m, jaw opening = contact distance + width_margin (jaws start margin/2 off the surface)
  depth: 0.02                # m, fingertips reach this far beyond the grasp centre along the approach
  contact_match: 0.001       # m, the SDF jaw contacts must lie within this of the ray-cast contacts

coacd:                       # Convex decomposition of the object for the simulator (simgrasp.sim.decomposition).
                             # Below CoACD's bounds here it hangs (resolution, mcts_iterations), aborts the process
                             # (preprocess_resolution) or cannot form a hull (max_ch_vertex); CoACD documents
                             # resolution 1e3-1e4, preprocess_resolution 20-100, mcts_iterations 60-2000.
  threshold: 0.03            # CoACD concavity threshold; lower gives more, tighter hulls (mug: within 0.9 mm)
  max_convex_hull: 64        # at most this many hulls
  preprocess_mode: auto      # CoACD's manifold preprocessing
  preprocess_resolution: 30  # voxel resolution of that preprocessing
  resolution: 1000           # surface samples per hull for the concavity metric
  mcts_iterations: 60        # Monte-Carlo tree-search iterations per cut
  max_ch_vertex: 128         # vertices per hull at most
  seed: 0                    # CoACD's own random seed
  cache_dir: ~/.cache/simgrasp/coacd  # on-disk cache keyed by mesh content and these parameters; "" disables it

sim:                         # The dynamic double check in MuJoCo (simgrasp.sim.scene, simgrasp.sim.trial);
                             # docs/simulation.md.
  timestep: 0.002            # s, the simulator's time step
  integrator: implicitfast   # MuJoCo's integrator
  iterations: 50             # constraint solver iterations
  impratio: 10.0             # frictional-to-normal impedance ratio of the elliptic cones (slip less with > 1)
  contact_solref: [0.005, 1.0]  # contact time constant (s) and damping ratio, object and pads
  backoff: 0.05              # m, each gripper starts open (gripper.opening_margin) and backed off this far along
                             # -approach
  approach_time: 0.15        # s, the approach from the backed-off start to the grasp
  close_speed: 0.05          # m/s, each jaw's speed while closing, until both of a gripper's pads touch (no impact)
  squeeze_time: 0.1          # s, then the squeeze force rises smoothly to F (the actuator's limit) in this time
  squeeze_settle: 0.05       # s, closing ends once all four pads press at F and the fingers are still this long
  close_time: 0.6            # s, at most, for the whole closing
  settle_time: 0.1           # s, after gravity becomes 1 g, before the lift (and from the ramp back to k before the
                             # shake)
  gravity_scale: 10.0        # g, the label's load where the trial is given none (sim takes force_closure.k)
  lift_height: 0.1           # m, how far the grippers lift the object
  lift_time: 0.3             # s, the lift's duration
  shake_translation: 0.02    # m, one minimum-jerk period (0, +A, -A, 0) along each of x, y, z in turn ...
  shake_rotation_deg: 15.0   # degrees, ... and at the same time about it, through the grasp midpoint
  shake_frequency: 3.25      # Hz, so the shake lasts 3 / shake_frequency s; peaks 2 g and 256 rad/s^2 commanded
  hold_time: 0.3             # s, the still hold at the end
  ramp_time: 1.0             # s, after the lift the load rises geometrically from 1 to ramp_max weights in this time
  ramp_max: 60.0             # weights, where the ramp ends; k_sim, the load at which the grasp let go, is ramp_max
                             # where it never did
  dwell_time: 0.2            # s, on its way the ramp holds the label's load k this long: a grasp that lets go
                             # meanwhile did not hold k (k_sim = k, dropped); 0: no pause
  patch_tolerance: 0.015     # m, "displaced": once squeezed, a pad presses this far from its analytic contact patch
                             # (in the jaw plane; three quarters of the pad height: on another feature;
                             # contacts.max_offset, where the analysis foresees it)
  push_translation: 0.01     # m, "pushed": closing moved the object more than this (or turned it past
                             # push_rotation_deg) and left a pad this far from its analytic patch ...
  push_rotation_deg: 10.0    # degrees, ... or turned the load's direction in the object frame more than this
  slip_translation: 0.005    # m, the grasp let go (ends the ramp: k_sim): a gripper's analytic contact point or the
                             # object's centre of mass moved this far in that gripper's frame ...
  slip_grippers: both        # ... relative to both grippers (the pair gave way, the load k* measures) or to either
                             # one (the first gripper to slip, while the other may still hold the object) ...
  slip_rotation_deg: 15.0    # degrees, ... or the object turned this far relative to a gripper (or a gripper lost all
                             # pad contact); "dropped": it let go before it had held the label's load k for dwell_time
                             # (k_sim <= k)
  support_fraction: 0.1      # "supported": palm, wrist or fingertips carried more than this share of the load (up to
                             # k)
  scene_context: target      # a composed scene's object: target (its pairs run with the target alone) or neighbours
                             # (in its scene: the table and the other objects at their settled poses, 1 g from the
                             # start); files without a stored /scene (lone objects, GraspNet-1B frames) always run the
                             # target alone; neighbours needs collision.enabled: true (the grasps pruned against the
                             # scene)
  knock_translation: 0.01    # m, "knocked": a neighbour that a gripper touched moved this far from its settled pose
                             # ...
  knock_rotation_deg: 15.0   # degrees, ... or turned this far (neighbours only)
  record_rate: 50.0          # Hz, trajectory samples kept per trial with --record
  negatives: equal           # default selection: every passing pair plus as many failing ones (equal) or none
  workers: 0                 # trial processes; 0 uses every core
