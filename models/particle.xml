<!-- One planar particle: slide x/y joints with damping, so a constant applied force
     b*v drives it at velocity v (how the PSO motion steers it). Collides with
     robots, walls and obstacles (contype 2 / conaffinity 1), not with other
     particles: particle spacing is kept by behaviour. Alpha 0 keeps it out of the
     obstacle rangefinders. -->
<mujoco model="particle">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="particle">
      <joint type="slide" damping="0.5" armature="0"/>
      <geom type="sphere" size="0.06" mass="0.05" rgba="0.95 0.55 0.1 0" contype="2" conaffinity="1"/>
    </default>
  </default>
  <worldbody>
    <body name="base" childclass="particle">
      <joint name="x" axis="1 0 0"/>
      <joint name="y" axis="0 1 0"/>
      <geom name="shell"/>
    </body>
  </worldbody>
</mujoco>
