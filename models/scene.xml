<!-- The arena: floor and lights (videos frame their own top-down camera). Robots and targets
     are attached at run time (mjtrack.sim.world), one copy per team member and target, with
     name prefixes. -->
<mujoco model="mjtrack scene">
  <!-- Bodies never touch and nothing is constrained: contact detection and the constraint
       solver are switched off so that a step is only the actuated slide dynamics. -->
  <option timestep="0.002" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable" constraint="disable"/>
  </option>
  <visual>
    <global offwidth="1920" offheight="1080"/>
    <quality shadowsize="2048" numslices="16" numstacks="8"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.92 0.92 0.9" rgb2="0.86 0.86 0.84"
             width="512" height="512" mark="edge" markrgb="0.75 0.75 0.75"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 30" dir="0 0 -1" directional="true" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
    <geom name="floor" type="plane" size="40 40 0.1" material="grid" contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
