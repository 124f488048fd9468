# compact_pj: a compact parallel-jaw gripper, the single source of truth for its geometry.
#
# Everything simgrasp knows about the gripper comes from this file: the analytic collision checks
# (simgrasp.placement / simgrasp.collision) and the MuJoCo model gripper.xml beside it, which is
# generated from it (python -m simgrasp.gripper_mjcf compact_pj; a test fails if it is stale).
#
# Frame: the grasp frame of a GraspNet-1B row (origin t, columns of R): x is the approach direction
# (wrist toward the object), y the closing axis (jaw 1 at -y, jaw 2 at +y), z = x cross y.
# All lengths in m, masses in kg, forces in N. Every key is required; unknown keys are an error.

name: compact_pj

max_opening: 0.10        # largest distance between the two finger inner faces (config gripper.max_width must not exceed it)

fingers:                 # two identical box fingers; their inner faces are the jaw faces
  length: 0.06           # along x: from the palm's front face to the fingertip
  thickness: 0.01        # along y: jaw face to the finger's outer face
  height: 0.02           # along z: the finger's width across the closing plane (GraspNet's "height")

palm:                    # a box behind the fingers that carries them; the fingers slide along its front face
  width: 0.13            # along y; wider than the fully open fingers (max_opening + 2 x thickness = 0.12)
  depth: 0.04            # along x: front face (finger roots) to back face (the wrist flange)
  height: 0.05           # along z

wrist:                   # proxy for the wrist and the arm's last link, behind the palm
  shape: capsule         # the only shape supported: exact capsule-box and capsule-capsule tests
  length: 0.15           # along -x from the palm's back face, overall, end caps included
  radius: 0.04           # capsule radius

pads:                    # the finger boxes are the contact pads in MuJoCo (class "pad")
  friction: [0.35, 0.005, 0.0001]   # MuJoCo sliding, torsional, rolling; sliding = config object.friction by default
  priority: 1            # a pad's friction wins over the object's in MuJoCo's contact mixing
  condim: 3              # point contact with friction (sliding only): the model of the analytic check

mass:                    # for the MuJoCo model only
  base: 0.6              # palm and wrist proxy together
  finger: 0.04           # each finger

actuator:                # one squeeze actuator per gripper, for the MuJoCo model and the analytic force limit
                         # the two fingers are coupled (an equality keeps q1 = q2, as a rack and pinion does);
                         # the actuator drives the opening q1 + q2 (a fixed tendon), force range +-squeeze_force
  squeeze_force: 60.0    # N, F: each jaw presses with F when the gripper squeezes; the analytic check caps each
                         # jaw's normal force at F (force_closure.force_limit: normal), friction comes on top
  kp: 4000.0             # N/m, position gain on the opening; ctrl spans [-max_opening, max_opening], so a target
                         # below the object's width by more than squeeze_force / kp squeezes at exactly F
  kv: 20.0               # N s/m, velocity gain on the opening (the servo's damping)
  damping: 10.0          # N s/m, each finger joint's damping
  armature: 0.01         # kg, each finger joint's armature (reflected motor inertia)
