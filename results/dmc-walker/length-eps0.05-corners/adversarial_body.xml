<mujoco model="planar walker">
  <compiler angle="radian" />

  <option timestep="0.0025" />

  <size memory="1M" />

  <statistic extent="2" center="0 0 1" />

  <visual>
    <quality shadowsize="2048" />
    <headlight ambient="0.4 0.4 0.4" diffuse="0.8 0.8 0.8" specular="0.1 0.1 0.1" />
  </visual>

  <default>
    <joint solimplimit="0 0.99 0.01" armature="0.01" damping="0.1" limited="true" />
    <geom conaffinity="0" friction="0.7 0.1 0.1" />
    <site size="0.01 0.005 0.005" />
    <general ctrlrange="-1 1" ctrllimited="true" />
    <default class="walker">
      <joint axis="0 -1 0" />
      <geom type="capsule" material="self" />
    </default>
  </default>

  <asset>
    <texture type="skybox" colorspace="auto" name="skybox" builtin="gradient" mark="random" rgb1="0.4 0.6 0.8" rgb2="0 0 0" markrgb="1 1 1" width="800" height="4800" />
    <texture type="2d" colorspace="auto" name="grid" builtin="checker" mark="edge" rgb1="0.1 0.2 0.3" rgb2="0.2 0.3 0.4" markrgb="0.2 0.3 0.4" width="300" height="300" />
    <material name="grid" texture="grid" texuniform="true" reflectance="0.2" />
    <material name="self" rgba="0.7 0.5 0.3 1" />
    <material name="self_default" rgba="0.7 0.5 0.3 1" />
    <material name="self_highlight" rgba="0 0.5 0.3 1" />
    <material name="effector" rgba="0.7 0.4 0.2 1" />
    <material name="effector_default" rgba="0.7 0.4 0.2 1" />
    <material name="effector_highlight" rgba="0 0.5 0.3 1" />
    <material name="decoration" rgba="0.3 0.5 0.7 1" />
    <material name="eye" rgba="0 0.2 1 1" />
    <material name="target" rgba="0.6 0.3 0.3 1" />
    <material name="target_default" rgba="0.6 0.3 0.3 1" />
    <material name="target_highlight" rgba="0.6 0.3 0.3 0.4" />
    <material name="site" rgba="0.5 0.5 0.5 0.3" />
  </asset>

  <worldbody>
    <geom name="floor" size="250.0 0.8 0.2" pos="248.0 0.0 0.0" type="plane" conaffinity="1" material="grid" quat="1.0 0.0 0.0 0.0" />
    <body name="torso" childclass="walker" pos="0.0 0.0 1.2908945213783922" quat="1.0 0.0 0.0 0.0">
      <joint name="rootz" type="slide" armature="0" damping="0" axis="0.0 0.0 1.0" limited="false" pos="0.0 0.0 0.0" ref="0.0" />
      <joint name="rootx" type="slide" armature="0" damping="0" axis="1.0 0.0 0.0" limited="false" pos="0.0 0.0 0.0" ref="0.0" />
      <joint name="rooty" armature="0" damping="0" axis="0.0 1.0 0.0" limited="false" pos="0.0 0.0 0.0" ref="0.0" />
      <geom name="torso" size="0.07 0.2853376205223446" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
      <camera name="side" quat="0.866025 0.5 0 0" pos="0 -2 0.7" mode="trackcom" />
      <camera name="back" quat="0.573635 0.413453 -0.413453 -0.573635" pos="-2 0 0.5" mode="trackcom" />
      <light name="light" pos="0 0 2" mode="trackcom" />
      <body name="right_thigh" pos="0.0 -0.05 -0.2853376205223446" quat="1.0 0.0 0.0 0.0">
        <joint name="right_hip" range="-0.3490658503988659 1.7453292519943295" pos="0.0 0.0 0.0" axis="0.0 -1.0 0.0" ref="0.0" />
        <geom name="right_thigh" size="0.05 0.21631661786705908" pos="0.0 0.0 -0.21631661786705908" quat="1.0 0.0 0.0 0.0" />
        <body name="right_leg" pos="0.0 0.0 -0.682633235734118" quat="1.0 0.0 0.0 0.0">
          <joint name="right_knee" range="-2.6179938779914944 0.0" pos="0.0 0.0 0.25" axis="0.0 -1.0 0.0" ref="0.0" />
          <geom name="right_leg" size="0.04 0.23916227734829165" pos="0.0 0.0 0.010837722651708334" quat="1.0 0.0 0.0 0.0" />
          <body name="right_foot" pos="0.06 0.0 -0.22832455469658333" quat="1.0 0.0 0.0 0.0">
            <joint name="right_ankle" range="-0.7853981633974483 0.7853981633974483" pos="-0.06 0.0 0.0" axis="0.0 -1.0 0.0" ref="0.0" />
            <geom name="right_foot" size="0.05 0.09976409995176039" pos="-0.0001415400289437678 0.0 -3.1428199807896417e-20" quat="0.7071067811865476 0.0 0.7071067811865475 0.0" />
          </body>
        </body>
      </body>
      <body name="left_thigh" pos="0.0 0.05 -0.2853376205223446" quat="1.0 0.0 0.0 0.0">
        <joint name="left_hip" range="-0.3490658503988659 1.7453292519943295" pos="0.0 0.0 0.0" axis="0.0 -1.0 0.0" ref="0.0" />
        <geom name="left_thigh" size="0.05 0.23625000000000002" pos="0.0 0.0 -0.23625000000000002" quat="1.0 0.0 0.0 0.0" />
        <body name="left_leg" pos="0.0 0.0 -0.7224999999999999" quat="1.0 0.0 0.0 0.0">
          <joint name="left_knee" range="-2.6179938779914944 0.0" pos="0.0 0.0 0.25" axis="0.0 -1.0 0.0" ref="0.0" />
          <geom name="left_leg" size="0.04 0.24152845042802387" pos="0.0 0.0 0.008471549571976125" quat="1.0 0.0 0.0 0.0" />
          <body name="left_foot" pos="0.06 0.0 -0.23305690085604774" quat="1.0 0.0 0.0 0.0">
            <joint name="left_ankle" range="-0.7853981633974483 0.7853981633974483" pos="-0.06 0.0 0.0" axis="0.0 -1.0 0.0" ref="0.0" />
            <geom name="left_foot" size="0.05 0.10465232355106222" pos="0.002791394130637322 0.0 6.198140069274154e-19" quat="0.7071067811865476 0.0 0.7071067811865475 0.0" />
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="right_hip" joint="right_hip" gear="100" />
    <general name="right_knee" joint="right_knee" gear="50" />
    <general name="right_ankle" joint="right_ankle" gear="20" />
    <general name="left_hip" joint="left_hip" gear="100" />
    <general name="left_knee" joint="left_knee" gear="50" />
    <general name="left_ankle" joint="left_ankle" gear="20" />
  </actuator>

  <sensor>
    <subtreelinvel body="torso" name="torso_subtreelinvel" />
  </sensor>
</mujoco>