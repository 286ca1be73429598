<!-- Differential-drive robot for ddm_mujoco.
     Chassis: cylinder, radius 0.25 m (the robot's footprint encloses every geom), 12 kg.
     Two driven wheels (radius 0.08 m, track 0.40 m) on hinges with velocity actuators, and a
     passive frictionless casters (spheres, condim 1) in front of and behind the axle. The lidar ring sits above
     every robot geom so that no beam can hit the robot itself.
     Names used from Python live in ddm_mujoco/constants.py. -->
<mujoco model="ddm_robot">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" gravity="0 0 -9.81"/>

  <default>
    <default class="robot">
      <geom contype="1" conaffinity="1" rgba="0.2 0.35 0.8 1"/>
      <default class="wheel">
        <geom type="cylinder" size="0.08 0.012" friction="1.2 0.005 0.0001" mass="0.6"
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
    <body name="robot" pos="0 0 0.085">
      <freejoint name="robot_root"/>
      <!-- Explicit inertia: the battery sits slightly ahead of the axle, between wheels and caster. -->
      <inertial pos="0 0 0.06" mass="12" diaginertia="0.2 0.2 0.35"/>
      <geom name="chassis" class="robot" type="cylinder" size="0.25 0.06" pos="0 0 0.09"/>
      <geom name="mast" class="robot" type="cylinder" size="0.04 0.05" pos="0 0 0.2"/>
      <body name="wheel_left" pos="0 0.20 0" euler="-90 0 0">
        <joint name="wheel_left_joint" class="wheel"/>
        <geom name="wheel_left_geom" class="wheel"/>
      </body>
      <body name="wheel_right" pos="0 -0.20 0" euler="-90 0 0">
        <joint name="wheel_right_joint" class="wheel"/>
        <geom name="wheel_right_geom" class="wheel"/>
      </body>
      <geom name="caster_front" class="caster" pos="0.18 0 -0.04"/>
      <geom name="caster_rear" class="caster" pos="-0.18 0 -0.04"/>
      <!-- 2-D lidar: 360 rangefinders, 1 degree apart, ray along each site's +Z (pointing out). -->
      <site name="lidar_origin" pos="0 0 0.3" size="0.03" rgba="1 0.5 0 1" group="4"/>
      <replicate count="360" euler="0 0 1" sep="_">
        <site name="lidar" pos="0 0 0.3" zaxis="1 0 0" size="0.005" group="5" rgba="1 0 0 0.3"/>
      </replicate>
    </body>
  </worldbody>

  <contact>
    <exclude body1="robot" body2="wheel_left"/>
    <exclude body1="robot" body2="wheel_right"/>
  </contact>

  <actuator>
    <velocity name="wheel_left_motor" joint="wheel_left_joint" kv="4" ctrlrange="-25 25"
              forcerange="-3 3"/>
    <velocity name="wheel_right_motor" joint="wheel_right_joint" kv="4" ctrlrange="-25 25"
              forcerange="-3 3"/>
  </actuator>
</mujoco>
