<mujoco>
  <!-- Materials of the water suite. self/effector/target have _default and _highlight variants:
       with visualize_reward the task blends them by the reward (dm_control.suite.base.Task). -->
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.76 0.7 0.5" rgb2="0.7 0.64 0.45" width="256" height="256"/>
    <material name="seabed" texture="grid" texrepeat="20 20" reflectance="0"/>
    <material name="water" rgba="0.1 0.35 0.55 0.45" specular="0.6" shininess="0.8"/>
    <material name="self" rgba="0.85 0.85 0.8 1"/>
    <material name="self_default" rgba="0.85 0.85 0.8 1"/>
    <material name="self_highlight" rgba="0.3 0.8 0.3 1"/>
    <material name="effector" rgba="0.9 0.4 0.1 1"/>
    <material name="effector_default" rgba="0.9 0.4 0.1 1"/>
    <material name="effector_highlight" rgba="0.3 0.9 0.3 1"/>
    <material name="target" rgba="0.9 0.2 0.2 0.6"/>
    <material name="target_default" rgba="0.9 0.2 0.2 0.6"/>
    <material name="target_highlight" rgba="0.2 0.9 0.2 0.6"/>
    <material name="dark" rgba="0.25 0.27 0.3 1"/>
    <material name="foam" rgba="1 0.45 0.05 1"/>
  </asset>
</mujoco>
