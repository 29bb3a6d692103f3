<mujoco model="h1 scene">
  <compiler angle="radian" meshdir="meshes/" />

  <size memory="1M" />

  <statistic meansize="0.144785" extent="0.8" center="1 0.7 1" />

  <visual>
    <global azimuth="-140" elevation="-20" />
    <headlight diffuse="0.6 0.6 0.6" specular="0.9 0.9 0.9" />
    <rgba haze="0.15 0.25 0.35 1" />
  </visual>

  <default>
    <joint armature="0.01" damping="0.001" frictionloss="0.1" />
  </default>

  <asset>
    <texture type="skybox" colorspace="auto" builtin="flat" rgb1="0 0 0" rgb2="0 0 0" width="512" height="3072" />
    <texture type="2d" colorspace="auto" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300" />
    <material name="groundplane" texture="groundplane" texrepeat="5 5" texuniform="true" reflectance="0.2" />
    <mesh name="pelvis" content_type="model/stl" file="pelvis.STL" />
    <mesh name="left_hip_yaw_link" content_type="model/stl" file="left_hip_yaw_link.STL" />
    <mesh name="left_hip_roll_link" content_type="model/stl" file="left_hip_roll_link.STL" />
    <mesh name="left_hip_pitch_link" content_type="model/stl" file="left_hip_pitch_link.STL" />
    <mesh name="left_knee_link" content_type="model/stl" file="left_knee_link.STL" />
    <mesh name="left_ankle_link" content_type="model/stl" file="left_ankle_link.STL" />
    <mesh name="right_hip_yaw_link" content_type="model/stl" file="right_hip_yaw_link.STL" />
    <mesh name="right_hip_roll_link" content_type="model/stl" file="right_hip_roll_link.STL" />
    <mesh name="right_hip_pitch_link" content_type="model/stl" file="right_hip_pitch_link.STL" />
    <mesh name="right_knee_link" content_type="model/stl" file="right_knee_link.STL" />
    <mesh name="right_ankle_link" content_type="model/stl" file="right_ankle_link.STL" />
    <mesh name="torso_link" content_type="model/stl" file="torso_link.STL" />
    <mesh name="left_shoulder_pitch_link" content_type="model/stl" file="left_shoulder_pitch_link.STL" />
    <mesh name="left_shoulder_roll_link" content_type="model/stl" file="left_shoulder_roll_link.STL" />
    <mesh name="left_shoulder_yaw_link" content_type="model/stl" file="left_shoulder_yaw_link.STL" />
    <mesh name="left_elbow_link" content_type="model/stl" file="left_elbow_link.STL" />
    <mesh name="right_shoulder_pitch_link" content_type="model/stl" file="right_shoulder_pitch_link.STL" />
    <mesh name="right_shoulder_roll_link" content_type="model/stl" file="right_shoulder_roll_link.STL" />
    <mesh name="right_shoulder_yaw_link" content_type="model/stl" file="right_shoulder_yaw_link.STL" />
    <mesh name="right_elbow_link" content_type="model/stl" file="right_elbow_link.STL" />
    <mesh name="logo_link" content_type="model/stl" file="logo_link.STL" />
  </asset>

  <worldbody>
    <geom name="floor" size="0.0 0.0 0.05" type="plane" material="groundplane" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
    <light pos="1 0 3.5" type="directional" />
    <body name="pelvis" pos="0.0 0.0 1.05" quat="1.0 0.0 0.0 0.0">
      <inertial pos="0.0097494 0.00167425 0.174644" quat="0.9999361258171543 -0.0025970703267768707 -0.01099970138403953 -7.798050981191257e-05" mass="29.847" diaginertia="1.32807 0.960733 0.53795" />
      <joint name="floating_base_joint" type="free" />
      <geom pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="pelvis" />
      <geom pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="pelvis" />
      <geom type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="torso_link" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
      <geom type="mesh" rgba="0.1 0.1 0.1 1" mesh="torso_link" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
      <geom pos="0.0055 0.15535 0.42999" quat="0.976296 0.216438 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="left_shoulder_pitch_link" />
      <geom pos="0.0055 0.15535 0.42999" quat="0.976296 0.216438 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="left_shoulder_pitch_link" />
      <geom pos="0.0 0.21353 0.438914" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="left_shoulder_roll_link" quat="1.0 0.0 0.0 0.0" />
      <geom pos="0.0 0.21353 0.438914" type="mesh" rgba="0.1 0.1 0.1 1" mesh="left_shoulder_roll_link" quat="1.0 0.0 0.0 0.0" />
      <geom pos="0.0 0.21353 0.304614" quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="left_shoulder_yaw_link" />
      <geom pos="0.0 0.21353 0.304614" quat="1.0 0.0 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="left_shoulder_yaw_link" />
      <geom pos="0.0185 0.21353 0.106614" quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="left_elbow_link" />
      <geom pos="0.0185 0.21353 0.106614" quat="1.0 0.0 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="left_elbow_link" />
      <geom pos="0.0055 -0.15535 0.42999" quat="0.976296 -0.216438 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="right_shoulder_pitch_link" />
      <geom pos="0.0055 -0.15535 0.42999" quat="0.976296 -0.216438 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="right_shoulder_pitch_link" />
      <geom pos="0.0 -0.21353 0.438914" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="right_shoulder_roll_link" quat="1.0 0.0 0.0 0.0" />
      <geom pos="0.0 -0.21353 0.438914" type="mesh" rgba="0.1 0.1 0.1 1" mesh="right_shoulder_roll_link" quat="1.0 0.0 0.0 0.0" />
      <geom pos="0.0 -0.21353 0.304614" quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="right_shoulder_yaw_link" />
      <geom pos="0.0 -0.21353 0.304614" quat="1.0 0.0 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="right_shoulder_yaw_link" />
      <geom pos="0.0185 -0.21353 0.106614" quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="right_elbow_link" />
      <geom pos="0.0185 -0.21353 0.106614" quat="1.0 0.0 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="right_elbow_link" />
      <geom pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="1 1 1 1" density="0.0" mesh="logo_link" />
      <body name="left_hip_yaw_link" pos="0.0 0.0875 -0.1742" quat="1.0 0.0 0.0 0.0">
        <inertial pos="-0.04923 0.0001 0.0072" quat="0.6969900018794336 0.21919300059105393 0.2332870006290584 0.641667001730255" mass="2.244" diaginertia="0.00304494 0.00296885 0.00189201" />
        <joint name="left_hip_yaw_joint" range="-0.43 0.43" actuatorfrcrange="-200 200" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
        <geom type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="left_hip_yaw_link" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
        <body name="left_hip_roll_link" pos="0.039468 0.0 0.0" quat="1.0 0.0 0.0 0.0">
          <inertial pos="-0.0058 -0.00319 -9e-05" quat="0.043824214596733205 0.7072102355537737 -0.07290752428364525 0.7018672337741555" mass="2.232" diaginertia="0.00243264 0.00225325 0.00205492" />
          <joint name="left_hip_roll_joint" range="-0.43 0.43" actuatorfrcrange="-200 200" axis="1.0 0.0 0.0" pos="0.0 0.0 0.0" ref="0.0" />
          <geom quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="left_hip_roll_link" pos="0.0 0.0 0.0" />
          <geom quat="1.0 0.0 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="left_hip_roll_link" pos="0.0 0.0 0.0" />
          <body name="left_hip_pitch_link" pos="0.0 0.11536 0.0" quat="1.0 0.0 0.0 0.0">
            <inertial pos="0.00746 -0.02346 -0.08193" quat="0.9798283450142781 0.051352218081992154 -0.016985405980851253 -0.19238206774100847" mass="4.152" diaginertia="0.0829503 0.0821457 0.00510909" />
            <joint name="left_hip_pitch_joint" range="-1.57 1.57" actuatorfrcrange="-200 200" axis="0.0 1.0 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="left_hip_pitch_link" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
            <geom type="mesh" rgba="0.1 0.1 0.1 1" mesh="left_hip_pitch_link" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
            <body name="left_knee_link" pos="0.0 0.0 -0.4" quat="1.0 0.0 0.0 0.0">
              <inertial pos="-0.00136 -0.00512 -0.1384" quat="0.6261321977750655 -0.034227010811214195 -0.04162771314885853 0.7778522456985592" mass="1.721" diaginertia="0.0125237 0.0123104 0.0019428" />
              <joint name="left_knee_joint" range="-0.26 2.05" actuatorfrcrange="-300 300" axis="0.0 1.0 0.0" pos="0.0 0.0 0.0" ref="0.0" />
              <geom pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="left_knee_link" />
              <geom pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="left_knee_link" />
              <body name="left_ankle_link" pos="0.0 0.0 -0.4" quat="1.0 0.0 0.0 0.0">
                <inertial pos="0.048568 0.0 -0.045609" quat="0.4893851402279488 0.5103941462478493 0.5103941462478493 0.4893851402279488" mass="0.552448" diaginertia="0.00362 0.00355701 0.000149987" />
                <joint name="left_ankle_joint" range="-0.87 0.52" actuatorfrcrange="-40 40" axis="0.0 1.0 0.0" pos="0.0 0.0 0.0" ref="0.0" />
                <geom pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="left_ankle_link" />
                <geom pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="left_ankle_link" />
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="right_hip_yaw_link" pos="0.0 -0.0875 -0.1742" quat="1.0 0.0 0.0 0.0">
        <inertial pos="-0.04923 -0.0001 0.0072" quat="0.641667001730255 0.2332870006290584 0.21919300059105393 0.6969900018794336" mass="2.244" diaginertia="0.00304494 0.00296885 0.00189201" />
        <joint name="right_hip_yaw_joint" range="-0.43 0.43" actuatorfrcrange="-200 200" pos="0.0 0.0 0.0" axis="0.0 0.0 1.0" ref="0.0" />
        <geom type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="right_hip_yaw_link" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
        <body name="right_hip_roll_link" pos="0.039468 0.0 0.0" quat="1.0 0.0 0.0 0.0">
          <inertial pos="-0.0058 0.00319 -9e-05" quat="-0.043824214596733205 0.7072102355537737 0.07290752428364525 0.7018672337741555" mass="2.232" diaginertia="0.00243264 0.00225325 0.00205492" />
          <joint name="right_hip_roll_joint" range="-0.43 0.43" actuatorfrcrange="-200 200" axis="1.0 0.0 0.0" pos="0.0 0.0 0.0" ref="0.0" />
          <geom quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="right_hip_roll_link" pos="0.0 0.0 0.0" />
          <geom quat="1.0 0.0 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="right_hip_roll_link" pos="0.0 0.0 0.0" />
          <body name="right_hip_pitch_link" pos="0.0 -0.11536 0.0" quat="1.0 0.0 0.0 0.0">
            <inertial pos="0.00746 0.02346 -0.08193" quat="0.9798283450142781 -0.051352218081992154 -0.016985405980851253 0.19238206774100847" mass="4.152" diaginertia="0.0829503 0.0821457 0.00510909" />
            <joint name="right_hip_pitch_joint" range="-1.57 1.57" actuatorfrcrange="-200 200" axis="0.0 1.0 0.0" pos="0.0 0.0 0.0" ref="0.0" />
            <geom quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="right_hip_pitch_link" pos="0.0 0.0 0.0" />
            <geom quat="1.0 0.0 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="right_hip_pitch_link" pos="0.0 0.0 0.0" />
            <body name="right_knee_link" pos="0.0 0.0 -0.4" quat="1.0 0.0 0.0 0.0">
              <inertial pos="-0.00136 0.00512 -0.1384" quat="0.7778522456985592 -0.04162771314885853 -0.034227010811214195 0.6261321977750655" mass="1.721" diaginertia="0.0125237 0.0123104 0.0019428" />
              <joint name="right_knee_joint" range="-0.26 2.05" actuatorfrcrange="-300 300" axis="0.0 1.0 0.0" pos="0.0 0.0 0.0" ref="0.0" />
              <geom pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="right_knee_link" />
              <geom pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="right_knee_link" />
              <body name="right_ankle_link" pos="0.0 0.0 -0.4" quat="1.0 0.0 0.0 0.0">
                <inertial pos="0.048568 0.0 -0.045609" quat="0.4893851402279488 0.5103941462478493 0.5103941462478493 0.4893851402279488" mass="0.552448" diaginertia="0.00362 0.00355701 0.000149987" />
                <joint name="right_ankle_joint" range="-0.87 0.52" actuatorfrcrange="-40 40" axis="0.0 1.0 0.0" pos="0.0 0.0 0.0" ref="0.0" />
                <geom pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.1 1" density="0.0" mesh="right_ankle_link" />
                <geom pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" type="mesh" rgba="0.1 0.1 0.1 1" mesh="right_ankle_link" />
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="left_hip_yaw_joint" joint="left_hip_yaw_joint" gear="1.1" />
    <general name="left_hip_roll_joint" joint="left_hip_roll_joint" gear="1.1" />
    <general name="left_hip_pitch_joint" joint="left_hip_pitch_joint" gear="1.1" />
    <general name="left_knee_joint" joint="left_knee_joint" gear="0.9" />
    <general name="left_ankle_joint" joint="left_ankle_joint" gear="0.9" />
    <general name="right_hip_yaw_joint" joint="right_hip_yaw_joint" gear="0.9" />
    <general name="right_hip_roll_joint" joint="right_hip_roll_joint" gear="0.9" />
    <general name="right_hip_pitch_joint" joint="right_hip_pitch_joint" gear="0.9" />
    <general name="right_knee_joint" joint="right_knee_joint" gear="0.9" />
    <general name="right_ankle_joint" joint="right_ankle_joint" gear="1.1" />
  </actuator>
</mujoco>