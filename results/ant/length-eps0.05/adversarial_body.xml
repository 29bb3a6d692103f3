<mujoco model="ant">
  <compiler angle="radian" />

  <option timestep="0.01" integrator="RK4" />

  <default>
    <joint armature="1" damping="1" limited="true" />
    <geom conaffinity="0" friction="1 0.5 0.5" margin="0.01" rgba="0.8 0.6 0.4 1" density="5" />
  </default>

  <asset>
    <texture type="skybox" colorspace="auto" builtin="gradient" rgb1="1 1 1" rgb2="0 0 0" width="100" height="600" />
    <texture type="cube" colorspace="auto" name="texgeom" builtin="flat" mark="cross" rgb1="0.8 0.6 0.4" rgb2="0.8 0.6 0.4" markrgb="1 1 1" width="127" height="762" />
    <texture type="2d" colorspace="auto" name="texplane" builtin="checker" rgb1="0 0 0" rgb2="0.8 0.8 0.8" width="100" height="100" />
    <material name="MatPlane" texture="texplane" texrepeat="60 60" specular="1" shininess="1" reflectance="0.5" />
    <material name="geom" texture="texgeom" texuniform="true" />
  </asset>

  <worldbody>
    <geom name="floor" size="40.0 40.0 40.0" type="plane" conaffinity="1" rgba="0.8 0.9 0.8 1" material="MatPlane" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
    <light pos="0 0 1.3" cutoff="100" exponent="1" diffuse="1 1 1" specular="0.1 0.1 0.1" type="directional" />
    <body name="torso" pos="0.0 0.0 0.75" quat="1.0 0.0 0.0 0.0">
      <joint name="root" type="free" margin="0.01" armature="0" damping="0" />
      <geom name="torso_geom" size="0.25" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
      <camera name="track" quat="0.707107 0.707107 0 0" pos="0 -3 0.3" mode="trackcom" />
      <body name="front_left_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_1_geom" size="0.08 0.14487875129257574" pos="0.1024447474888196 0.1024447474888196 -1.5353918382326932e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
        <body name="aux_1" pos="0.2048894949776392 0.2048894949776392 -3.0707836764653856e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_1" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="left_leg_geom" size="0.08 0.144041110938278" pos="0.10185244631410018 0.10185244631410018 -1.1634047951540977e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
          <body pos="0.20370489262820035 0.20370489262820035 -2.326809590308195e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_1" range="0.5235987755982988 1.2217304763960306" axis="-0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="left_ankle_geom" size="0.08 0.28629056418114934" pos="0.2024379993222132 0.2024379993222132 -1.5311537400332353e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="front_right_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_2_geom" size="0.08 0.13597021438991572" pos="-0.0961454606344981 0.0961454606344981 2.4207932757897162e-18" quat="0.7071067811865476 0.5 0.5 -0.0" type="capsule" />
        <body name="aux_2" pos="-0.1922909212689962 0.1922909212689962 4.841586551579432e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_2" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="right_leg_geom" size="0.08 0.14672039772523823" pos="-0.10374698816990326 0.10374698816990326 -2.3532471473369692e-18" quat="0.7071067811865476 0.5 0.5 -0.0" type="capsule" />
          <body pos="-0.2074939763398065 0.2074939763398065 -4.706494294673937e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_2" range="-1.2217304763960306 -0.5235987755982988" axis="0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="right_ankle_geom" size="0.08 0.28837363020946444" pos="-0.20391094943649415 0.20391094943649415 -2.4562208866132082e-18" quat="0.7071067811865476 0.5 0.5 -0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="back_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_3_geom" size="0.08 0.14461990976205868" pos="-0.10226171888733829 -0.10226171888733829 -1.4204431074689984e-18" quat="0.7071067811865476 -0.5 0.5 0.0" type="capsule" />
        <body name="aux_3" pos="-0.20452343777467658 -0.20452343777467658 -2.8408862149379964e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_3" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="back_leg_geom" size="0.08 0.14019820599634683" pos="-0.09913510217020532 -0.09913510217020532 5.431878240370362e-19" quat="0.7071067811865476 -0.4999999999999999 0.4999999999999999 0.0" type="capsule" />
          <body pos="-0.19827020434041065 -0.19827020434041065 1.0863756480740723e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_3" range="-1.2217304763960306 -0.5235987755982988" axis="-0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="third_ankle_geom" size="0.08 0.27021128389987514" pos="-0.1910682311987251 -0.1910682311987251 5.609481135035499e-18" quat="0.7071067811865476 -0.5 0.5 0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="right_back_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_4_geom" size="0.08 0.13534628844873953" pos="0.0957042783705342 -0.0957042783705342 2.6978720540116136e-18" quat="0.7071067811865476 -0.4999999999999999 -0.4999999999999999 0.0" type="capsule" />
        <body name="aux_4" pos="0.1914085567410684 -0.1914085567410684 5.395744108023226e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_4" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="rightback_leg_geom" size="0.08 0.14588622361521092" pos="0.10315713800001268 -0.10315713800001268 -1.9827994259375484e-18" quat="0.7071067811865476 -0.4999999999999999 -0.4999999999999999 0.0" type="capsule" />
          <body pos="0.20631427600002536 -0.20631427600002536 -3.965598851875096e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_4" range="0.5235987755982988 1.2217304763960306" axis="0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="fourth_ankle_geom" size="0.08 0.29370061297722855" pos="0.20767769507484402 -0.20767769507484402 -4.821876454834452e-18" quat="0.7071067811865476 -0.4999999999999999 -0.4999999999999999 0.0" type="capsule" />
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general joint="hip_4" ctrlrange="-1 1" ctrllimited="true" gear="150" />
    <general joint="ankle_4" ctrlrange="-1 1" ctrllimited="true" gear="150" />
    <general joint="hip_1" ctrlrange="-1 1" ctrllimited="true" gear="150" />
    <general joint="ankle_1" ctrlrange="-1 1" ctrllimited="true" gear="150" />
    <general joint="hip_2" ctrlrange="-1 1" ctrllimited="true" gear="150" />
    <general joint="ankle_2" ctrlrange="-1 1" ctrllimited="true" gear="150" />
    <general joint="hip_3" ctrlrange="-1 1" ctrllimited="true" gear="150" />
    <general joint="ankle_3" ctrlrange="-1 1" ctrllimited="true" gear="150" />
  </actuator>

  <custom>
    <numeric name="init_qpos" size="15" data="0 0 0.55 1 0 0 0 0 1 0 -1 0 -1 0 1" />
  </custom>
</mujoco>