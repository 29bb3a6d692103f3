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
        <geom name="aux_1_geom" size="0.08 0.13960727689608726" pos="0.09871725219621133 0.09871725219621133 8.056130612487132e-19" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
        <body name="aux_1" pos="0.19743450439242266 0.19743450439242266 1.611226122497426e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_1" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="left_leg_geom" size="0.08 0.1364734312456429" pos="0.09650128868559016 0.09650128868559016 2.1973200999466033e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
          <body pos="0.19300257737118032 0.19300257737118032 4.394640199893206e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_1" range="0.5235987755982988 1.2217304763960306" axis="-0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="left_ankle_geom" size="0.08 0.2699078277347692" pos="0.1908536552865858 0.1908536552865858 5.744242743621544e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="front_right_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_2_geom" size="0.08 0.13591342131549783" pos="-0.09610530186645276 0.09610530186645276 2.4460144673329253e-18" quat="0.7071067811865476 0.4999999999999999 0.4999999999999999 -0.0" type="capsule" />
        <body name="aux_2" pos="-0.19221060373290552 0.19221060373290552 4.892028934665849e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_2" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="right_leg_geom" size="0.08 0.13537365233154386" pos="-0.09572362755762474 0.09572362755762474 2.6857200489186103e-18" quat="0.7071067811865476 0.5 0.5 -0.0" type="capsule" />
          <body pos="-0.1914472551152495 0.1914472551152495 5.37144009783722e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_2" range="-1.2217304763960306 -0.5235987755982988" axis="0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="right_ankle_geom" size="0.08 0.2963150801036009" pos="-0.20952640250909121 0.20952640250909121 -5.982933095164112e-18" quat="0.7071067811865476 0.4999999999999999 0.4999999999999999 -0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="back_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_3_geom" size="0.08 0.1431147031908426" pos="-0.10119737711374482 -0.10119737711374482 -7.519971105965163e-19" quat="0.7071067811865476 -0.4999999999999999 0.4999999999999999 0.0" type="capsule" />
        <body name="aux_3" pos="-0.20239475422748965 -0.20239475422748965 -1.5039942211930322e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_3" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="back_leg_geom" size="0.08 0.1390804081119485" pos="-0.09834469970615128 -0.09834469970615128 1.03958980329157e-18" quat="0.7071067811865476 -0.4999999999999999 0.4999999999999999 0.0" type="capsule" />
          <body pos="-0.19668939941230257 -0.19668939941230257 2.0791796065831395e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_3" range="-1.2217304763960306 -0.5235987755982988" axis="-0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="third_ankle_geom" size="0.08 0.2688575920713745" pos="-0.19011102652715545 -0.19011102652715545 6.210641069534859e-18" quat="0.7071067811865476 -0.4999999999999999 0.4999999999999999 0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="right_back_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_4_geom" size="0.08 0.13791686931764838" pos="0.09752195353452807 -0.09752195353452807 1.5563048270821896e-18" quat="0.7071067811865476 -0.5 -0.5 0.0" type="capsule" />
        <body name="aux_4" pos="0.19504390706905614 -0.19504390706905614 3.1126096541643787e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_4" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="rightback_leg_geom" size="0.08 0.1414477428351605" pos="0.1000186581422729 -0.1000186581422729 -1.1718003390290563e-20" quat="0.7071067811865476 -0.5 -0.5 0.0" type="capsule" />
          <body pos="0.2000373162845458 -0.2000373162845458 -2.3436006780581122e-20" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_4" range="0.5235987755982988 1.2217304763960306" axis="0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="fourth_ankle_geom" size="0.08 0.29618990646109583" pos="0.2094378913776501 -0.2094378913776501 -5.9273448311700025e-18" quat="0.7071067811865476 -0.5 -0.5 0.0" type="capsule" />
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