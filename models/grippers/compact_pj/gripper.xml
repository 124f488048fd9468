<!-- compact_pj: generated from gripper.yaml by `python -m simgrasp.gripper.mjcf compact_pj`; do not edit by hand. -->
<mujoco model="compact_pj">
  <compiler angle="radian" autolimits="true" />
  <default>
    <default class="compact_pj">
      <joint type="slide" damping="10" armature="0.01" range="0 0.05" solreflimit="0.005 1" solimplimit="0.95 0.99 0.001" />
      <position kp="4000" kv="20" ctrlrange="-0.1 0.1" forcerange="-60 60" />
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" rgba="0.25 0.25 0.28 1" />
      </default>
      <default class="collision">
        <geom group="3" />
        <default class="pad">
          <geom type="box" friction="0.35 0.005 0.0001" priority="1" condim="3" />
        </default>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="base" childclass="compact_pj">
      <inertial pos="0.02 0 0" mass="0.6" diaginertia="0.00097 0.000205 0.000925" />
      <geom name="palm_visual" class="visual" type="box" pos="0.02 0 0" size="0.02 0.065 0.025" />
      <geom name="palm" class="collision" type="box" pos="0.02 0 0" size="0.02 0.065 0.025" />
      <geom name="wrist_visual" class="visual" type="capsule" fromto="-0.04 0 0 -0.11 0 0" size="0.04" />
      <geom name="wrist" class="collision" type="capsule" fromto="-0.04 0 0 -0.11 0 0" size="0.04" />
      <site name="tcp" pos="0.1 0 0" size="0.004" rgba="1 0.3 0.3 1" group="4" />
      <body name="finger_1" pos="0.04 0 0">
        <inertial pos="0.03 -0.005 0" mass="0.04" diaginertia="1.66667e-06 1.33333e-05 1.23333e-05" />
        <joint name="finger_1" axis="0 -1 0" />
        <geom name="finger_1_visual" class="visual" type="box" pos="0.03 -0.005 0" size="0.03 0.005 0.01" />
        <geom name="finger_1_pad" class="pad" pos="0.03 -0.005 0" size="0.03 0.005 0.01" />
      </body>
      <body name="finger_2" pos="0.04 0 0">
        <inertial pos="0.03 0.005 0" mass="0.04" diaginertia="1.66667e-06 1.33333e-05 1.23333e-05" />
        <joint name="finger_2" axis="0 1 0" />
        <geom name="finger_2_visual" class="visual" type="box" pos="0.03 0.005 0" size="0.03 0.005 0.01" />
        <geom name="finger_2_pad" class="pad" pos="0.03 0.005 0" size="0.03 0.005 0.01" />
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="finger_1" body2="finger_2" />
  </contact>
  <tendon>
    <fixed name="opening">
      <joint joint="finger_1" coef="1" />
      <joint joint="finger_2" coef="1" />
    </fixed>
  </tendon>
  <equality>
    <joint name="coupling" joint1="finger_2" joint2="finger_1" polycoef="0 1 0 0 0" solref="0.004 1" solimp="0.999 0.9999 0.0001" />
  </equality>
  <actuator>
    <position name="squeeze" class="compact_pj" tendon="opening" />
  </actuator>
</mujoco>
