<!-- Bar: a long cylinder lying on the table (paper Fig. 3). Built from MuJoCo primitives; the body frame sits on the table plane. -->
<mujoco model="bar">
  <asset>
    <material name="red" rgba="0.9 0.15 0.15 1"/>
    <material name="white" rgba="0.95 0.95 0.95 1"/>
  </asset>
  <default>
    <geom density="1000" friction="1.0 0.02 0.002" condim="4"/>
  </default>
  <worldbody>
    <body name="object">
      <geom name="bar" type="cylinder" size="0.02 0.14" pos="0 0 0.02" quat="0.7071068 0 0.7071068 0" material="red"/>
    </body>
  </worldbody>
</mujoco>
