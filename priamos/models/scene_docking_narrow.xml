<mujoco model="scene_docking_narrow">
  <!--
    Docking (paper, Figure 9), the first dock: a 6 m x 6 m room with a docking station against the
    north wall, a bay 0.84 m wide and 0.6 m deep between two blocks, closed by a charging plate.
    The robot must enter the bay facing north and stop centred, close to the plate, within a few
    centimetres. At the goal the robot (0.60 m wide, 0.70 m long) has 0.12 m each side and 0.13 m
    to the plate: its side and front sensors read inside the sonar's 0.15 m blind zone there.
    Kept loadable as `docking` with task_kwargs={"bay": "narrow"}; scene_docking.xml is the default.
  -->
  <include file="priamos.xml"/>
  <include file="operator.xml"/>

  <statistic center="0 0 0.5" extent="5"/>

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
    <geom name="floor" type="plane" size="5 5 0.1" material="floor"/>
    <geom name="wall_north" class="wall" pos="0.000 3.100 0.500" size="3.200 0.100 0.500" euler="0 0 0.0000000"/>
    <geom name="wall_south" class="wall" pos="0.000 -3.100 0.500" size="3.200 0.100 0.500" euler="0 0 0.0000000"/>
    <geom name="wall_west" class="wall" pos="-3.100 0.000 0.500" size="3.200 0.100 0.500" euler="0 0 1.5707963"/>
    <geom name="wall_east" class="wall" pos="3.100 0.000 0.500" size="3.200 0.100 0.500" euler="0 0 1.5707963"/>
    <body name="dock" pos="0 2.4 0">
      <geom name="dock_block_west" class="wall" material="dock" pos="-0.57 0 0.3" size="0.15 0.3 0.3"/>
      <geom name="dock_block_east" class="wall" material="dock" pos="0.57 0 0.3" size="0.15 0.3 0.3"/>
      <geom name="dock_plate" class="wall" material="dock" pos="0 0.45 0.3" size="0.72 0.15 0.3"/>
    </body>
    <camera name="top" pos="0.00 0.00 9.00" xyaxes="1 0 0 0 1 0"/>
    <camera name="overview" pos="2.50 -3.50 6.30" mode="targetbody" target="priamos"/>
    <!-- Where a person puts the robot when told to start at the mark: the corners' placement
         spread (0.5 m across, 0.7 m along the way to the goal, about the robot's footprint).
         start_region_wide is the room's whole south half, for measuring how far a skill from
         few demonstrations generalises (task_kwargs={"wide_start": True}). -->
    <site name="start_region" class="region" pos="0 -1.6 0.01" size="0.35 0.25 0.01" euler="0 0 1.5707963"/>
    <site name="start_region_wide" class="region" pos="0 -1.6 0.01" size="0.6 1.2 0.01" euler="0 0 1.5707963" rgba="0.3 0.6 0.9 0.15"/>
    <site name="waypoint_1" class="region" pos="0 1.1 0.01" size="0.1 0.1 0.01" euler="0 0 1.5707963" rgba="0.9 0.8 0.2 0.3"/>
    <site name="goal_region" class="region" pos="0 2.22 0.01" size="0.05 0.05 0.01" euler="0 0 1.5707963" rgba="0.9 0.3 0.2 0.3"/>
  </worldbody>
</mujoco>
