<mujoco>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <map znear="0.01" zfar="1000"/>
    <quality shadowsize="1024"/>
    <global offwidth="640" offheight="480"/>
  </visual>
</mujoco>
