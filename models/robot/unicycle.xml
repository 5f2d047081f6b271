<!-- A differential-drive ground robot (MODEL.md §14) with the proportions of a Pioneer 3-DX:
     a chassis on two driven wheels and a rear caster, 9 kg, wheels 195 mm across on a 0.33 m
     axle. Each wheel has a motor on its hinge whose torque is limited by ctrlrange; the
     caster is a frictionless sphere. Its motion comes from the wheels' friction contacts with
     the floor: the chassis has no joint but its free joint. mjtrack.sim.platforms.unicycle sets the masses, sizes and limits of a scenario's
     robot on this file's spec before it is attached (these are the defaults). -->
<mujoco model="unicycle">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="unicycle">
      <geom contype="8" conaffinity="13" friction="1 0.005 0.0001" condim="3"/>
      <joint damping="0.02" armature="0.002"/>
      <motor ctrlrange="-0.75 0.75"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0"/>
      </default>
      <default class="collision">
        <geom group="3"/>
        <default class="wheel">
          <geom type="sphere" size="0.0975" contype="8" conaffinity="4"/>
        </default>
      </default>
    </default>
  </default>
  <worldbody>
    <!-- the base frame sits on the wheels' axle, its x axis the robot's heading -->
    <body name="base" pos="0 0 0.0975" childclass="unicycle">
      <freejoint name="root"/>
      <geom name="body_collision" class="collision" type="box" size="0.2275 0.19 0.07"
            pos="-0.05 0 0.045" mass="8"/>
      <geom name="caster" class="wheel" size="0.035" pos="-0.2 0 -0.0625" condim="1"
            priority="1" mass="0"/>
      <geom name="body_visual" class="visual" type="box" size="0.2 0.14 0.07" pos="-0.05 0 0.045"
            rgba="0.08 0.08 0.08 1"/>
      <geom name="nose" class="visual" type="box" size="0.035 0.09 0.012" pos="0.11 0 0.115"
            rgba="0.85 0.85 0.85 1"/>
      <site name="sensor" pos="0 0 0.14" size="0.04" rgba="0.9 0.9 0.9 1"/>
      <body name="left_wheel" pos="0 0.165 0">
        <joint name="left" type="hinge" axis="0 1 0"/>
        <geom name="left_wheel" class="wheel" mass="0.5"/>
        <geom class="visual" type="cylinder" size="0.0975 0.022" quat="0.7071068 0.7071068 0 0"
              rgba="0.25 0.25 0.25 1"/>
      </body>
      <body name="right_wheel" pos="0 -0.165 0">
        <joint name="right" type="hinge" axis="0 1 0"/>
        <geom name="right_wheel" class="wheel" mass="0.5"/>
        <geom class="visual" type="cylinder" size="0.0975 0.022" quat="0.7071068 0.7071068 0 0"
              rgba="0.25 0.25 0.25 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="left" joint="left" class="unicycle"/>
    <motor name="right" joint="right" class="unicycle"/>
  </actuator>
</mujoco>
