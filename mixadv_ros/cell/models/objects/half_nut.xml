<!-- Half nut: half of an octagonal ring with a straight handle (paper Fig. 3). Built from MuJoCo primitives; the body frame sits on the table plane. -->
<mujoco model="half_nut">
  <asset>
    <material name="red" rgba="0.9 0.15 0.15 1"/>
    <material name="white" rgba="0.95 0.95 0.95 1"/>
  </asset>
  <default>
    <geom density="1000" friction="1.0 0.02 0.002" condim="4"/>
  </default>
  <worldbody>
    <body name="object">
      <geom name="ring_0" type="box" size="0.0100 0.0226 0.0125" pos="-0.0450 0.0000 0.0125" quat="-1.732051e-07 0 0 1" material="red"/>
      <geom name="ring_1" type="box" size="0.0100 0.0226 0.0125" pos="-0.0318 -0.0318 0.0125" quat="-0.3826835 0 0 0.9238795" material="red"/>
      <geom name="ring_2" type="box" size="0.0100 0.0226 0.0125" pos="-0.0000 -0.0450 0.0125" quat="-0.7071068 0 0 0.7071068" material="red"/>
      <geom name="ring_3" type="box" size="0.0100 0.0226 0.0125" pos="0.0318 -0.0318 0.0125" quat="-0.9238795 0 0 0.3826835" material="red"/>
      <geom name="ring_4" type="box" size="0.0100 0.0226 0.0125" pos="0.0450 0.0000 0.0125" quat="1 0 0 0" material="red"/>
      <geom name="handle" type="box" size="0.045 0.014 0.0125" pos="-0.098 0 0.0125" material="red"/>
    </body>
  </worldbody>
</mujoco>
