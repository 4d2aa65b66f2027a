<!--
  The tracking scene: the Puma 560 with its eye-in-hand camera (puma560.xml), a red
  sphere of radius 0.05 m on a mocap body (moved by the target trajectory), a grey
  floor and two lights. Rendering is set up for fast headless rendering: no shadows
  (shadowsize 0), no multisampling (offsamples 0). The offscreen buffer is
  1280x960 so that the eye camera can render up to that size; its default image is
  640x480 with fovy 60 deg (see puma560.xml), both configurable from Python.
  The default sphere position is 0.8 m ahead of the camera at qn.
-->
<mujoco model="sphere_tracking">
  <include file="puma560.xml"/>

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
    <geom name="floor" type="plane" size="3 3 0.05" material="floor"/>
    <body name="target" mocap="true" pos="1.45630315 -0.15005 0.62747573">
      <geom name="target_sphere" type="sphere" size="0.05" rgba="0.85 0.05 0.05 1"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
