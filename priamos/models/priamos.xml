<mujoco model="priamos">
  <!--
    PRIAMOS: an omnidirectional (mecanum) mobile platform with a ring of 24 ultrasonic sensors.
    The robot alone; scenes include this file. Dimensions, mass and sensor placement are
    assumptions (no public source gives them): see README.md in this folder.
    Geoms of the robot all live in the one body `priamos`, so that the sonar can exclude the
    robot with MuJoCo's `bodyexclude` and never see itself.
  -->
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.008" integrator="implicitfast"/>

  <default>
    <default class="priamos">
      <joint damping="5" armature="0.1"/>
      <default class="visual">
        <geom type="box" contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom type="box" group="3" rgba="0.8 0.3 0.3 0.3" density="0" friction="0.6 0.005 0.0001"/>
      </default>
      <default class="wheel">
        <geom type="cylinder" size="0.075 0.035" contype="0" conaffinity="0" group="2" density="0"
              material="priamos_rubber" euler="1.5707963 0 0"/>
      </default>
      <default class="sonar">
        <site type="cylinder" size="0.022 0.006" group="4" material="priamos_sonar"/>
      </default>
      <default class="laser">
        <site type="box" size="0.04 0.05 0.04" group="4" material="priamos_laser"/>
      </default>
      <default class="base_servo">
        <!-- Position servos on the planar joints; `priamos.sim.base` moves the set-point along a
             minimum-jerk profile within each sample period, so the servo only tracks. -->
        <position kp="75000" dampratio="1" forcerange="-3000 3000"/>
        <default class="base_servo_yaw">
          <position kp="5300" dampratio="1" forcerange="-800 800"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <material name="priamos_hull" rgba="0.85 0.85 0.80 1"/>
    <material name="priamos_top" rgba="0.25 0.30 0.40 1"/>
    <material name="priamos_rubber" rgba="0.10 0.10 0.10 1"/>
    <material name="priamos_sonar" rgba="0.75 0.65 0.20 1"/>
    <material name="priamos_marker" rgba="0.90 0.20 0.10 1"/>
    <material name="priamos_laser" rgba="0.20 0.45 0.85 1"/>
  </asset>

  <worldbody>
    <body name="priamos" childclass="priamos">
      <joint name="joint_x" type="slide" axis="1 0 0"/>
      <joint name="joint_y" type="slide" axis="0 1 0"/>
      <joint name="joint_th" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0.30" mass="120" diaginertia="4.6 5.9 8.5"/>
      <camera name="priamos_chase" pos="-2.2 0 1.9" xyaxes="0 -1 0 0.6 0 0.8" mode="trackcom"/>

      <geom name="priamos_hull_collision" class="collision" size="0.35 0.30 0.215" pos="0 0 0.295"/>
      <geom name="priamos_hull_visual" class="visual" size="0.345 0.295 0.19" pos="0 0 0.27"
            material="priamos_hull"/>
      <geom name="priamos_top_visual" class="visual" size="0.35 0.30 0.03" pos="0 0 0.48"
            material="priamos_top"/>
      <geom name="priamos_heading_visual" class="visual" size="0.05 0.05 0.01" pos="0.25 0 0.52"
            material="priamos_marker"/>
      <geom name="wheel_fl_visual" class="wheel" pos="0.22 0.255 0.075"/>
      <geom name="wheel_fr_visual" class="wheel" pos="0.22 -0.255 0.075"/>
      <geom name="wheel_rl_visual" class="wheel" pos="-0.22 0.255 0.075"/>
      <geom name="wheel_rr_visual" class="wheel" pos="-0.22 -0.255 0.075"/>

      <!-- 24 sensors, one every 15 degrees counter-clockwise from the front (+x), on the hull. -->
      <site name="sonar_00" class="sonar" pos="0.3500 0.0000 0.40" zaxis="1.0000 0.0000 0"/>
      <site name="sonar_01" class="sonar" pos="0.3500 0.0938 0.40" zaxis="0.9659 0.2588 0"/>
      <site name="sonar_02" class="sonar" pos="0.3500 0.2021 0.40" zaxis="0.8660 0.5000 0"/>
      <site name="sonar_03" class="sonar" pos="0.3000 0.3000 0.40" zaxis="0.7071 0.7071 0"/>
      <site name="sonar_04" class="sonar" pos="0.1732 0.3000 0.40" zaxis="0.5000 0.8660 0"/>
      <site name="sonar_05" class="sonar" pos="0.0804 0.3000 0.40" zaxis="0.2588 0.9659 0"/>
      <site name="sonar_06" class="sonar" pos="0.0000 0.3000 0.40" zaxis="0.0000 1.0000 0"/>
      <site name="sonar_07" class="sonar" pos="-0.0804 0.3000 0.40" zaxis="-0.2588 0.9659 0"/>
      <site name="sonar_08" class="sonar" pos="-0.1732 0.3000 0.40" zaxis="-0.5000 0.8660 0"/>
      <site name="sonar_09" class="sonar" pos="-0.3000 0.3000 0.40" zaxis="-0.7071 0.7071 0"/>
      <site name="sonar_10" class="sonar" pos="-0.3500 0.2021 0.40" zaxis="-0.8660 0.5000 0"/>
      <site name="sonar_11" class="sonar" pos="-0.3500 0.0938 0.40" zaxis="-0.9659 0.2588 0"/>
      <site name="sonar_12" class="sonar" pos="-0.3500 0.0000 0.40" zaxis="-1.0000 0.0000 0"/>
      <site name="sonar_13" class="sonar" pos="-0.3500 -0.0938 0.40" zaxis="-0.9659 -0.2588 0"/>
      <site name="sonar_14" class="sonar" pos="-0.3500 -0.2021 0.40" zaxis="-0.8660 -0.5000 0"/>
      <site name="sonar_15" class="sonar" pos="-0.3000 -0.3000 0.40" zaxis="-0.7071 -0.7071 0"/>
      <site name="sonar_16" class="sonar" pos="-0.1732 -0.3000 0.40" zaxis="-0.5000 -0.8660 0"/>
      <site name="sonar_17" class="sonar" pos="-0.0804 -0.3000 0.40" zaxis="-0.2588 -0.9659 0"/>
      <site name="sonar_18" class="sonar" pos="0.0000 -0.3000 0.40" zaxis="0.0000 -1.0000 0"/>
      <site name="sonar_19" class="sonar" pos="0.0804 -0.3000 0.40" zaxis="0.2588 -0.9659 0"/>
      <site name="sonar_20" class="sonar" pos="0.1732 -0.3000 0.40" zaxis="0.5000 -0.8660 0"/>
      <site name="sonar_21" class="sonar" pos="0.3000 -0.3000 0.40" zaxis="0.7071 -0.7071 0"/>
      <site name="sonar_22" class="sonar" pos="0.3500 -0.2021 0.40" zaxis="0.8660 -0.5000 0"/>
      <site name="sonar_23" class="sonar" pos="0.3500 -0.0938 0.40" zaxis="0.9659 -0.2588 0"/>

      <!-- Two 2D laser scanners of the SICK LMS200 class, back to back (180 degrees each), their
           +x axis the middle of the scan and their scan plane 0.45 m above the floor, clear of
           the sonar ring and below the dock's 0.6 m blocks; sites only, so the physics does not change
           (priamos.sim.laser). -->
      <site name="laser_front" class="laser" pos="0.27 0 0.45" xyaxes="1 0 0 0 1 0"/>
      <site name="laser_rear" class="laser" pos="-0.27 0 0.45" xyaxes="-1 0 0 0 -1 0"/>
    </body>
  </worldbody>

  <actuator>
    <position name="act_x" class="base_servo" joint="joint_x"/>
    <position name="act_y" class="base_servo" joint="joint_y"/>
    <position name="act_th" class="base_servo_yaw" joint="joint_th"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0" ctrl="0 0 0"/>
  </keyframe>
</mujoco>
