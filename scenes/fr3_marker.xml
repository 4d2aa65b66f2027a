<!--
  The marker tracking scene for the Franka Research 3 (fr3.xml): the floor, lights and
  rendering settings of sphere_world.xml, and the square fiducial marker of
  marker_tracking.xml (AprilTag 36h11 id 0, qp_servo.marker_texture) on the mocap body
  `target`, declared as there.

  The body frame of `target` is the marker frame of qp_servo.marker: origin at the
  centre of the printed face, x right and y down as printed, z into the marker (away
  from a camera that faces it). At `home` (fr3.xml, franky-sim's start pose) the eye
  camera looks straight down: optical x (image right) along world -y, y (image down)
  along world -x, z forward along world -z, to within 4e-4 rad of roll about its axis
  (q7 = 0.785, not pi/4). The marker lies flat, printed face up, 0.8 m below the
  camera on its optical axis, with those axes (xyaxes "0 -1 0 -1 0 0"): upright in
  the image.

  The marker: a thin box geom `marker` whose face at body z = 0 (towards the camera)
  carries the texture marker_apriltag36h11_0.png (see marker_tracking.xml). The black
  square is 0.10 m across (the custom numeric `marker_size`); the box's face is 0.125 m
  for the white quiet zone. The custom text `marker_dictionary` and numeric
  `marker_id` name the marker.
-->
<mujoco model="fr3_marker">
  <include file="fr3.xml"/>
  <include file="sphere_world.xml"/>

  <custom>
    <numeric name="marker_size" data="0.10"/>
    <numeric name="marker_id" data="0"/>
    <text name="marker_dictionary" data="DICT_APRILTAG_36h11"/>
  </custom>

  <asset>
    <texture name="marker" type="2d" file="marker_apriltag36h11_0.png" vflip="true"/>
    <material name="marker" texture="marker" specular="0" shininess="0" reflectance="0"/>
  </asset>

  <worldbody>
    <body name="target" mocap="true" pos="0.584434179 0.0000119449 0.364805763"
          xyaxes="0 -1 0 -1 0 0">
      <geom name="marker" type="box" pos="0 0 0.002" size="0.0625 0.0625 0.002"
            material="marker" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
