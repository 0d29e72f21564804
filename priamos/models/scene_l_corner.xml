<mujoco model="scene_l_corner">
  <!--
    The unknown test corner (paper, Figure 8 right): a 1.6 m wide corridor running north (+y) that
    bends right (east) into a 1.6 m wide corridor, an L with no western branch. Narrower and
    shorter than the training T; the skill is tested here without having seen it.
  -->
  <include file="priamos.xml"/>
  <include file="operator.xml"/>

  <statistic center="1.5 3 0.5" extent="6"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="1280" offheight="960" azimuth="-90" elevation="-60"/>
  </visual>

  <default>
    <default class="wall">
      <geom type="box" material="wall" group="0"/>
    </default>
    <default class="region">
      <site type="box" group="5" rgba="0.2 0.8 0.2 0.25"/>
    </default>
  </default>

  <asset>
    <texture name="floor_grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.74 0.74 0.72"
             width="512" height="512" mark="edge" markrgb="0.6 0.6 0.6"/>
    <material name="floor" texture="floor_grid" texrepeat="1 1" texuniform="true"/>
    <material name="wall" rgba="0.62 0.55 0.48 1"/>
    <material name="dock" rgba="0.30 0.45 0.35 1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 8" dir="0 0 -1" directional="true" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="8 8 0.1" pos="1.5 3 0" material="floor"/>
    <geom name="wall_corridor_west" class="wall" pos="-0.900 2.750 0.500" size="3.450 0.100 0.500" euler="0 0 1.5707963"/>
    <geom name="wall_corridor_east" class="wall" pos="0.900 1.850 0.500" size="2.550 0.100 0.500" euler="0 0 1.5707963"/>
    <geom name="wall_corridor_end" class="wall" pos="0.000 -0.600 0.500" size="1.000 0.100 0.500" euler="0 0 0.0000000"/>
    <geom name="wall_bend_north" class="wall" pos="2.000 6.100 0.500" size="3.000 0.100 0.500" euler="0 0 0.0000000"/>
    <geom name="wall_bend_south" class="wall" pos="2.900 4.300 0.500" size="2.100 0.100 0.500" euler="0 0 0.0000000"/>
    <geom name="wall_bend_east_end" class="wall" pos="4.900 5.200 0.500" size="1.000 0.100 0.500" euler="0 0 1.5707963"/>
    <camera name="top" pos="1.80 3.00 11.00" xyaxes="1 0 0 0 1 0"/>
    <camera name="overview" pos="4.50 -2.50 7.70" mode="targetbody" target="priamos"/>
    <site name="start_region" class="region" pos="0 1.2 0.01" size="0.35 0.2 0.01" euler="0 0 1.5707963"/>
    <site name="waypoint_1" class="region" pos="0 5.2 0.01" size="0.1 0.1 0.01" rgba="0.9 0.8 0.2 0.3"/>
    <site name="goal_region" class="region" pos="3.2 5.2 0.01" size="0.4 0.3 0.01" rgba="0.9 0.3 0.2 0.3"/>
  </worldbody>
</mujoco>
