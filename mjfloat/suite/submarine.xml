<mujoco model="submarine">
  <!--
    Water suite: the neutrally buoyant submarine of models/submarine.xml (L 8 m, D 1 m, 5190.2 kg; centre of
    mass 5 cm below the centre of buoyancy) with a target-depth marker, named cameras and sensors.
    Actuators: thrust along +x up to 1000 N; dive_planes: vertical force at the stern up to 500 N;
    rudder: lateral force at the stern up to 500 N.
  -->
  <compiler angle="radian" meshdir="./common/" autolimits="true" inertiafromgeom="false"/>
  <include file="./common/visual.xml"/>
  <include file="./common/skybox.xml"/>
  <include file="./common/materials.xml"/>
  <option timestep="0.005" density="0" viscosity="0"/>
  <custom>
    <text name="mjfloat/geoms" data="hull sail fin_port fin_starboard fin_top fin_bottom sonar"/>
    <numeric name="mjfloat/points" data="400"/>
    <numeric name="mjfloat/density" data="1025"/>
    <text name="mjfloat/ocean" data="calm"/>
  </custom>
  <asset>
    <mesh name="submarine_hull" file="submarine_hull.obj"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 100" dir="0.3 0.2 -1" diffuse="0.8 0.8 0.75" castshadow="false"/>
    <geom name="seabed" type="plane" pos="0 0 -30" size="200 200 1" material="seabed"/>
    <geom name="water" type="plane" pos="0 0 0" size="200 200 1" material="water" contype="0" conaffinity="0" group="2"/>
    <camera name="overview" pos="-16 -14 -3" xyaxes="0.6585 -0.7526 0 0.1723 0.1508 0.9734"/>
    <body name="target" mocap="true" pos="0 0 -5">
      <geom name="target" type="box" size="5 2 0.01" material="target" contype="0" conaffinity="0" group="1"/>
    </body>
    <body name="submarine" pos="0 0 -5">
      <freejoint name="root"/>
      <inertial pos="0.4536 0 -0.0302" mass="5190.231" fullinertia="696.5888 18160.4735 18050.5818 -0.0027 -39.0343 0.0005"/>
      <geom name="hull" type="mesh" mesh="submarine_hull" material="self"/>
      <geom name="sail" type="box" size="0.5 0.1 0.35" pos="1 0 0.8" material="self"/>
      <geom name="fin_port" type="box" size="0.2 0.25 0.02" pos="-3.3 0.4 0" material="dark"/>
      <geom name="fin_starboard" type="box" size="0.2 0.25 0.02" pos="-3.3 -0.4 0" material="dark"/>
      <geom name="fin_top" type="box" size="0.2 0.02 0.25" pos="-3.3 0 0.4" material="dark"/>
      <geom name="fin_bottom" type="box" size="0.2 0.02 0.25" pos="-3.3 0 -0.4" material="dark"/>
      <geom name="sonar" type="ellipsoid" size="0.3 0.18 0.14" pos="3.2 0 -0.45" material="effector"/>
      <site name="propeller" pos="-3.9 0 0" size="0.06" rgba="1 0.5 0 1"/>
      <site name="stern" pos="-3.3 0 0" size="0.06" rgba="0 0.5 1 1"/>
      <site name="imu" pos="0.4622 0 -0.0308" size="0.05" rgba="0 0 0 0"/>
      <camera name="track" mode="trackcom" pos="-12 -8 3" xyaxes="0.5547 -0.8321 0 0.1694 0.113 0.979"/>
    </body>
  </worldbody>
  <actuator>
    <general name="thrust" site="propeller" gear="1 0 0 0 0 0" ctrlrange="-1 1" gainprm="1000"/>
    <general name="dive_planes" site="stern" gear="0 0 1 0 0 0" ctrlrange="-1 1" gainprm="500"/>
    <general name="rudder" site="stern" gear="0 1 0 0 0 0" ctrlrange="-1 1" gainprm="500"/>
  </actuator>
  <sensor>
    <velocimeter name="velocity" site="imu"/>
    <gyro name="gyro" site="imu"/>
  </sensor>
</mujoco>
