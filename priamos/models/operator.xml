<mujoco model="operator">
  <!--
    The person who drives PRIAMOS during a demonstration and walks beside it (the paper's
    Figure 3). A mocap body: `priamos.sim.operator` moves it to a body-frame offset of the robot
    at every control step. Its geoms make no contacts but the sonar sees them. When no operator
    is wanted it is parked below the floor, out of every sensor's plane.
  -->
  <default>
    <default class="operator">
      <geom contype="0" conaffinity="0" group="1" material="operator_cloth" density="0"/>
    </default>
  </default>

  <asset>
    <material name="operator_cloth" rgba="0.20 0.35 0.70 1"/>
    <material name="operator_skin" rgba="0.90 0.72 0.60 1"/>
  </asset>

  <worldbody>
    <body name="operator" mocap="true" pos="0 0 -10">
      <geom name="operator_leg_left" class="operator" type="capsule" size="0.08"
            fromto="0 0.1 0.08 0 0.1 0.85"/>
      <geom name="operator_leg_right" class="operator" type="capsule" size="0.08"
            fromto="0 -0.1 0.08 0 -0.1 0.85"/>
      <geom name="operator_torso" class="operator" type="capsule" size="0.18"
            fromto="0 0 1.0 0 0 1.45"/>
      <geom name="operator_head" class="operator" type="sphere" size="0.11" pos="0 0 1.75"
            material="operator_skin"/>
    </body>
  </worldbody>
</mujoco>
