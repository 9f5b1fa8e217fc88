<mujoco>
  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.1 0.2 0.35" width="128" height="128"/>
  </asset>
</mujoco>
