"""TODO."""

from __future__ import annotations

from .args import _writable_file


def _cmd_demo(args) -> int:
    import mujoco
    import numpy as np

    from ..camera import optical_pose
    from ..rendering.renderer import EyeRenderer
    from ..scene.contract import load_scene, reset_to_home
    from ..targets.base import DESIRED_DEPTH_M
    from ..targets.registry import check_descriptor_name

    if args.descriptor is not None:
        check_descriptor_name(args.descriptor)
    scene = load_scene(args.scene or "sphere_tracking")
    names = scene.target.descriptor_names if args.descriptor is None else (args.descriptor,)
    descriptors = [scene.target.descriptor(n, DESIRED_DEPTH_M) for n in names]
    detect = scene.target.detector()
    save = _writable_file(args.save) if args.save else None
    model = scene.model
    data = mujoco.MjData(model)
    reset_to_home(model, data)
    rot, pos = optical_pose(model, data, scene.camera)
    # 0.8 m ahead, moved image right and up of the centre.
    target = model.body(scene.target_body).mocapid[0]
    data.mocap_pos[target] = pos + rot @ np.array([0.08, -0.05, 0.8])
    mujoco.mj_forward(model, data)
    with EyeRenderer(model, camera=scene.camera) as renderer:
        image = renderer.render(data)
        k = renderer.intrinsics
    print(f"eye camera {k.width}x{k.height}, f = {k.f:.2f} px, principal point ({k.cx}, {k.cy})")
    det = detect(image)
    if det is None:
        print(f"no {scene.target.kind} in view")
        return 1
    print(f"{scene.target.kind}: {det.summary()}")
    for d in descriptors:
        s, s_star = d.features(det, k), d.desired(k)
        units = ", ".join(dict.fromkeys(d.feature_units))
        print(f"{d.name:9s} s  = {np.array2string(s, precision=3)} ({units})")
        print(f"{'':9s} s* = {np.array2string(s_star, precision=3)}")
    if save is not None:
        import cv2

        from ..outputs.overlay import draw_detection

        shown = descriptors[-1]  # Its points over the image: measured and desired.
        drawn = draw_detection(
            image,
            det,
            desired_points=shown.image_points(shown.desired(k), k),
            points=shown.image_points(shown.features(det, k), k),
        )
        cv2.imwrite(str(save), drawn[:, :, ::-1])
        print(f"image with the detection ({shown.name} points) saved to {save}")
    return 0
