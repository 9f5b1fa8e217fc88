<mujoco model="buoy">
  <!--
    Water suite: a tender variant of the spar buoy of models/buoy.xml (r 0.3 m, 4 m long, total 1036.9 kg, design
    draft 3.70 m, so the same displaced volume 1.0116 m^3) moored by the same slack tendon, with an actuated
    moving mass in the top of the spar.
    The mass (200 kg) slides on two joints (x, y, +-0.22 m) 0.3 m above the waterline, driven by motors of up to
    800 N. Less lead than the original puts the total centre of mass at z = -2.0 m (KG 1.70 m above the bottom;
    KB 1.906 m, BM 0.006 m, so GM is about 0.21 m instead of 1.08 m): the buoy is tender, rolls near the wave
    periods, and the 200 kg mass at 0.22 m can hold about 12 degrees of static heel.
    The spar without the mass: 836.883 kg at z = -2.5497 m, inertia 1100 kg m^2 about its own centre (about a
    4 m rod's), 2410 kg m^2 in all about the common centre.
  -->
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <include file="./common/visual.xml"/>
  <include file="./common/skybox.xml"/>
  <include file="./common/materials.xml"/>
  <option timestep="0.005" density="0" viscosity="0"/>
  <custom>
    <text name="mjfloat/geoms" data="spar ballast"/>
    <numeric name="mjfloat/points" data="300"/>
    <numeric name="mjfloat/density" data="1025"/>
    <text name="mjfloat/ocean" data="calm"/>
  </custom>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 100" dir="0.3 0.2 -1" diffuse="0.8 0.8 0.75" castshadow="false"/>
    <geom name="seabed" type="plane" pos="0 0 -30" size="100 100 1" material="seabed"/>
    <geom name="water" type="plane" pos="0 0 0" size="100 100 1" material="water" contype="0" conaffinity="0" group="2"/>
    <camera name="overview" pos="-12 -9 3" xyaxes="0.6 -0.8 0 0.2061 0.1546 0.9662"/>
    <camera name="side" pos="0 -10 -0.5" xyaxes="1 0 0 0 0 1"/>
    <body name="anchor" pos="0 0 -30">
      <inertial pos="0 0 0.2" mass="2000" diaginertia="50 50 50"/>
      <geom name="anchor_block" type="box" size="0.4 0.4 0.2" pos="0 0 0.2" group="1" contype="0" conaffinity="0" rgba="0.5 0.5 0.45 1"/>
      <site name="anchor_eye" pos="0 0 0.4" size="0.06"/>
    </body>
    <body name="buoy" pos="0 0 0">
      <freejoint name="root"/>
      <inertial pos="0 0 -2.5497" mass="836.883" diaginertia="1100 1100 45"/>
      <geom name="spar" type="cylinder" size="0.3 2" pos="0 0 -1.3" material="self"/>
      <geom name="ballast" type="cylinder" size="0.25 0.2" pos="0 0 -3.5" rgba="0.3 0.3 0.3 1"/>
      <geom name="topmark_pole" type="cylinder" size="0.04 0.3" pos="0 0 1" group="1" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
      <geom name="topmark" type="sphere" size="0.18" pos="0 0 1.45" group="1" contype="0" conaffinity="0" material="effector"/>
      <site name="fairlead" pos="0 0 -3.7" size="0.05"/>
      <site name="imu" pos="0 0 -2.0" size="0.05" rgba="0 0 0 0"/>
      <camera name="track" mode="trackcom" pos="-7 -5 2" xyaxes="0.5812 -0.8137 0 0.1843 0.1316 0.974"/>
      <body name="mass" pos="0 0 0.3">
        <joint name="mass_x" type="slide" axis="1 0 0" range="-0.22 0.22" damping="20" armature="1"/>
        <joint name="mass_y" type="slide" axis="0 1 0" range="-0.22 0.22" damping="20" armature="1"/>
        <inertial pos="0 0 0" mass="200" diaginertia="1 1 1"/>
        <geom name="mass" type="cylinder" size="0.08 0.13" group="1" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="mooring" limited="true" range="0 27.400" width="0.02" rgba="0.2 0.2 0.2 1">
      <site site="fairlead"/>
      <site site="anchor_eye"/>
    </spatial>
  </tendon>
  <actuator>
    <motor name="mass_x" joint="mass_x" gear="800" ctrlrange="-1 1"/>
    <motor name="mass_y" joint="mass_y" gear="800" ctrlrange="-1 1"/>
  </actuator>
  <sensor>
    <gyro name="gyro" site="imu"/>
    <velocimeter name="velocity" site="imu"/>
  </sensor>
</mujoco>
