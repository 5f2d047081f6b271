<!-- A hostile target: a box on two slide joints (x, y), each with a velocity actuator. -->
<mujoco model="target">
  <compiler angle="radian"/>
  <default>
    <default class="target">
      <joint type="slide" damping="0" armature="0.01"/>
      <velocity kv="400" ctrlrange="-20 20" forcerange="-2000 2000"/>
      <default class="visual">
        <geom type="box" contype="0" conaffinity="0" group="2" mass="0" rgba="0.85 0.1 0.1 1"/>
      </default>
      <default class="collision">
        <geom type="box" contype="0" conaffinity="0" group="3" mass="1"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="base" pos="0 0 0.06" childclass="target">
      <joint name="x" axis="1 0 0"/>
      <joint name="y" axis="0 1 0"/>
      <geom name="body_visual" class="visual" size="0.22 0.22 0.05"/>
      <geom name="body_collision" class="collision" size="0.15 0.15 0.05"/>
      <site name="marker" pos="0 0 0.06" size="0.04" rgba="0.9 0.9 0.9 1"/>
    </body>
  </worldbody>
  <actuator>
    <velocity name="vx" joint="x" class="target"/>
    <velocity name="vy" joint="y" class="target"/>
  </actuator>
</mujoco>
