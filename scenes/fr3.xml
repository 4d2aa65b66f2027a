<!--
  Franka Research 3 (FR3), modified (Craig, proximal) DH, on a 0.6 m pedestal, with an
  eye-in-hand camera. No gripper.

  Sources of every number, and where they agree:
  - Kinematics: Franka's published DH table (Franka Control Interface documentation,
    "Robot and interface specifications", Denavit-Hartenberg parameters, FR3; the same
    table as the Panda's, scenes/panda.xml):
        joint  a_{i-1} (m)  d_i (m)  alpha_{i-1} (rad)
          1     0           0.333     0
          2     0           0        -pi/2
          3     0           0.316     pi/2
          4     0.0825      0         pi/2
          5    -0.0825      0.384    -pi/2
          6     0           0         pi/2
          7     0.088       0         pi/2
        flange  0           0.107     0
    franky's own FR3 URDF (franky-control 2.0.0, `robot.model_urdf` from franky-sim
    1.0.4, byte-identical to franky_sim/assets/fr3_clean.urdf, from
    franka_description) has exactly these joint origins (joint8 = the flange,
    0.107 m); tests/test_fr3.py checks the flange of this file against the table and
    against franky's own model (`robot.model.pose(Frame.Flange, state)`).
  - Limits: the FCI page above, "Limits for Franka Research 3" (the FR3 datasheet):
        q_min = (-2.7437, -1.7837, -2.9007, -3.0421, -2.8065,  0.5445, -3.0159) rad
        q_max = ( 2.7437,  1.7837,  2.9007, -0.1518,  2.8065,  4.5169,  3.0159) rad
        qdot_max = (2.62 x4, 5.26, 4.18, 5.26) rad/s, qddot_max = 10 rad/s^2 each,
        jerk 5000 rad/s^3 each, tau_max = (87 x4, 12 x3) N m.
    Checked against franky and franky-sim (read on this machine):
    * franky-sim's MJCF (franky_sim/assets/fr3.xml, from mujoco_menagerie): the same
      position ranges and torque ranges (actuatorfrcrange 87 / 12); no velocity limits.
    * franky's URDF <limit> tags: the same velocities (2.62 x4, 5.26, 4.18, 5.26) and
      efforts (87 x4, 12 x3), but WIDER position limits, not the datasheet's:
      (+-2.9007, +-1.8361, +-2.9007, [-3.077, -0.1169], +-2.8763, [0.4398, 4.6216],
      +-3.0508). This file uses the datasheet's (the narrower) ranges.
    * franky's own limits (robot.joint_*_limit, at their .max, which cannot be raised)
      are the Panda's, not the FR3's: velocity (2.175 x4, 2.61 x3) rad/s, acceleration
      (15, 7.5, 10, 12.5, 15, 20, 20) rad/s^2, jerk (7500, 3750, 5000, 6250, 7500,
      10000, 10000) rad/s^3. franky refuses a command above them.
    * The FR3 also lowers its velocity limit near the position limits
      (position-based velocity limits in the URDF, libfranka's
      computeUpperLimitsJointVelocity): not modelled; the law's braking margin
      (hinge_configuration_limit) keeps clear of the limits.

  Law's bounds (actuator ctrlrange): the tighter of the FR3's published velocity and
  franky's, times the safety factor 0.5 (the default for a first servoing run on the
  arm: half of what either allows):
        min((2.62 x4, 5.26, 4.18, 5.26), (2.175 x4, 2.61 x3)) = (2.175 x4, 2.61 x3),
        x 0.5 = (1.0875 x4, 1.305 x3) rad/s.
  The model carries the numbers code needs, in <custom><numeric> (read them with
  model.numeric("name").data):
        velocity_limit      (2.175 x4, 2.61 x3) rad/s: min(published, franky), unscaled;
        acceleration_limit  min(10, franky's) = (10, 7.5, 10, 10, 10, 10, 10) rad/s^2;
        jerk_limit          min(5000, franky's) = (5000, 3750, 5000 x5) rad/s^3;
        safety_factor       0.5: the law's bound is safety_factor x each limit (the
                            ctrlrange is safety_factor x velocity_limit).
  The acceleration and jerk limits are the arm's (what a driver sets franky's
  joint_acceleration_limit / joint_jerk_limit to), not yet scaled by the factor.

  - Inertials of links 1..7: franka_description's FR3 URDF as franky serves it
    (robot.model_urdf): mass, centre of mass and inertia tensor about it, in the link
    frame, which is the Craig frame {i} (the URDF's joint origins are the DH table);
    written unchanged (fullinertia order xx yy zz xy xz yz). Every tensor satisfies
    the triangle inequality (the tightest, link 7, by 3.7e-7 kg m^2). Link 0 is
    welded to the pedestal and needs none.
  - Armature: G^2 Jm from the same URDF's <dynamics> tags (gear_ratio, motor_inertia):
    joints 1-2: 120^2 x 4.206399e-5 = 0.605721456 kg m^2, joints 3-4: 120^2 x
    3.211626e-5 = 0.462474144, joints 5-7: 80^2 x 3.211626e-5 = 0.205544064.
    (franky-sim's menagerie MJCF uses 0.195 and 0.074 instead: its simulated arm is
    lighter at the motor side than this one.)

  Recipe (exact for Craig DH, as scenes/panda.xml): body i carries hinge i about its
  local z at its origin, which is the Craig frame {i}; body i sits in body i-1 at the
  fixed transform Rx(alpha_{i-1}) Tx(a_{i-1}) Tz(d_i), i.e.
  pos = (a_{i-1}, -sin(alpha_{i-1}) d_i, cos(alpha_{i-1}) d_i), quat = Rx(alpha_{i-1}).
  The site `flange` is the flange frame, Tz(0.107) in frame {7}.
  The body `base` is the robot's base frame (franky's O frame, link0), 0.6 m above the
  floor on a pedestal: at `home` the eye looks down (see below), and a target 0.8 m
  along its optical axis is then 0.365 m above the floor (0.8 m from an arm on the
  floor would put it 0.235 m under the floor, hidden by it), so a vertical motion of
  +-0.2 m stays above the floor too.

  Actuation: one velocity servo per joint, tau = kv (qdot_cmd - qdot), on an arm
  whose gravity is compensated through the actuators (body gravcomp = 1 and joint
  actuatorgravcomp), so the compensation counts against the torque limit: each joint's
  actuatorfrcrange is its rated torque (87 / 12 N m), which clamps servo plus
  compensation together; the servos' forcerange is the same.
  kv = M_jj(home) / tau_s with tau_s = 10 ms (as panda.xml), M_jj the diagonal of the
  joint-space inertia (mj_fullM, armature included) at the keyframe `home`:
  M_jj = (1.830, 3.120, 1.654, 1.296, 0.233, 0.236, 0.206) kg m^2, so
  kv = (183, 312, 165, 130, 23.3, 23.6, 20.6) N m s/rad. A velocity step of 0.2 rad/s
  on any one joint at `home` reaches at least 96.9 % of the command after 50 ms and
  99.8 % after 100 ms (a step to the full bound: 95.3 % after 50 ms, joint 2 being
  torque-limited at first). In the closed loop (qp, circle, 8 s, dynamic) every kv
  scaled by 0.25 / 0.5 / 1 / 2 gives 0.93 / 0.63 / 0.50 / 0.42 px of steady centre
  error against 0.35 px in kinematic mode: 1 (tau_s = 10 ms) keeps the Panda's
  servo time constant; doubling it buys 0.08 px. The gravity load at `home`,
  (0, -25.9, 0, 19.0, 0.8, 1.6, 0) N m, uses at most 30 % of a torque limit.

  Eye-in-hand camera `eye`, mounted as panda.xml's: 60 mm along the tool axis (flange
  z) and 30 mm off it, in the frame of a Franka Hand, which sits on the flange turned
  by -pi/4 about the tool axis: the offset and the camera's "up" are along
  (cos, sin)(-pi/4) in flange x-y. The optical axis is the flange z axis. In the
  flange frame the optical frame (x right, y down, z forward) is at
  t = (0.03 cos(pi/4), -0.03 sin(pi/4), 0.06) m, rotated by +pi/4 about z:
  quaternion (w, x, y, z) = (cos(pi/8), 0, 0, sin(pi/8)); scenes/fr3_eye_mount.json
  holds the same values (tests/test_fr3.py checks it). The MuJoCo camera looks along
  its -z with +y up: R_optical = R_mujoco_cam diag(1, -1, -1).
  At `home` it looks straight down (world -z), image right along world -y and image
  up along world +x (away from the arm); its centre is at (0.5844, 0, 1.1648) m.

  Keyframe `home` (rad): (0, 0, 0, -1.57, 0, 1.57, 0.785), franky-sim's start pose:
  robot.state.q read from `franky-sim -s mujoco` (1.0.4) right after connecting was
  (-8.7e-09, 7.2e-06, -1.1e-08, -1.5700135, 1.3e-05, 1.5699989, 0.7850000), which
  rounds at 1e-4 rad to franky_sim.constants.DEFAULT_INITIAL_JOINT_POS, the values
  used here (franky-sim's hold then lets joint 2 drift by ~3e-5 rad in 0.5 s).
  Joint 6 is 1.03 rad from its lower limit, every other joint farther. At q2 = 0 the
  axes of joints 1 and 3 are collinear, so their Jacobian columns are equal: the
  flange Jacobian keeps rank 6 (singular values (1.855, 1.854, 1.006, 0.420, 0.414,
  0.149)), its null space is q1 = -q3, and joints 1 and 3 move the camera alike.
-->
<mujoco model="fr3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" gravity="0 0 -9.81"/>

  <custom>
    <numeric name="velocity_limit" data="2.175 2.175 2.175 2.175 2.61 2.61 2.61"/>
    <numeric name="acceleration_limit" data="10 7.5 10 10 10 10 10"/>
    <numeric name="jerk_limit" data="5000 3750 5000 5000 5000 5000 5000"/>
    <numeric name="safety_factor" data="0.5"/>
  </custom>

  <default>
    <joint type="hinge" axis="0 0 1" damping="0" actuatorgravcomp="true"/>
    <geom contype="0" conaffinity="0" rgba="0.92 0.92 0.92 1"/>
    <velocity forcelimited="true"/>
    <default class="shoulder">
      <joint armature="0.605721456" actuatorfrcrange="-87 87"/>
      <velocity ctrlrange="-1.0875 1.0875" forcerange="-87 87"/>
    </default>
    <default class="elbow">
      <joint armature="0.462474144" actuatorfrcrange="-87 87"/>
      <velocity ctrlrange="-1.0875 1.0875" forcerange="-87 87"/>
    </default>
    <default class="wrist">
      <joint armature="0.205544064" actuatorfrcrange="-12 12"/>
      <velocity ctrlrange="-1.305 1.305" forcerange="-12 12"/>
    </default>
    <default class="dark">
      <geom rgba="0.25 0.25 0.28 1"/>
    </default>
  </default>

  <worldbody>
    <geom name="pedestal" type="cylinder" fromto="0 0 0 0 0 0.6" size="0.1" class="dark"/>
    <!-- link 0, the base frame: geometry only, welded to the pedestal -->
    <body name="base" pos="0 0 0.6">
      <geom name="link0" type="cylinder" fromto="0 0 0 0 0 0.14" size="0.09"/>
      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <joint name="joint1" class="shoulder" range="-2.7437 2.7437"/>
        <inertial pos="0.0000004128 -0.0181251324 -0.0386035970" mass="2.9274653454"
                  fullinertia="0.023927316485107913 0.0224821613275756 0.006350098258530016
                               1.3317903455714081e-05 -0.00011404774918616684
                               -0.0019950320628240115"/>
        <geom type="capsule" fromto="0 0 -0.19 0 0 -0.06" size="0.065"/>
        <body name="link2" pos="0 0 0" quat="0.7071067811865476 -0.7071067811865476 0 0"
              gravcomp="1">
          <joint name="joint2" class="shoulder" range="-1.7837 1.7837"/>
          <inertial pos="0.0031828864 -0.0743221644 0.0088146084" mass="2.9355370338"
                    fullinertia="0.041938946257609425 0.02514514885014724 0.06170214472888839
                                 0.00020257331521090626 0.004077784227179924
                                 -0.0042252158006570156"/>
          <geom type="cylinder" fromto="0 0 -0.065 0 0 0.065" size="0.065"/>
          <geom type="capsule" fromto="0 -0.06 0 0 -0.2 0" size="0.06"/>
          <body name="link3" pos="0 -0.316 0" quat="0.7071067811865476 0.7071067811865476 0 0"
                gravcomp="1">
            <joint name="joint3" class="elbow" range="-2.9007 2.9007"/>
            <inertial pos="0.0407015686 -0.0048200565 -0.0289730823" mass="2.2449013699"
                      fullinertia="0.02410142547240885 0.01974053266708178 0.019044494482244823
                                   0.002404694559042109 -0.002856269270114313
                                   -0.002104212683891874"/>
            <geom type="capsule" fromto="0 0 -0.12 0 0 -0.05" size="0.06"/>
            <geom type="capsule" fromto="0 0 -0.03 0.0825 0 -0.03" size="0.055"/>
            <body name="link4" pos="0.0825 0 0" quat="0.7071067811865476 0.7071067811865476 0 0"
                  gravcomp="1">
              <joint name="joint4" class="elbow" range="-3.0421 -0.1518"/>
              <inertial pos="-0.0459100965 0.0630492960 -0.0085187868" mass="2.6155955791"
                        fullinertia="0.03452998321913202 0.028881621933049058 0.04125471171146641
                                     0.01322552265982813 0.01015142998484113
                                     -0.0009762833870704552"/>
              <geom type="cylinder" fromto="0 0 -0.06 0 0 0.06" size="0.06" class="dark"/>
              <geom type="capsule" fromto="0 0 0.03 -0.0825 0 0.03" size="0.055"/>
              <body name="link5" pos="-0.0825 0.384 0"
                    quat="0.7071067811865476 -0.7071067811865476 0 0" gravcomp="1">
                <joint name="joint5" class="wrist" range="-2.8065 2.8065"/>
                <inertial pos="-0.0016039605 0.0292536262 -0.0972965990" mass="2.3271207594"
                          fullinertia="0.051610278463662895 0.04787729713371481
                                       0.016423625579357254 -0.005715173387783472
                                       -0.0035673167625872135 0.010673985108535986"/>
                <geom type="capsule" fromto="0 0 -0.32 0 0 -0.1" size="0.055"/>
                <geom type="capsule" fromto="0 0.06 -0.1 0 0.06 -0.01" size="0.035"/>
                <body name="link6" pos="0 0 0" quat="0.7071067811865476 0.7071067811865476 0 0"
                      gravcomp="1">
                  <joint name="joint6" class="wrist" range="0.5445 4.5169"/>
                  <inertial pos="0.0597131221 -0.0410294666 -0.0101692726" mass="1.8170376524"
                            fullinertia="0.005412333594383447 0.014058329545509979
                                         0.016080817924212554 0.006193456360285834
                                         0.0014219289306117652 -0.0013140753741120031"/>
                  <geom type="cylinder" fromto="0 0 -0.05 0 0 0.03" size="0.05" class="dark"/>
                  <geom type="capsule" fromto="0.01 0 0 0.088 0 0" size="0.045"/>
                  <body name="link7" pos="0.088 0 0"
                        quat="0.7071067811865476 0.7071067811865476 0 0" gravcomp="1">
                    <joint name="joint7" class="wrist" range="-3.0159 3.0159"/>
                    <inertial pos="0.0045225817 0.0086261921 -0.0161633251" mass="0.6271432862"
                              fullinertia="0.00021092389150104718 0.00017718568002411474
                                           5.993190599659971e-05 -2.433299114461931e-05
                                           4.564480393778983e-05 8.744070223226438e-05"/>
                    <geom type="cylinder" fromto="0 0 -0.04 0 0 0.08" size="0.045"/>
                    <geom type="cylinder" fromto="0 0 0.08 0 0 0.107" size="0.032" class="dark"/>
                    <site name="flange" pos="0 0 0.107" size="0.01"/>
                    <!-- The eye: the flange's Tz(0.107) composed with the mount of
                         fr3_eye_mount.json (flange frame: t = (0.0212..., -0.0212..., 0.06)). -->
                    <geom name="eye_body" type="box"
                          pos="0.021213203435596427 -0.021213203435596427 0.152"
                          quat="0.9238795325112867 0 0 -0.3826834323650898"
                          size="0.015 0.015 0.015" rgba="0.1 0.1 0.1 1"/>
                    <camera name="eye" pos="0.021213203435596427 -0.021213203435596427 0.167"
                            xyaxes="0.7071067811865476 0.7071067811865476 0 0.7071067811865476 -0.7071067811865476 0"
                            fovy="60" resolution="640 480"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="v1" joint="joint1" class="shoulder" kv="183"/>
    <velocity name="v2" joint="joint2" class="shoulder" kv="312"/>
    <velocity name="v3" joint="joint3" class="elbow" kv="165"/>
    <velocity name="v4" joint="joint4" class="elbow" kv="130"/>
    <velocity name="v5" joint="joint5" class="wrist" kv="23.3"/>
    <velocity name="v6" joint="joint6" class="wrist" kv="23.6"/>
    <velocity name="v7" joint="joint7" class="wrist" kv="20.6"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0 -1.57 0 1.57 0.785"/>
  </keyframe>
</mujoco>
