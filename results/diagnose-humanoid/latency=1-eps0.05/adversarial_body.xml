<mujoco model="humanoid">
  <compiler angle="radian" />

  <option timestep="0.003" integrator="RK4" solver="PGS" iterations="50" />

  <size memory="1M" nkey="5" nuser_geom="1" />

  <visual>
    <map fogend="5" />
  </visual>

  <default>
    <joint armature="1" damping="1" limited="true" />
    <geom condim="1" margin="0.001" rgba="0.8 0.6 0.4 1" material="geom" />
    <general ctrlrange="-0.4 0.4" ctrllimited="true" />
  </default>

  <asset>
    <texture type="skybox" colorspace="auto" builtin="gradient" rgb1="0.4 0.5 0.6" rgb2="0 0 0" width="100" height="600" />
    <texture type="cube" colorspace="auto" name="texgeom" builtin="flat" mark="cross" rgb1="0.8 0.6 0.4" rgb2="0.8 0.6 0.4" markrgb="1 1 1" width="127" height="762" />
    <texture type="2d" colorspace="auto" name="texplane" builtin="checker" rgb1="0 0 0" rgb2="0.8 0.8 0.8" width="100" height="100" />
    <material name="MatPlane" texture="texplane" texrepeat="60 60" specular="1" shininess="1" reflectance="0.5" />
    <material name="geom" texture="texgeom" texuniform="true" />
  </asset>

  <worldbody>
    <geom name="floor" size="20.0 20.0 0.125" type="plane" condim="3" friction="1.0 0.1 0.1" rgba="0.8 0.9 0.8 1" material="MatPlane" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
    <light pos="0 0 1.3" cutoff="100" exponent="1" diffuse="1 1 1" specular="0.1 0.1 0.1" type="directional" />
    <body name="torso" pos="0.0 0.0 1.4" quat="1.0 0.0 0.0 0.0">
      <joint name="root" type="free" armature="0.0" damping="0.0" />
      <geom name="torso1" size="0.07 0.07" quat="0.7071067811865476 0.7071067811865475 0.0 -0.0" type="capsule" pos="0.0 0.0 0.0" />
      <geom name="head" size="0.09" pos="0.0 0.0 0.19" user="258" quat="1.0 0.0 0.0 0.0" />
      <geom name="uwaist" size="0.06 0.06" pos="-0.01 0.0 -0.12" quat="0.7071067811865476 0.7071067811865475 0.0 -0.0" type="capsule" />
      <camera name="track" quat="0.707107 0.707107 0 0" pos="0 -4 0" mode="trackcom" />
      <body name="lwaist" pos="-0.01 0.0 -0.26" quat="0.9999980000060001 0.0 -0.0019999960000120004 0.0">
        <joint name="abdomen_z" stiffness="20" range="-0.7853981633974483 0.7853981633974483" armature="0.02" damping="5.0" pos="0.0 0.0 0.065" axis="0.0 0.0 1.0" ref="0.0" />
        <joint name="abdomen_y" stiffness="10" range="-1.3089969389957472 0.5235987755982988" armature="0.02" damping="5.0" pos="0.0 0.0 0.065" axis="0.0 1.0 0.0" ref="0.0" />
        <geom name="lwaist" size="0.06 0.06" quat="0.7071067811865476 0.7071067811865475 0.0 -0.0" type="capsule" pos="0.0 0.0 0.0" />
        <body name="pelvis" pos="0.0 0.0 -0.165" quat="0.9999980000060001 0.0 -0.0019999960000120004 0.0">
          <joint name="abdomen_x" stiffness="10" range="-0.6108652381980153 0.6108652381980153" armature="0.02" damping="5.0" pos="0.0 0.0 0.1" axis="1.0 0.0 0.0" ref="0.0" />
          <geom name="butt" size="0.09 0.07" pos="-0.02 0.0 0.0" quat="0.7071067811865476 0.7071067811865475 0.0 -0.0" type="capsule" />
          <body name="right_thigh" pos="0.0 -0.1 -0.04" quat="1.0 0.0 0.0 0.0">
            <joint name="right_hip_x" stiffness="10" range="-0.4363323129985824 0.08726646259971647" armature="0.01" damping="5.0" axis="1.0 0.0 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <joint name="right_hip_z" stiffness="10" range="-1.0471975511965976 0.6108652381980153" armature="0.01" damping="5.0" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
            <joint name="right_hip_y" stiffness="20" range="-1.9198621771937625 0.3490658503988659" armature="0.008" damping="5.0" axis="0.0 1.0 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="right_thigh1" size="0.06 0.1700735135169495" pos="0.0 0.005 -0.17" quat="0.9998919327768259 0.014701114509568982 0.0 -0.0" type="capsule" />
            <body name="right_shin" pos="0.0 0.01 -0.403" quat="1.0 0.0 0.0 0.0">
              <joint name="right_knee" range="-2.792526803190927 -0.03490658503988659" armature="0.006" pos="0.0 0.0 0.02" axis="0.0 -1.0 0.0" ref="0.0" />
              <geom name="right_shin1" size="0.049 0.15" pos="0.0 0.0 -0.15" type="capsule" quat="1.0 0.0 0.0 0.0" />
              <body name="right_foot" pos="0.0 0.0 -0.45" quat="1.0 0.0 0.0 0.0">
                <geom name="right_foot" size="0.075" pos="0.0 0.0 0.1" quat="1.0 0.0 0.0 0.0" />
              </body>
            </body>
          </body>
          <body name="left_thigh" pos="0.0 0.1 -0.04" quat="1.0 0.0 0.0 0.0">
            <joint name="left_hip_x" stiffness="10" range="-0.4363323129985824 0.08726646259971647" armature="0.01" damping="5.0" axis="-1.0 0.0 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <joint name="left_hip_z" stiffness="10" range="-1.0471975511965976 0.6108652381980153" armature="0.01" damping="5.0" axis="0.0 0.0 -1.0" pos="0.0 0.0 0.0" ref="0.0" />
            <joint name="left_hip_y" stiffness="20" range="-1.9198621771937625 0.3490658503988659" armature="0.01" damping="5.0" axis="0.0 1.0 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom name="left_thigh1" size="0.06 0.1700735135169495" pos="0.0 -0.005 -0.17" quat="0.9998919327768259 -0.014701114509568982 0.0 0.0" type="capsule" />
            <body name="left_shin" pos="0.0 -0.01 -0.403" quat="1.0 0.0 0.0 0.0">
              <joint name="left_knee" stiffness="1" range="-2.792526803190927 -0.03490658503988659" armature="0.006" pos="0.0 0.0 0.02" axis="0.0 -1.0 0.0" ref="0.0" />
              <geom name="left_shin1" size="0.049 0.15" pos="0.0 0.0 -0.15" type="capsule" quat="1.0 0.0 0.0 0.0" />
              <body name="left_foot" pos="0.0 0.0 -0.45" quat="1.0 0.0 0.0 0.0">
                <geom name="left_foot" size="0.075" pos="0.0 0.0 0.1" quat="1.0 0.0 0.0 0.0" />
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="right_upper_arm" pos="0.0 -0.17 0.06" quat="1.0 0.0 0.0 0.0">
        <joint name="right_shoulder1" stiffness="1" range="-1.4835298641951802 1.0471975511965976" armature="0.0068" axis="0.8164965809277261 0.4082482904638631 0.4082482904638631" pos="0.0 0.0 0.0" ref="0.0" />
        <joint name="right_shoulder2" stiffness="1" range="-1.4835298641951802 1.0471975511965976" armature="0.0051" axis="0.0 -0.7071067811865475 0.7071067811865475" pos="0.0 0.0 0.0" ref="0.0" />
        <geom name="right_uarm1" size="0.04 0.13856406460551018" pos="0.08 -0.08 -0.08" quat="0.8880738339771153 -0.3250575836718681 -0.3250575836718681 0.0" type="capsule" />
        <body name="right_lower_arm" pos="0.18 -0.18 -0.18" quat="1.0 0.0 0.0 0.0">
          <joint name="right_elbow" range="-1.5707963267948966 0.8726646259971648" armature="0.0028" axis="0.0 -0.7071067811865475 0.7071067811865475" pos="0.0 0.0 0.0" ref="0.0" />
          <geom name="right_larm" size="0.031 0.13856406460551018" pos="0.09000000000000001 0.09000000000000001 0.09000000000000001" quat="0.45970084338098305 0.6279630301995544 -0.6279630301995544 0.0" type="capsule" />
          <geom name="right_hand" size="0.04" pos="0.18 0.18 0.18" quat="1.0 0.0 0.0 0.0" />
          <camera />
        </body>
      </body>
      <body name="left_upper_arm" pos="0.0 0.17 0.06" quat="1.0 0.0 0.0 0.0">
        <joint name="left_shoulder1" stiffness="1" range="-1.0471975511965976 1.4835298641951802" armature="0.0068" axis="0.8164965809277261 -0.4082482904638631 0.4082482904638631" pos="0.0 0.0 0.0" ref="0.0" />
        <joint name="left_shoulder2" stiffness="1" range="-1.0471975511965976 1.4835298641951802" armature="0.0051" axis="0.0 0.7071067811865475 0.7071067811865475" pos="0.0 0.0 0.0" ref="0.0" />
        <geom name="left_uarm1" size="0.04 0.13856406460551018" pos="0.08 0.08 -0.08" quat="0.8880738339771153 0.3250575836718681 -0.3250575836718681 0.0" type="capsule" />
        <body name="left_lower_arm" pos="0.18 0.18 -0.18" quat="1.0 0.0 0.0 0.0">
          <joint name="left_elbow" range="-1.5707963267948966 0.8726646259971648" armature="0.0028" axis="0.0 -0.7071067811865475 -0.7071067811865475" pos="0.0 0.0 0.0" ref="0.0" />
          <geom name="left_larm" size="0.031 0.13856406460551018" pos="0.09000000000000001 -0.09000000000000001 0.09000000000000001" quat="0.45970084338098305 -0.6279630301995544 -0.6279630301995544 0.0" type="capsule" />
          <geom name="left_hand" size="0.04" pos="0.18 -0.18 0.18" quat="1.0 0.0 0.0 0.0" />
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="left_hipknee" springlength="0">
      <joint joint="left_hip_y" coef="-1" />
      <joint joint="left_knee" coef="1" />
    </fixed>
    <fixed name="right_hipknee" springlength="0">
      <joint joint="right_hip_y" coef="-1" />
      <joint joint="right_knee" coef="1" />
    </fixed>
  </tendon>

  <actuator>
    <general name="abdomen_y" joint="abdomen_y" gear="100.0" />
    <general name="abdomen_z" joint="abdomen_z" gear="100.0" />
    <general name="abdomen_x" joint="abdomen_x" gear="100.0" />
    <general name="right_hip_x" joint="right_hip_x" gear="100.0" />
    <general name="right_hip_z" joint="right_hip_z" gear="100.0" />
    <general name="right_hip_y" joint="right_hip_y" gear="300.0" />
    <general name="right_knee" joint="right_knee" gear="200.0" />
    <general name="left_hip_x" joint="left_hip_x" gear="100.0" />
    <general name="left_hip_z" joint="left_hip_z" gear="100.0" />
    <general name="left_hip_y" joint="left_hip_y" gear="300.0" />
    <general name="left_knee" joint="left_knee" gear="200.0" />
    <general name="right_shoulder1" joint="right_shoulder1" gear="25.0" />
    <general name="right_shoulder2" joint="right_shoulder2" gear="25.0" />
    <general name="right_elbow" joint="right_elbow" gear="25.0" />
    <general name="left_shoulder1" joint="left_shoulder1" gear="25.0" />
    <general name="left_shoulder2" joint="left_shoulder2" gear="25.0" />
    <general name="left_elbow" joint="left_elbow" gear="25.0" />
  </actuator>
</mujoco>