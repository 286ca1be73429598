<!-- "jackal" preset: a differential-drive robot the size of a Clearpath Jackal, for BARN.
     Box chassis 0.508 x 0.430 m (the Jackal's footprint), 17 kg; two driven wheels of radius
     0.098 m on a 0.376 m track (the Jackal's wheel separation; its four skid-steer wheels are
     modelled as two wheels on the axle plus two frictionless casters 0.131 m ahead and behind,
     its wheelbase), velocity actuators for 2 m/s (its top speed). The lidar ring sits above every
     robot geom; the world builder shapes it like the Jackal's Hokuyo (270 degrees, 720 beams).
     Element names are those of robot.xml (ddm_mujoco/constants.py). -->
<mujoco model="jackal">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.005" integrator="implicitfast" gravity="0 0 -9.81"/>

  <default>
    <default class="robot">
      <geom contype="1" conaffinity="1" rgba="0.85 0.7 0.1 1"/>
      <default class="wheel">
        <geom type="cylinder" size="0.098 0.012" friction="1.2 0.005 0.0001" mass="0.8"
              rgba="0.1 0.1 0.1 1" condim="3"/>
        <joint type="hinge" axis="0 0 1" damping="0.01" armature="0.001"/>
      </default>
      <default class="caster">
        <geom type="sphere" size="0.04" condim="1" priority="1" friction="0 0 0" mass="0.1"
              rgba="0.6 0.6 0.6 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="robot" pos="0 0 0.103">
      <freejoint name="robot_root"/>
      <inertial pos="0 0 0.05" mass="17" diaginertia="0.35 0.45 0.6"/>
      <geom name="chassis" class="robot" type="box" size="0.254 0.215 0.07" pos="0 0 0.1"/>
      <geom name="mast" class="robot" type="cylinder" size="0.04 0.06" pos="0 0 0.23"/>
      <body name="wheel_left" pos="0 0.188 0" euler="-90 0 0">
        <joint name="wheel_left_joint" class="wheel"/>
        <geom name="wheel_left_geom" class="wheel"/>
      </body>
      <body name="wheel_right" pos="0 -0.188 0" euler="-90 0 0">
        <joint name="wheel_right_joint" class="wheel"/>
        <geom name="wheel_right_geom" class="wheel"/>
      </body>
      <geom name="caster_front" class="caster" pos="0.131 0 -0.058"/>
      <geom name="caster_rear" class="caster" pos="-0.131 0 -0.058"/>
      <site name="lidar_origin" pos="0 0 0.33" size="0.03" rgba="1 0.5 0 1" group="4"/>
      <replicate count="360" euler="0 0 1" sep="_">
        <site name="lidar" pos="0 0 0.33" zaxis="1 0 0" size="0.005" group="5" rgba="1 0 0 0.3"/>
      </replicate>
    </body>
  </worldbody>

  <contact>
    <exclude body1="robot" body2="wheel_left"/>
    <exclude body1="robot" body2="wheel_right"/>
  </contact>

  <actuator>
    <velocity name="wheel_left_motor" joint="wheel_left_joint" kv="5" ctrlrange="-21 21"
              forcerange="-4 4"/>
    <velocity name="wheel_right_motor" joint="wheel_right_joint" kv="5" ctrlrange="-21 21"
              forcerange="-4 4"/>
  </actuator>
</mujoco>
