<mujoco model="swimmer">
  <!--
    Water suite: the articulated capsule human of models/swimmer.xml (1.75 m, 76.5 kg, 19 hinge motors) in a
    26 L foam lifejacket (jacket_*), with named cameras and sensors; every geom floats.
    Segment densities kg/m^3: head 1050, neck 1040, chest 950, abdomen and pelvis 1000, thigh 1030, shin 1050,
    foot 1080, upper arm 1040, forearm 1060, hand 1080; foam 70. Total 78.33 kg; the design pose (prone,
    horizontal) floats at the height where buoyancy equals weight. Site 'mouth' is on the front of the head.
  -->
  <compiler angle="radian" autolimits="true" inertiafromgeom="true"/>
  <include file="./common/visual.xml"/>
  <include file="./common/skybox.xml"/>
  <include file="./common/materials.xml"/>
  <option timestep="0.005" density="0" viscosity="0"/>
  <custom>
    <!-- every geom of the swimmer floats (no mjfloat/geoms key); points per body -->
    <numeric name="mjfloat/points" data="120"/>
    <numeric name="mjfloat/density" data="1025"/>
    <text name="mjfloat/ocean" data="calm"/>
    <!-- overlapping capsules: each geom displaces its own volume, as MuJoCo sums their masses -->
    <text name="mjfloat/overlap" data="sum"/>
  </custom>
  <default>
    <joint damping="3" stiffness="1" armature="0.02" limited="true"/>
    <!-- conaffinity 0: no self-collisions between the overlapping capsules; still collides with the seabed -->
    <geom contype="1" conaffinity="0" condim="3" friction="0.7 0.005 0.0001" material="self"/>
    <motor ctrlrange="-1 1" ctrllimited="true"/>
    <default class="foam">
      <geom material="foam"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 100" dir="0.3 0.2 -1" diffuse="0.8 0.8 0.75" castshadow="false"/>
    <geom name="seabed" type="plane" pos="0 0 -30" size="50 50 1" material="seabed" conaffinity="1"/>
    <geom name="water" type="plane" pos="0 0 0" size="50 50 1" material="water" contype="0" conaffinity="0" group="2"/>
    <camera name="top" pos="0 0 5" xyaxes="1 0 0 0 1 0"/>
    <camera name="overview" pos="-1.5 -4 2" xyaxes="0.9701 -0.2425 0 0.1059 0.4234 0.8997"/>
    <body name="torso" pos="0 0 -0.0257" quat="0.707107 0 0.707107 0">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="-3 -3 2.2" xyaxes="0.7071 -0.7071 0 0.3 0.3 0.9055"/>
      <geom name="chest_upper" type="capsule" size="0.105" density="950" fromto="0 -0.075 0.07 0 0.075 0.07"/>
      <geom name="chest_lower" type="capsule" size="0.1" density="950" fromto="0 -0.07 -0.07 0 0.07 -0.07"/>
      <geom name="neck" type="capsule" size="0.05" density="1040" fromto="0 0 0.17 0.005 0 0.24"/>
      <geom name="head" type="sphere" size="0.102" density="1050" pos="0.01 0 0.345" material="effector"/>
      <geom name="jacket_front_right" type="ellipsoid" size="0.085 0.105 0.2" density="70" pos="0.165 -0.085 -0.01" class="foam"/>
      <geom name="jacket_front_left" type="ellipsoid" size="0.085 0.105 0.2" density="70" pos="0.165 0.085 -0.01" class="foam"/>
      <geom name="jacket_bib" type="capsule" size="0.06" density="70" fromto="0.15 -0.08 0.19 0.15 0.08 0.19" class="foam"/>
      <geom name="jacket_collar_right" type="capsule" size="0.055" density="70" fromto="0.1 -0.115 0.17 -0.07 -0.115 0.27" class="foam"/>
      <geom name="jacket_collar_left" type="capsule" size="0.055" density="70" fromto="0.1 0.115 0.17 -0.07 0.115 0.27" class="foam"/>
      <geom name="jacket_collar_back" type="capsule" size="0.06" density="70" fromto="-0.115 -0.1 0.26 -0.115 0.1 0.26" class="foam"/>
      <site name="mouth" pos="0.105 0 0.3" size="0.015" rgba="1 0 0 1"/>
      <site name="imu" pos="0 0 0" size="0.02" rgba="0 0 0 0"/>
      <camera name="face" pos="0.9 0 0.45" xyaxes="0 1 0 -0.1 0 1"/>
      <body name="abdomen" pos="0 0 -0.15">
        <joint name="abdomen_z" axis="0 0 1" range="-0.7 0.7"/>
        <joint name="abdomen_y" axis="0 1 0" range="-1.2 0.5"/>
        <geom name="abdomen" type="capsule" size="0.1" density="1000" fromto="0 -0.06 -0.06 0 0.06 -0.06"/>
        <body name="pelvis" pos="0 0 -0.13">
          <joint name="abdomen_x" axis="1 0 0" range="-0.5 0.5"/>
          <geom name="pelvis" type="capsule" size="0.11" density="1000" fromto="0 -0.065 -0.08 0 0.065 -0.08"/>
          <body name="thigh_right" pos="0 -0.09 -0.12">
            <joint name="hip_x_right" axis="1 0 0" range="-0.3 0.6"/>
            <joint name="hip_z_right" axis="0 0 1" range="-0.6 0.8"/>
            <joint name="hip_y_right" axis="0 1 0" range="-2 0.4"/>
            <geom name="thigh_right" type="capsule" size="0.07" density="1030" fromto="0 0 0 0 0 -0.41"/>
            <body name="shin_right" pos="0 0 -0.41">
              <joint name="knee_right" axis="0 1 0" range="-0.05 2.6"/>
              <geom name="shin_right" type="capsule" size="0.05" density="1050" fromto="0 0 0 0 0 -0.4"/>
              <body name="foot_right" pos="0 0 -0.4">
                <joint name="ankle_right" axis="0 1 0" range="-0.8 0.6"/>
                <geom name="foot_right" type="capsule" size="0.04" density="1080" fromto="-0.05 0 -0.045 0.17 0 -0.045"/>
              </body>
            </body>
          </body>
          <body name="thigh_left" pos="0 0.09 -0.12">
            <joint name="hip_x_left" axis="1 0 0" range="-0.6 0.3"/>
            <joint name="hip_z_left" axis="0 0 1" range="-0.8 0.6"/>
            <joint name="hip_y_left" axis="0 1 0" range="-2 0.4"/>
            <geom name="thigh_left" type="capsule" size="0.07" density="1030" fromto="0 0 0 0 0 -0.41"/>
            <body name="shin_left" pos="0 0 -0.41">
              <joint name="knee_left" axis="0 1 0" range="-0.05 2.6"/>
              <geom name="shin_left" type="capsule" size="0.05" density="1050" fromto="0 0 0 0 0 -0.4"/>
              <body name="foot_left" pos="0 0 -0.4">
                <joint name="ankle_left" axis="0 1 0" range="-0.8 0.6"/>
                <geom name="foot_left" type="capsule" size="0.04" density="1080" fromto="-0.05 0 -0.045 0.17 0 -0.045"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="upper_arm_right" pos="0 -0.205 0.12">
        <joint name="shoulder_y_right" axis="0 1 0" range="-3 1"/>
        <joint name="shoulder_x_right" axis="1 0 0" range="-2.8 0.3"/>
        <geom name="upper_arm_right" type="capsule" size="0.045" density="1040" fromto="0 0 0 0 -0.03 -0.285"/>
        <body name="forearm_right" pos="0 -0.03 -0.285">
          <joint name="elbow_right" axis="0 1 0" range="-2.5 0"/>
          <geom name="forearm_right" type="capsule" size="0.035" density="1060" fromto="0 0 0 0 -0.025 -0.26"/>
          <geom name="hand_right" type="sphere" size="0.045" density="1080" pos="0 -0.0303 -0.3147"/>
        </body>
      </body>
      <body name="upper_arm_left" pos="0 0.205 0.12">
        <joint name="shoulder_y_left" axis="0 1 0" range="-3 1"/>
        <joint name="shoulder_x_left" axis="1 0 0" range="-0.3 2.8"/>
        <geom name="upper_arm_left" type="capsule" size="0.045" density="1040" fromto="0 0 0 0 0.03 -0.285"/>
        <body name="forearm_left" pos="0 0.03 -0.285">
          <joint name="elbow_left" axis="0 1 0" range="-2.5 0"/>
          <geom name="forearm_left" type="capsule" size="0.035" density="1060" fromto="0 0 0 0 0.025 -0.26"/>
          <geom name="hand_left" type="sphere" size="0.045" density="1080" pos="0 0.0303 -0.3147"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="abdomen_z" joint="abdomen_z" gear="60"/>
    <motor name="abdomen_y" joint="abdomen_y" gear="80"/>
    <motor name="abdomen_x" joint="abdomen_x" gear="60"/>
    <motor name="hip_x_right" joint="hip_x_right" gear="100"/>
    <motor name="hip_z_right" joint="hip_z_right" gear="80"/>
    <motor name="hip_y_right" joint="hip_y_right" gear="100"/>
    <motor name="knee_right" joint="knee_right" gear="80"/>
    <motor name="ankle_right" joint="ankle_right" gear="50"/>
    <motor name="shoulder_y_right" joint="shoulder_y_right" gear="60"/>
    <motor name="shoulder_x_right" joint="shoulder_x_right" gear="60"/>
    <motor name="elbow_right" joint="elbow_right" gear="50"/>
    <motor name="hip_x_left" joint="hip_x_left" gear="100"/>
    <motor name="hip_z_left" joint="hip_z_left" gear="80"/>
    <motor name="hip_y_left" joint="hip_y_left" gear="100"/>
    <motor name="knee_left" joint="knee_left" gear="80"/>
    <motor name="ankle_left" joint="ankle_left" gear="50"/>
    <motor name="shoulder_y_left" joint="shoulder_y_left" gear="60"/>
    <motor name="shoulder_x_left" joint="shoulder_x_left" gear="60"/>
    <motor name="elbow_left" joint="elbow_left" gear="50"/>
  </actuator>
  <sensor>
    <velocimeter name="velocity" site="imu"/>
    <gyro name="gyro" site="imu"/>
    <framepos name="mouth" objtype="site" objname="mouth"/>
  </sensor>
</mujoco>
