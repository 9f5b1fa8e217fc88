<mujoco model="boat">
  <!--
    Water suite: the Wigley-hull boat of models/boat.xml (L 6 m, B 1.2 m, T 0.35 m, 1143.3 kg,
    displaced volume 1.1154 m^3 at its design draft) with a mocap target marker, named cameras and sensors.
    Actuators: thrust along body +x at the propeller (400 N), rudder: lateral force at the stern (150 N).
    The sea comes from the task (mjfloat/ocean is calm here and replaced every episode).
  -->
  <compiler angle="radian" meshdir="./common/" autolimits="true" inertiafromgeom="false"/>
  <include file="./common/visual.xml"/>
  <include file="./common/skybox.xml"/>
  <include file="./common/materials.xml"/>
  <option timestep="0.005" density="0" viscosity="0"/>
  <custom>
    <text name="mjfloat/geoms" data="hull"/>
    <numeric name="mjfloat/points" data="300"/>
    <numeric name="mjfloat/density" data="1025"/>
    <text name="mjfloat/ocean" data="calm"/>
  </custom>
  <asset>
    <mesh name="boat" file="boat.obj"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 100" dir="0.3 0.2 -1" diffuse="0.8 0.8 0.75" castshadow="false"/>
    <geom name="seabed" type="plane" pos="0 0 -30" size="200 200 1" material="seabed"/>
    <geom name="water" type="plane" pos="0 0 0" size="200 200 1" material="water" contype="0" conaffinity="0" group="2"/>
    <camera name="overview" pos="0 -30 18" xyaxes="1 0 0 0 0.515 0.857"/>
    <camera name="top" pos="0 0 45" xyaxes="1 0 0 0 1 0"/>
    <body name="target" mocap="true" pos="0 0 0">
      <geom name="target" type="cylinder" size="1 0.05" material="target" contype="0" conaffinity="0" group="1"/>
      <geom name="target_pole" type="cylinder" size="0.05 1" pos="0 0 1" material="target" contype="0" conaffinity="0" group="1"/>
    </body>
    <body name="next_target" mocap="true" pos="0 0 -50">
      <geom name="next_target" type="cylinder" size="0.6 0.03" rgba="0.9 0.8 0.2 0.5" contype="0" conaffinity="0" group="1"/>
    </body>
    <body name="boat" pos="0 0 0">
      <freejoint name="root"/>
      <inertial pos="-0.0017 0 -0.05" mass="1143.277" diaginertia="102.895 2572.3744 2572.3744"/>
      <geom name="hull" type="mesh" mesh="boat" material="self"/>
      <geom name="cabin" type="box" size="0.7 0.35 0.25" pos="-0.4 0 0.75" group="1" contype="0" conaffinity="0" material="effector"/>
      <site name="propeller" pos="-2.85 0 -0.2" size="0.05" rgba="1 0.5 0 1"/>
      <site name="rudder" pos="-2.95 0 -0.1" size="0.05" rgba="0 0.5 1 1"/>
      <site name="imu" pos="-0.0017 0 -0.05" size="0.05" rgba="0 0 0 0"/>
      <camera name="track" mode="trackcom" pos="-10 -7 4" xyaxes="0.5735 -0.8192 0 0.2551 0.1786 0.9503"/>
      <camera name="bridge" pos="-0.4 0 1.4" xyaxes="0 -1 0 0.2 0 0.98"/>
    </body>
  </worldbody>
  <actuator>
    <general name="thrust" site="propeller" gear="1 0 0 0 0 0" ctrlrange="-1 1" gainprm="400"/>
    <general name="rudder" site="rudder" gear="0 1 0 0 0 0" ctrlrange="-1 1" gainprm="150"/>
  </actuator>
  <sensor>
    <velocimeter name="velocity" site="imu"/>
    <gyro name="gyro" site="imu"/>
  </sensor>
</mujoco>
