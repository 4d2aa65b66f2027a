<!--
  The world shared by the tracking scenes (sphere_tracking.xml for the Puma 560,
  panda_sphere.xml, ur5e_sphere.xml): visual settings, floor and lights, moved here
  unchanged from sphere_tracking.xml (which compiles to a byte-identical model with
  this include). Rendering is set up for fast headless rendering: no shadows
  (shadowsize 0), no multisampling (offsamples 0); the offscreen buffer is 1280x960
  so that the eye camera can render up to that size. The floor's third size, 0.25 m,
  is the spacing of the quads MuJoCo draws the plane with (its lighting is computed
  at their corners): at 0.05 m it drew 120 x 120 quads, 0.4 ms of a 640x480 frame
  on llvmpipe (benchmarks/render_cost.py); at 0.25 m the floor's pixels differ by at
  most 2 grey levels, and no metric changes in the 10 built-in cases checked (issue
  14, docs/performance.md).

  The red target sphere is not in this file: its mocap body `target` sits at a
  different place for each arm (0.8 m along the eye's optical axis at `home`), and an
  included file cannot be parameterised, so each tracking scene declares it.
  Not a scene on its own (it has no arm); it is meant to be <include>d.
-->
<mujoco model="sphere_world">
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
    <geom name="floor" type="plane" size="3 3 0.25" material="floor"/>
  </worldbody>
</mujoco>
