<mujoco model="ant">
  <compiler angle="radian" />

  <option timestep="0.01" integrator="RK4" />

  <size memory="1M" />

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
        <geom name="aux_1_geom" size="0.08 0.13435028842544403" pos="0.095 0.095 3.140184917367551e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
        <body name="aux_1" pos="0.19 0.19 6.2803698347351e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_1" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="left_leg_geom" size="0.08 0.13435028842544403" pos="0.095 0.095 3.140184917367551e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
          <body pos="0.19 0.19 6.2803698347351e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_1" range="0.5235987755982988 1.2217304763960306" axis="-0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="left_ankle_geom" size="0.08 0.29698484809834996" pos="0.21000000000000002 0.21000000000000002 -6.280369834735102e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="front_right_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_2_geom" size="0.08 0.14849242404917498" pos="-0.10500000000000001 0.10500000000000001 -3.140184917367551e-18" quat="0.7071067811865476 0.5 0.5 -0.0" type="capsule" />
        <body name="aux_2" pos="-0.21000000000000002 0.21000000000000002 -6.2803698347351e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_2" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="right_leg_geom" size="0.08 0.14849242404917498" pos="-0.10500000000000001 0.10500000000000001 -3.140184917367551e-18" quat="0.7071067811865476 0.5 0.5 -0.0" type="capsule" />
          <body pos="-0.21000000000000002 0.21000000000000002 -6.2803698347351e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_2" range="-1.2217304763960306 -0.5235987755982988" axis="0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="right_ankle_geom" size="0.08 0.29698484809834996" pos="-0.21000000000000002 0.21000000000000002 -6.280369834735102e-18" quat="0.7071067811865476 0.5 0.5 -0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="back_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_3_geom" size="0.08 0.14849242404917498" pos="-0.10500000000000001 -0.10500000000000001 -3.140184917367551e-18" quat="0.7071067811865476 -0.5 0.5 0.0" type="capsule" />
        <body name="aux_3" pos="-0.21000000000000002 -0.21000000000000002 -6.2803698347351e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_3" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="back_leg_geom" size="0.08 0.13435028842544403" pos="-0.095 -0.095 3.140184917367551e-18" quat="0.7071067811865476 -0.5 0.5 0.0" type="capsule" />
          <body pos="-0.19 -0.19 6.2803698347351e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_3" range="-1.2217304763960306 -0.5235987755982988" axis="-0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="third_ankle_geom" size="0.08 0.26870057685088805" pos="-0.19 -0.19 6.280369834735102e-18" quat="0.7071067811865476 -0.5 0.5 0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="right_back_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_4_geom" size="0.08 0.13435028842544403" pos="0.095 -0.095 3.140184917367551e-18" quat="0.7071067811865476 -0.5 -0.5 0.0" type="capsule" />
        <body name="aux_4" pos="0.19 -0.19 6.2803698347351e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_4" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="rightback_leg_geom" size="0.08 0.14849242404917498" pos="0.10500000000000001 -0.10500000000000001 -3.140184917367551e-18" quat="0.7071067811865476 -0.5 -0.5 0.0" type="capsule" />
          <body pos="0.21000000000000002 -0.21000000000000002 -6.2803698347351e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_4" range="0.5235987755982988 1.2217304763960306" axis="0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="fourth_ankle_geom" size="0.08 0.29698484809834996" pos="0.21000000000000002 -0.21000000000000002 -6.280369834735102e-18" quat="0.7071067811865476 -0.5 -0.5 0.0" type="capsule" />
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