<mujoco model="scene_t_corner">
  <!--
    The training corner (paper, Figure 8 left): a 1.8 m wide corridor running north (+y) that ends
    in a T-junction with a 1.8 m wide east-west corridor. The skill drives from the start region
    up the corridor and turns right (east) into the goal region.
  -->
  <include file="priamos.xml"/>
  <include file="operator.xml"/>

  <statistic center="0 3.5 0.5" extent="6"/>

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
    <geom name="floor" type="plane" size="8 8 0.1" pos="0 3 0" material="floor"/>
    <geom name="wall_corridor_west" class="wall" pos="-1.000 2.200 0.500" size="3.000 0.100 0.500" euler="0 0 1.5707963"/>
    <geom name="wall_corridor_east" class="wall" pos="1.000 2.200 0.500" size="3.000 0.100 0.500" euler="0 0 1.5707963"/>
    <geom name="wall_corridor_end" class="wall" pos="0.000 -0.600 0.500" size="1.100 0.100 0.500" euler="0 0 0.0000000"/>
    <geom name="wall_junction_north" class="wall" pos="0.000 6.900 0.500" size="4.700 0.100 0.500" euler="0 0 0.0000000"/>
    <geom name="wall_junction_sw" class="wall" pos="-2.800 4.900 0.500" size="1.900 0.100 0.500" euler="0 0 0.0000000"/>
    <geom name="wall_junction_se" class="wall" pos="2.800 4.900 0.500" size="1.900 0.100 0.500" euler="0 0 0.0000000"/>
    <geom name="wall_junction_west_end" class="wall" pos="-4.600 5.900 0.500" size="1.100 0.100 0.500" euler="0 0 1.5707963"/>
    <geom name="wall_junction_east_end" class="wall" pos="4.600 5.900 0.500" size="1.100 0.100 0.500" euler="0 0 1.5707963"/>
    <camera name="top" pos="0.00 3.50 11.00" xyaxes="1 0 0 0 1 0"/>
    <camera name="overview" pos="3.50 -2.50 7.70" mode="targetbody" target="priamos"/>
    <site name="start_region" class="region" pos="0 1.2 0.01" size="0.35 0.25 0.01" euler="0 0 1.5707963"/>
    <site name="waypoint_1" class="region" pos="0 5.9 0.01" size="0.1 0.1 0.01" rgba="0.9 0.8 0.2 0.3"/>
    <site name="goal_region" class="region" pos="3.0 5.9 0.01" size="0.4 0.35 0.01" rgba="0.9 0.3 0.2 0.3"/>
  </worldbody>
</mujoco>
