<!-- Bottle lying on its side, neck towards +y (paper Fig. 3). Built from MuJoCo primitives; the body frame sits on the table plane. -->
<mujoco model="bottle">
  <asset>
    <material name="red" rgba="0.9 0.15 0.15 1"/>
    <material name="white" rgba="0.95 0.95 0.95 1"/>
  </asset>
  <default>
    <geom density="500" friction="1.0 0.02 0.002" condim="4"/>
  </default>
  <worldbody>
    <body name="object">
      <geom name="body" type="cylinder" size="0.033 0.06" pos="0 0 0.033" quat="0.7071068 0.7071068 0 0" material="white"/>
      <geom name="shoulder" type="cylinder" size="0.024 0.015" pos="0 0.074 0.033" quat="0.7071068 0.7071068 0 0" material="white"/>
      <geom name="neck" type="cylinder" size="0.013 0.025" pos="0 0.11 0.033" quat="0.7071068 0.7071068 0 0" material="white"/>
    </body>
  </worldbody>
</mujoco>
