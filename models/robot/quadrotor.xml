<!-- A quadrotor (MODEL.md §14) with the mass, rotor layout and thrust of mujoco_menagerie's
     Skydio X2 (skydio_x2/x2.xml): a free body of 1.325 kg, four rotors 0.25 kg each at
     (±0.14, ±0.18) m, each a motor on its thrust site whose gear gives thrust along the body's
     z axis and the rotor's drag torque about it (0.0201 N·m per N, the sign its spin), thrust
     0–13 N per rotor. Its geometry is boxes and discs (the X2's mesh is not bundled). No
     joint but its free joint: it flies on its rotors' thrust against gravity.
     mjtrack.sim.platforms.quadrotor sets a scenario's mass, thrust and altitude on this
     file's spec before it is attached (these are the defaults). -->
<mujoco model="quadrotor">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="quadrotor">
      <geom contype="8" conaffinity="13" mass="0"/>
      <motor ctrlrange="0 13"/>
      <site group="5"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="collision">
        <geom group="3"/>
        <default class="rotor">
          <geom type="cylinder" size="0.13 0.01" mass="0.25"/>
        </default>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="base" pos="0 0 2.0" childclass="quadrotor">
      <freejoint name="root"/>
      <geom name="body_collision" class="collision" type="box" size="0.1 0.05 0.04" mass="0.325"/>
      <geom name="body_visual" class="visual" type="box" size="0.1 0.05 0.04"
            rgba="0.08 0.08 0.08 1"/>
      <geom class="visual" type="box" size="0.2276 0.012 0.008" pos="0 0 0.045"
            euler="0 0 0.9098" rgba="0.15 0.15 0.15 1"/>
      <geom class="visual" type="box" size="0.2276 0.012 0.008" pos="0 0 0.045"
            euler="0 0 -0.9098" rgba="0.15 0.15 0.15 1"/>
      <geom name="rotor1" class="rotor" pos="-0.14 -0.18 0.05"/>
      <geom name="rotor2" class="rotor" pos="-0.14 0.18 0.05"/>
      <geom name="rotor3" class="rotor" pos="0.14 0.18 0.05"/>
      <geom name="rotor4" class="rotor" pos="0.14 -0.18 0.05"/>
      <geom class="visual" type="cylinder" size="0.13 0.004" pos="-0.14 -0.18 0.05"
            rgba="0.6 0.6 0.62 0.9"/>
      <geom class="visual" type="cylinder" size="0.13 0.004" pos="-0.14 0.18 0.05"
            rgba="0.6 0.6 0.62 0.9"/>
      <geom class="visual" type="cylinder" size="0.13 0.004" pos="0.14 0.18 0.05"
            rgba="0.6 0.6 0.62 0.9"/>
      <geom class="visual" type="cylinder" size="0.13 0.004" pos="0.14 -0.18 0.05"
            rgba="0.6 0.6 0.62 0.9"/>
      <site name="sensor" pos="0.08 0 -0.06" size="0.03" rgba="0.9 0.9 0.9 1" group="2"/>
      <site name="thrust1" pos="-0.14 -0.18 0.05"/>
      <site name="thrust2" pos="-0.14 0.18 0.05"/>
      <site name="thrust3" pos="0.14 0.18 0.05"/>
      <site name="thrust4" pos="0.14 -0.18 0.05"/>
    </body>
  </worldbody>
  <actuator>
    <motor class="quadrotor" name="thrust1" site="thrust1" gear="0 0 1 0 0 -0.0201"/>
    <motor class="quadrotor" name="thrust2" site="thrust2" gear="0 0 1 0 0 0.0201"/>
    <motor class="quadrotor" name="thrust3" site="thrust3" gear="0 0 1 0 0 -0.0201"/>
    <motor class="quadrotor" name="thrust4" site="thrust4" gear="0 0 1 0 0 0.0201"/>
  </actuator>
</mujoco>
