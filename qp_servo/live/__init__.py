"""The wall-clock loop: a law driving a robot (a Franka through franky, or the
project's simulated arm in real time) from a camera, on absolute deadlines.

One concept per module (nothing is imported here, so that the drivers can use the
clock without importing the loop):

- :mod:`.clock`: the loop's clock (:class:`~.clock.WallClock`, and
  :class:`~.clock.ManualClock` for tests);
- :mod:`.stop`: :class:`~.stop.StopRequest` and the SIGINT / SIGTERM handlers;
- :mod:`.camera_source`: the camera interface (:class:`~.camera_source.Frame`, newest
  frame and its time);
- :mod:`.rendered_eye`: the scene rendered at the measured joints;
- :mod:`.opencv_camera`: any OpenCV ``VideoCapture``, undistorted with its calibration;
- :mod:`.safety`: the command check, the rest ramp, the camera and target watchdog;
- :mod:`.start_pose`: refusing a start far from the run's start pose, or moving there
  slowly;
- :mod:`.arm_pose`: the arm's body and camera poses at measured joints (records);
- :mod:`.metrics`: the simulated loop's metrics from the robot's measured state, plus
  late periods and latency;
- :mod:`.loop`: :class:`~.loop.LiveLoop`, the loop itself.

The drivers live with the robots: :mod:`qp_servo.robots.driver` (the interface),
:mod:`qp_servo.robots.franky_driver`, :mod:`qp_servo.robots.simulated_driver`.
"""
