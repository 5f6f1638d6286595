<!-- One planar circular robot: slide x/y joints, velocity actuators with a speed
     limit. The builder adds one rangefinder site per ray and the sensors. The body
     geom has alpha 0 so that other robots' rangefinders see through it: obstacle
     rays only report obstacles and walls (the renderer restores the colour). -->
<mujoco model="robot">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="robot">
      <joint type="slide" damping="0" armature="0"/>
      <geom type="sphere" size="0.15" mass="2" rgba="0.12 0.42 0.9 0" contype="1" conaffinity="3"/>
      <site type="sphere" size="0.01" rgba="1 0.2 0.2 0" group="4"/>
    </default>
  </default>
  <worldbody>
    <body name="base" childclass="robot">
      <joint name="x" axis="1 0 0"/>
      <joint name="y" axis="0 1 0"/>
      <geom name="shell"/>
    </body>
  </worldbody>
  <actuator>
    <velocity name="vx" joint="x" kv="30" ctrlrange="-0.5 0.5"/>
    <velocity name="vy" joint="y" kv="30" ctrlrange="-0.5 0.5"/>
  </actuator>
</mujoco>
