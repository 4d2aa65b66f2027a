"""The law alone in your own loop: render, detect, compute, integrate (kinematic).

Run: python examples/own_loop.py  (prints the centre error every 0.5 s)
"""

import mujoco
import numpy as np

import qp_servo as qs

scene = qs.load_scene("panda_sphere")  # Or any MJCF path meeting the scene contract.
model, data = scene.model, mujoco.MjData(scene.model)
qs.reset_to_home(model, data)  # The scene's start pose: keyframe home, else qpos0.
target = model.body(scene.target_body).mocapid[0]
data.mocap_pos[target] += [0.0, 0.08, 0.05]  # Off-centre: something to servo on.
qpos = [model.jnt_qposadr[model.joint(j).id] for j in scene.joints]

K = qs.CameraIntrinsics.from_model(model, scene.camera, 640, 480)
period = 0.02  # s: the camera's frame period (50 Hz).
law = qs.QPLaw(scene.kinematics(), scene.target.descriptor("sphere"), K, period)
with qs.EyeRenderer(model, 640, 480, camera=scene.camera) as eye:
    for k in range(100):
        mujoco.mj_forward(model, data)
        detection = qs.detect_sphere(eye.render(data))
        q = data.qpos[qpos].copy()
        command = law.compute(qs.Observation(k * period, q, np.zeros(len(q)), detection))
        data.qpos[qpos] += period * command.qdot  # Kinematic: integrate exactly.
        if k % 25 == 0 and detection is not None:
            error = np.linalg.norm(detection.center - K.principal_point)
            print(f"t = {k * period:.2f} s  centre error {error:6.2f} px  {command.status}")
