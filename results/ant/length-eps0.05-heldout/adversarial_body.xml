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
        <geom name="aux_1_geom" size="0.08 0.13446682804374427" pos="0.095082405954377 0.095082405954377 3.088430930360364e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
        <body name="aux_1" pos="0.190164811908754 0.190164811908754 6.176861860720727e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_1" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="left_leg_geom" size="0.08 0.1358384597318765" pos="0.09605229602234565 0.09605229602234565 2.479304097772419e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
          <body pos="0.1921045920446913 0.1921045920446913 4.958608195544836e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_1" range="0.5235987755982988 1.2217304763960306" axis="-0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="left_ankle_geom" size="0.08 0.26925799393684147" pos="0.1903941534014269 0.1903941534014269 6.0328269214771374e-18" quat="0.7071067811865476 0.5 -0.5 0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="front_right_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_2_geom" size="0.08 0.14107618192055812" pos="-0.09975592489993367 0.09975592489993367 1.5328818958665763e-19" quat="0.7071067811865476 0.5 0.5 -0.0" type="capsule" />
        <body name="aux_2" pos="-0.19951184979986733 0.19951184979986733 3.0657637917331517e-19" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_2" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="right_leg_geom" size="0.08 0.14642191806320426" pos="-0.10353593117683275 0.10353593117683275 -2.2206955500679816e-18" quat="0.7071067811865476 0.4999999999999999 0.4999999999999999 -0.0" type="capsule" />
          <body pos="-0.2070718623536655 0.2070718623536655 -4.441391100135962e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_2" range="-1.2217304763960306 -0.5235987755982988" axis="0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="right_ankle_geom" size="0.08 0.2947735201706962" pos="-0.2084363550269288 0.2084363550269288 -5.298342962623938e-18" quat="0.7071067811865476 0.4999999999999999 0.4999999999999999 -0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="back_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_3_geom" size="0.08 0.13914191680540317" pos="-0.09838819292039502 -0.09838819292039502 1.0122744562163625e-18" quat="0.7071067811865476 -0.5 0.5 0.0" type="capsule" />
        <body name="aux_3" pos="-0.19677638584079005 -0.19677638584079005 2.0245489124327246e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_3" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="back_leg_geom" size="0.08 0.1391636711747131" pos="-0.09840357558245451 -0.09840357558245451 1.0026135755387333e-18" quat="0.7071067811865476 -0.5 0.5 0.0" type="capsule" />
          <body pos="-0.19680715116490902 -0.19680715116490902 2.0052271510774662e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_3" range="-1.2217304763960306 -0.5235987755982988" axis="-0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="third_ankle_geom" size="0.08 0.26892029201859385" pos="-0.1901553620850143 -0.1901553620850143 6.18279669951657e-18" quat="0.7071067811865476 -0.4999999999999999 0.4999999999999999 0.0" type="capsule" />
          </body>
        </body>
      </body>
      <body name="right_back_leg" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <geom name="aux_4_geom" size="0.08 0.1357744013487215" pos="0.0960069999052249 -0.0960069999052249 2.5077517345319976e-18" quat="0.7071067811865476 -0.4999999999999999 -0.4999999999999999 0.0" type="capsule" />
        <body name="aux_4" pos="0.1920139998104498 -0.1920139998104498 5.015503469063994e-18" quat="1.0 0.0 0.0 0.0">
          <joint name="hip_4" range="-0.5235987755982988 0.5235987755982988" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
          <geom name="rightback_leg_geom" size="0.08 0.1385824822519477" pos="0.09799261295401658 -0.09799261295401658 1.2607133050232344e-18" quat="0.7071067811865476 -0.4999999999999999 -0.4999999999999999 0.0" type="capsule" />
          <body pos="0.19598522590803316 -0.19598522590803316 2.5214266100464685e-18" quat="1.0 0.0 0.0 0.0">
            <joint name="ankle_4" range="0.5235987755982988 1.2217304763960306" axis="0.7071067811865475 0.7071067811865475 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="fourth_ankle_geom" size="0.08 0.29663784107836527" pos="0.20975462898304947 -0.20975462898304947 -6.126267761417655e-18" quat="0.7071067811865476 -0.4999999999999999 -0.4999999999999999 0.0" type="capsule" />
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