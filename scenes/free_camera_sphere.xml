<!--
  The free-flying camera (qp-servo run robot free-camera): ViSP's simulated camera,
  the toolbox's IBVS setting. The camera `eye` sits on the mocap body `camera_rig`,
  which qp_servo moves by integrating the law's twist exactly on SE(3); no arm.
  At the start the camera is 1 m above the floor looking along world +x, image right
  along world -y and image down along world -z; the red sphere (radius 0.05 m) is
  0.8 m ahead on the optical axis. Rendering settings as sphere_tracking.xml.
-->
<mujoco model="free_camera_sphere">
  <visual>
    <quality shadowsize="0" offsamples="0" numslices="64" numstacks="32"/>
    <global offwidth="1280" offheight="960"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.4 0.4 0.4" specular="0 0 0"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.42 0.44 0.46" rgb2="0.36 0.38 0.40"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
  </asset>

  <worldbody>
    <light name="key" pos="1.0 -1.0 2.5" dir="-0.2 0.3 -1" diffuse="0.6 0.6 0.6" castshadow="false"/>
    <light name="fill" pos="-1.0 1.0 2.0" dir="0.4 -0.3 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <!-- Quads of 0.25 m, as in sphere_world.xml (which says why). -->
    <geom name="floor" type="plane" size="3 3 0.25" material="floor"/>
    <body name="camera_rig" mocap="true" pos="0 0 1.0">
      <geom name="camera_body" type="box" size="0.02 0.02 0.02" rgba="0.1 0.1 0.1 1"
            contype="0" conaffinity="0"/>
      <camera name="eye" pos="0 0 0" xyaxes="0 -1 0 0 0 1" fovy="60" resolution="640 480"/>
    </body>
    <body name="target" mocap="true" pos="0.8 0 1.0">
      <geom name="target_sphere" type="sphere" size="0.05" rgba="0.85 0.05 0.05 1"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
