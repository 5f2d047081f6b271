<!-- A planar ground robot: a puck on two slide joints (x, y), each with a velocity actuator. -->
<mujoco model="robot">
  <compiler angle="radian"/>
  <default>
    <default class="robot">
      <joint type="slide" damping="0" armature="0.01"/>
      <velocity kv="400" ctrlrange="-20 20" forcerange="-2000 2000"/>
      <default class="visual">
        <geom type="cylinder" contype="0" conaffinity="0" group="2" mass="0" rgba="0.08 0.08 0.08 1"/>
      </default>
      <default class="collision">
        <geom type="cylinder" contype="0" conaffinity="0" group="3" mass="1"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="base" pos="0 0 0.06" childclass="robot">
      <joint name="x" axis="1 0 0"/>
      <joint name="y" axis="0 1 0"/>
      <geom name="body_visual" class="visual" size="0.25 0.05"/>
      <geom name="body_collision" class="collision" size="0.18 0.05"/>
      <site name="sensor" pos="0 0 0.06" size="0.04" rgba="0.9 0.9 0.9 1"/>
    </body>
  </worldbody>
  <actuator>
    <velocity name="vx" joint="x" class="robot"/>
    <velocity name="vy" joint="y" class="robot"/>
  </actuator>
</mujoco>
