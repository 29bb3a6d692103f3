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
        <geom name="aux_1_geom" size="0.08 0.14641157843402205" pos="0.10352861995492307 0.10352861995492307 -2.2161038323143127e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
        <body name="aux_1" pos="0.20705723990984612 0.20705723990984612 -4.4322076646286245e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_1" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="left_leg_geom" size="0.08 0.1451298674663566" pos="0.10262231343816565 0.10262231343816565 -1.6469098214275997e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
          <body pos="0.2052446268763313 0.2052446268763313 -3.2938196428551987e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_1" range="0.5235987755982988 1.2217304763960306" axis="-0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="left_ankle_geom" size="0.08 0.2873871003230098" pos="0.20321336746393887 0.20321336746393887 -2.0181136088440757e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="front_right_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_2_geom" size="0.08 0.14800330450839433" pos="-0.10465414025590315 0.10465414025590315 -2.922972206980043e-18" quat="0.7071067811865476 0.5 0.5 -0.0" type="capsule" />
        <body name="aux_2" pos="-0.2093082805118063 0.2093082805118063 -5.845944413960085e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_2" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="right_leg_geom" size="0.08 0.1464827251664281" pos="-0.10357892829186666 0.10357892829186666 -2.2476993284919304e-18" quat="0.7071067811865476 0.5 0.5 -0.0" type="capsule" />
          <body pos="-0.2071578565837333 0.2071578565837333 -4.495398656983859e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_2" range="-1.2217304763960306 -0.5235987755982988" axis="0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="right_ankle_geom" size="0.08 0.2939406190013269" pos="-0.2078474049620096 0.2078474049620096 -4.928460540435556e-18" quat="0.7071067811865476 0.5 0.5 -0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="back_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_3_geom" size="0.08 0.14000787763443698" pos="-0.09900051969484676 -0.09900051969484676 6.277105958896323e-19" quat="0.7071067811865476 -0.5 0.5 0.0" type="capsule" />
        <body name="aux_3" pos="-0.19800103938969352 -0.19800103938969352 1.2554211917792644e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_3" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="back_leg_geom" size="0.08 0.13988521624751035" pos="-0.09891378499636119 -0.09891378499636119 6.82183194288984e-19" quat="0.7071067811865476 -0.5 0.5 0.0" type="capsule" />
          <body pos="-0.19782756999272239 -0.19782756999272239 1.3643663885779678e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_3" range="-1.2217304763960306 -0.5235987755982988" axis="-0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="third_ankle_geom" size="0.08 0.2693544412412733" pos="-0.1904623519444178 -0.1904623519444178 5.989995714259849e-18" quat="0.7071067811865476 -0.5 0.5 0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="right_back_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_4_geom" size="0.08 0.14208412912506066" pos="0.10046865120331543 -0.10046865120331543 -2.9433028803144874e-19" quat="0.7071067811865476 -0.4999999999999999 -0.4999999999999999 0.0" type="capsule" />
        <body name="aux_4" pos="0.20093730240663085 -0.20093730240663085 -5.886605760628973e-19" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_4" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="rightback_leg_geom" size="0.08 0.1449713850188544" pos="0.10251024942483782 -0.10251024942483782 -1.5765294765412503e-18" quat="0.7071067811865476 -0.5 -0.5 0.0" type="capsule" />
          <body pos="0.20502049884967563 -0.20502049884967563 -3.1530589530824998e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_4" range="0.5235987755982988 1.2217304763960306" axis="0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="fourth_ankle_geom" size="0.08 0.2958079674956987" pos="0.2091678197452184 -0.2091678197452184 -5.757729857815833e-18" quat="0.7071067811865476 -0.5 -0.5 0.0" type="capsule" />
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