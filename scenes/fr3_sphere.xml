<!--
  The tracking scene for the Franka Research 3 (fr3.xml): the shared world of
  sphere_world.xml (floor, lights, fast headless rendering settings, as in
  sphere_tracking.xml) and a red sphere of radius 0.05 m on a mocap body `target`
  (moved by the target trajectory).

  The sphere's default position is 0.8 m along the eye camera's optical axis at the
  keyframe `home` (fr3.xml, franky-sim's start pose): camera at (0.584434179,
  0.0000119449, 1.164805763) looking straight down (world -z), so the sphere is
  centred in the image, 0.315 m above the floor at its lowest point. The keyframe
  `home` comes from fr3.xml; its mocap_pos defaults to this body position.
-->
<mujoco model="fr3_sphere">
  <include file="fr3.xml"/>
  <include file="sphere_world.xml"/>

  <worldbody>
    <body name="target" mocap="true" pos="0.584434179 0.0000119449 0.364805763">
      <geom name="target_sphere" type="sphere" size="0.05" rgba="0.85 0.05 0.05 1"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
