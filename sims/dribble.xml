<!--
  1-D ball pushing (the COACH paper's ball dribbling, after the 1-D simulator of its ref. [18]).

  What is simulated where:
  - The ball is the only dynamic body: a 55 g, 5 cm radius ball on a slide joint along the
    field (+x). Its rolling resistance is a Coulomb friction on that joint (frictionloss), sized
    to ref. [18]'s friction 150 mm/s^2: frictionloss = m * a = 0.055 kg * 0.15 m/s^2 =
    0.00825 N, so a rolling ball slows by about 0.15 m/s every second and then stops.
    Timestep 0.01 s (20 physics steps per 0.2 s control step) with the implicit-fast
    integrator; nothing here is stiff, the step only sets how finely a foot's reach is timed.
  - The robot (torso) and its two feet are mocap bodies: the walking gait is kinematic, as on a
    real humanoid whose walk engine tracks the commanded speed. dribble.py moves them every
    physics step and applies a push when the front of a swinging foot reaches the ball.
  - Contacts are disabled: the only contact that matters (foot on ball) is the push dribble.py
    applies; the ground is drawn, and gravity does nothing on a 1-D slide joint along x.
-->
<mujoco model="dribble">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option timestep="0.01" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <visual>
    <global offwidth="640" offheight="480"/>
    <!-- No multisampling: with software OpenGL it costs ~5x the render time. -->
    <quality offsamples="0"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
  </visual>
  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="line">
      <geom type="box" rgba="1 1 1 1" mass="0"/>
    </default>
  </default>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.85 0.9 0.95" rgb2="0.55 0.65 0.8" width="64" height="64"/>
    <texture name="grass" type="2d" builtin="checker" rgb1="0.22 0.55 0.22" rgb2="0.2 0.5 0.2" width="64" height="64"/>
    <material name="grass" texture="grass" texrepeat="16 4"/>
    <material name="robot" rgba="0.85 0.85 0.9 1"/>
    <material name="trim" rgba="0.15 0.35 0.75 1"/>
    <material name="foot_l" rgba="0.15 0.35 0.75 1"/>
    <material name="foot_r" rgba="0.75 0.2 0.15 1"/>
    <material name="ball" rgba="1 0.5 0.05 1"/>
  </asset>
  <worldbody>
    <light pos="3 -3 5" dir="0 0.5 -1" diffuse="0.5 0.5 0.5" castshadow="false"/>
    <!-- Field: 6 m from the start line (x = 0) to the end line (x = 6), marks every metre. -->
    <geom name="field" type="plane" pos="3 0 0" size="4.5 1.5 0.1" material="grass"/>
    <geom name="start_line" class="line" pos="0 0 0.001" size="0.025 1.2 0.001"/>
    <geom name="end_line" class="line" pos="6 0 0.001" size="0.025 1.2 0.001"/>
    <geom name="side_left" class="line" pos="3 1.2 0.001" size="3 0.025 0.001"/>
    <geom name="side_right" class="line" pos="3 -1.2 0.001" size="3 0.025 0.001"/>
    <geom name="mark_1" class="line" pos="1 0 0.001" size="0.01 0.3 0.001"/>
    <geom name="mark_2" class="line" pos="2 0 0.001" size="0.01 0.3 0.001"/>
    <geom name="mark_3" class="line" pos="3 0 0.001" size="0.01 0.3 0.001"/>
    <geom name="mark_4" class="line" pos="4 0 0.001" size="0.01 0.3 0.001"/>
    <geom name="mark_5" class="line" pos="5 0 0.001" size="0.01 0.3 0.001"/>
    <geom name="goal_post_l" type="cylinder" pos="6.05 0.7 0.4" size="0.04 0.4" rgba="1 1 1 1" mass="0"/>
    <geom name="goal_post_r" type="cylinder" pos="6.05 -0.7 0.4" size="0.04 0.4" rgba="1 1 1 1" mass="0"/>
    <geom name="goal_bar" type="cylinder" fromto="6.05 -0.7 0.8 6.05 0.7 0.8" size="0.04" rgba="1 1 1 1" mass="0"/>

    <!-- Robot torso, about a kid-size humanoid (0.55 m tall); x is the robot's position. -->
    <body name="torso" mocap="true" pos="0 0 0">
      <geom name="hips" type="box" pos="0 0 0.3" size="0.05 0.09 0.03" material="trim"/>
      <geom name="chest" type="box" pos="0 0 0.42" size="0.06 0.1 0.1" material="robot"/>
      <geom name="head" type="sphere" pos="0 0 0.58" size="0.06" material="robot"/>
      <geom name="eye" type="box" pos="0.055 0 0.59" size="0.01 0.04 0.012" rgba="0.1 0.1 0.1 1"/>
      <geom name="arm_l" type="capsule" fromto="0 0.12 0.5 0 0.13 0.32" size="0.022" material="robot"/>
      <geom name="arm_r" type="capsule" fromto="0 -0.12 0.5 0 -0.13 0.32" size="0.022" material="robot"/>
      <!-- Tracking side view: the camera rides with the torso. -->
      <camera name="side" pos="0.3 -1.6 0.45" xyaxes="1 0 0 0 0.2 1" fovy="45"/>
    </body>
    <!-- Feet (8 cm half-length) with their shins; dribble.py sets their x (and a small lift). -->
    <body name="foot_l" mocap="true" pos="0 0.05 0">
      <geom name="foot_l" type="box" pos="0 0 0.015" size="0.08 0.035 0.015" material="foot_l"/>
      <geom name="shin_l" type="capsule" fromto="0 0 0.03 0 0 0.28" size="0.025" material="robot"/>
    </body>
    <body name="foot_r" mocap="true" pos="0 -0.05 0">
      <geom name="foot_r" type="box" pos="0 0 0.015" size="0.08 0.035 0.015" material="foot_r"/>
      <geom name="shin_r" type="capsule" fromto="0 0 0.03 0 0 0.28" size="0.025" material="robot"/>
    </body>

    <body name="ball" pos="0 0 0.05">
      <joint name="ball_x" type="slide" axis="1 0 0" frictionloss="0.00825" damping="0"/>
      <geom name="ball" type="sphere" size="0.05" mass="0.055" material="ball"/>
    </body>
  </worldbody>
</mujoco>
