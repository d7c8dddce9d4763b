<!-- T-shape: a cross bar on a stem, two boxes (paper Fig. 3). Built from MuJoCo primitives; the body frame sits on the table plane. -->
<mujoco model="t_shape">
  <asset>
    <material name="red" rgba="0.9 0.15 0.15 1"/>
    <material name="white" rgba="0.92 0.92 0.92 1"/>
  </asset>
  <default>
    <geom density="1000" friction="1.0 0.02 0.002" condim="4"/>
  </default>
  <worldbody>
    <body name="object">
      <geom name="cross_bar" type="box" size="0.075 0.015 0.0125" pos="0 0.06 0.0125" material="white"/>
      <geom name="stem" type="box" size="0.015 0.0675 0.0125" pos="0 -0.0225 0.0125" material="white"/>
    </body>
  </worldbody>
</mujoco>
