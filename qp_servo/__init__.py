"""qp_servo: image-based visual servoing of a simulated Puma 560.

Rendering is headless by default: MuJoCo picks its OpenGL backend from ``MUJOCO_GL``
when it is first imported, so we set ``MUJOCO_GL=egl`` here, before importing
mujoco, unless the user has chosen a backend already.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
