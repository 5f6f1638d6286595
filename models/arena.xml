<!-- The SOCS arena: floor, lights and cameras. The scene builder (socs_mj/world.py)
     sizes the floor, adds walls, obstacle prisms, the goal and depot markers, and
     attaches robots and particles. -->
<mujoco model="socs_arena">
  <compiler angle="radian" autolimits="true" fusestatic="true"/>
  <option timestep="0.01" integrator="implicitfast" gravity="0 0 0" cone="pyramidal" solver="CG"
          iterations="30" ls_iterations="10"/>
  <size memory="16M"/>  <!-- socs_mj.sim.scene sizes it for the scene -->
  <visual>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.6 0.6 0.6" specular="0 0 0"/>
    <quality shadowsize="0"/>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.93 0.93 0.9" rgb2="0.86 0.86 0.83"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="10 10" reflectance="0"/>
  </asset>
  <default>
    <geom condim="1" solref="0.01 1"/>
    <default class="wall">
      <geom type="box" rgba="0.45 0.45 0.5 1" contype="1" conaffinity="3"/>
    </default>
    <default class="obstacle">
      <geom type="mesh" rgba="0.3 0.32 0.38 1" contype="1" conaffinity="3"/>
    </default>
    <default class="marker">
      <geom contype="0" conaffinity="0" group="1"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 30" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="10 10 0.1" material="floor" contype="0" conaffinity="0"/>
    <camera name="top" pos="10 10 28" xyaxes="1 0 0 0 1 0" fovy="45"/>
  </worldbody>
</mujoco>
