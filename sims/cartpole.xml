<!--
  Classic cart-pole (Barto, Sutton & Anderson 1983; Gymnasium CartPole-v1's constants):
  cart 1.0 kg on a frictionless track, pole 0.1 kg, half-length 0.5 m, g = 9.8 m/s^2,
  force = 10 N x ctrl with ctrl in [-1, 1].

  Why these choices (the textbook-agreement test in tests/sims/test_cartpole.py holds the
  MuJoCo trajectory within 0.01 of an RK4 integration of Barto's equations):
  - Pole inertia: Barto's equations carry the term l (4/3 - m cos^2 / M), which is the inertia of
    a uniform rod of length 2l about its pivot, (4/3) m l^2. So the pole's inertial is given
    explicitly as that rod: mass 0.1 at its centre 0.5 m up, I = m (2l)^2 / 12 = 0.1/12 about
    the hinge axis. (A capsule's inertia computed from its geometry would add the end caps and
    a radius term and break the agreement.) The visual geoms carry no mass.
  - Integrator RK4 with timestep = the 0.02 s control period (one mj_step per env step): on
    1 s of varying force from a ±0.05 start it stays within 2e-6 (m and rad) of a 1 ms RK4
    integration of the textbook equations. MuJoCo's default semi-implicit Euler errs by
    0.018 rad at 0.01 s and still 0.0036 rad at 0.002 s (ten times the steps), so RK4 is both
    the accurate and the cheap choice.
  - No friction, damping or armature anywhere; contacts are disabled (nothing touches:
    the track is drawn, not simulated), so the only forces are gravity and the motor.
  - No joint limits: the env terminates at |x| > 2.4 m and at the failure angle instead.
-->
<mujoco model="cartpole">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.02" integrator="RK4" gravity="0 0 -9.8">
    <flag contact="disable" frictionloss="disable"/>
  </option>
  <visual>
    <global offwidth="640" offheight="480"/>
    <!-- No multisampling: with software OpenGL it costs ~5x the render time. -->
    <quality offsamples="0"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>
  <default>
    <geom contype="0" conaffinity="0" mass="0"/>
    <joint damping="0" armature="0" frictionloss="0" limited="false"/>
  </default>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.85 0.9 0.95" rgb2="0.55 0.65 0.8" width="64" height="64"/>
    <texture name="ground" type="2d" builtin="checker" rgb1="0.82 0.82 0.78" rgb2="0.72 0.72 0.68" width="64" height="64"/>
    <material name="ground" texture="ground" texrepeat="8 8"/>
    <material name="track" rgba="0.25 0.25 0.28 1"/>
    <material name="cart" rgba="0.15 0.35 0.75 1"/>
    <material name="pole" rgba="0.9 0.55 0.15 1"/>
    <material name="stop" rgba="0.8 0.1 0.1 1"/>
  </asset>
  <worldbody>
    <light pos="0 -3 4" dir="0 0.6 -0.8" diffuse="0.5 0.5 0.5" castshadow="false"/>
    <geom name="floor" type="plane" pos="0 0 -0.25" size="6 6 0.1" material="ground"/>
    <!-- The track spans the legal cart positions; red posts mark |x| = 2.4 m. -->
    <geom name="track" type="box" pos="0 0 -0.12" size="2.55 0.03 0.02" material="track"/>
    <geom name="stop_left" type="box" pos="-2.4 0 -0.05" size="0.02 0.05 0.1" material="stop"/>
    <geom name="stop_right" type="box" pos="2.4 0 -0.05" size="0.02 0.05 0.1" material="stop"/>
    <geom name="centre" type="box" pos="0 0 -0.095" size="0.01 0.035 0.01" material="stop"/>
    <body name="cart" pos="0 0 0">
      <joint name="slider" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="0.01 0.01 0.01"/>
      <geom name="cart" type="box" size="0.2 0.1 0.08" material="cart"/>
      <geom name="wheel_l" type="cylinder" pos="-0.12 0 -0.08" euler="1.5708 0 0" size="0.04 0.11" rgba="0.1 0.1 0.1 1"/>
      <geom name="wheel_r" type="cylinder" pos="0.12 0 -0.08" euler="1.5708 0 0" size="0.04 0.11" rgba="0.1 0.1 0.1 1"/>
      <body name="pole" pos="0 0 0">
        <!-- Positive angle tilts the pole towards +x, as in Gymnasium's CartPole. -->
        <joint name="hinge" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0.5" mass="0.1" diaginertia="0.00833333333333 0.00833333333333 0.000001"/>
        <geom name="pole" type="capsule" fromto="0 0 0 0 0 1" size="0.025" material="pole"/>
      </body>
    </body>
    <camera name="side" pos="0 -5.2 1.1" xyaxes="1 0 0 0 0.22 1" fovy="45"/>
  </worldbody>
  <actuator>
    <motor name="force" joint="slider" gear="10" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
