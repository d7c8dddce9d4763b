<!--
  The robot cell without an object: table, a parallel-jaw gripper on a floating
  x / y / z / yaw base, a top-down RGB camera and lights.

  World frame: the table surface is the plane z = 0, the camera looks straight down
  from (0, 0, camera height) with image right = +x and image up = +y.
  The gripper's frame origin ("hand") is the grasp centre: midway between the finger
  pads at the height of the pad tips. The fingers close along the hand's local x axis.

  Geom groups: 0 table and objects (seen by the state camera), 3 gripper (hidden from
  the state camera so that it does not occlude the object; shown in debug renders).
  The object body is attached by mixadv_ros.cell.scene at run time.
-->
<mujoco model="mixadv_cell">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <visual>
    <global offwidth="640" offheight="640"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
  </visual>

  <default>
    <default class="gripper">
      <geom group="3" contype="1" conaffinity="1" rgba="0.25 0.25 0.3 1"/>
      <default class="pad">
        <geom type="box" size="0.005 0.015 0.025" pos="0 0 0.025" friction="1.0 0.02 0.002"
              condim="4" solref="0.004 1" solimp="0.95 0.99 0.001" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="table" rgba="0.6 1.0 0.6 1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true" diffuse="0.4 0.4 0.4"
           specular="0 0 0" castshadow="false"/>
    <geom name="table" type="box" size="0.6 0.6 0.02" pos="0 0 -0.02" material="table"
          friction="0.8 0.005 0.0001"/>
    <camera name="top" mode="fixed" pos="0 0 2.0" fovy="14.25"/>

    <body name="hand" pos="0 0 0" childclass="gripper" gravcomp="1">
      <joint name="hand_x" type="slide" axis="1 0 0" armature="0.5" damping="150"/>
      <joint name="hand_y" type="slide" axis="0 1 0" armature="0.5" damping="150"/>
      <joint name="hand_z" type="slide" axis="0 0 1" armature="0.5" damping="150"/>
      <joint name="hand_yaw" type="hinge" axis="0 0 1" armature="0.05" damping="5"/>
      <geom name="palm" type="box" size="0.065 0.02 0.01" pos="0 0 0.075" mass="0.6"/>
      <site name="grasp_centre" pos="0 0 0" size="0.004" group="3"/>
      <body name="finger_left" pos="0 0 0" gravcomp="1">
        <joint name="finger_left" type="slide" axis="-1 0 0" range="0 0.0495"
               armature="0.01" damping="4"/>
        <geom name="finger_left_link" type="box" size="0.004 0.01 0.0125" pos="0.055 0 0.0625"
              mass="0.02" contype="0" conaffinity="0"/>
        <geom name="pad_left" class="pad" pos="0.055 0 0.025" mass="0.03"/>
      </body>
      <body name="finger_right" pos="0 0 0" gravcomp="1">
        <joint name="finger_right" type="slide" axis="1 0 0" range="0 0.0495"
               armature="0.01" damping="4"/>
        <geom name="finger_right_link" type="box" size="0.004 0.01 0.0125" pos="-0.055 0 0.0625"
              mass="0.02" contype="0" conaffinity="0"/>
        <geom name="pad_right" class="pad" pos="-0.055 0 0.025" mass="0.03"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="finger_left" body2="finger_right"/>
    <exclude body1="hand" body2="finger_left"/>
    <exclude body1="hand" body2="finger_right"/>
  </contact>

  <equality>
    <!-- the jaws are linked, as in a parallel gripper: a first contact centres the object -->
    <joint joint1="finger_right" joint2="finger_left" polycoef="0 1 0 0 0"/>
  </equality>

  <actuator>
    <position name="hand_x" joint="hand_x" kp="4000" forcerange="-80 80"/>
    <position name="hand_y" joint="hand_y" kp="4000" forcerange="-80 80"/>
    <position name="hand_z" joint="hand_z" kp="4000" forcerange="-80 80"/>
    <position name="hand_yaw" joint="hand_yaw" kp="100" forcerange="-10 10"/>
    <!-- force-limited fingers: the set-point is "closed", the force limit is the grip -->
    <position name="finger_left" joint="finger_left" kp="400" forcerange="-15 15"/>
    <position name="finger_right" joint="finger_right" kp="400" forcerange="-15 15"/>
  </actuator>
</mujoco>
