"""
Offscreen pictures of the humanoid: a pose (qpos) in, an RGB image out.

MuJoCo renders through OpenGL; on machines without a display the set-up selects EGL with
Mesa's software rasterizer (``MUJOCO_GL=egl``, set here when unset), which costs about
10 ms per 320x240 frame on one core.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable, Optional, Sequence

import numpy as np

from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.model import build_model, HumanoidConfig, TRACK_CAMERA


def _select_gl() -> None:
    os.environ.setdefault('MUJOCO_GL', 'egl')


class AvatarRenderer:
    """Render the humanoid in given poses from the tracking camera."""

    def __init__(self, config: HumanoidConfig = HumanoidConfig(), width: int = 480,
                 height: int = 360) -> None:
        _select_gl()
        import mujoco
        self._mujoco = mujoco
        self.model = build_model(config)
        self.data = mujoco.MjData(self.model)
        self._renderer = mujoco.Renderer(self.model, height, width)
        # The free root joint comes first in qpos (3 position + 4 quaternion entries).
        self._root_qpos = int(self.model.jnt_qposadr[0])
        self._hinge_qpos = np.array([int(self.model.joint(n).qposadr[0])
                                     for n in smpl.HINGE_NAMES])

    def render(self, root_pos: np.ndarray, root_quat_wxyz: np.ndarray,
               hinges: np.ndarray) -> np.ndarray:
        """Return an (H, W, 3) uint8 image of the humanoid in this pose."""
        qpos = self.data.qpos
        qpos[self._root_qpos:self._root_qpos + 3] = root_pos
        qpos[self._root_qpos + 3:self._root_qpos + 7] = root_quat_wxyz
        qpos[self._hinge_qpos] = hinges
        self._mujoco.mj_forward(self.model, self.data)
        self._renderer.update_scene(self.data, camera=TRACK_CAMERA)
        return self._renderer.render().copy()

    def close(self) -> None:
        """Release the GL context (OSMesa/EGL complain at exit otherwise)."""
        self._renderer.close()


def write_video(frames: Iterable[np.ndarray], path: Path, fps: float,
                size: Optional[tuple[int, int]] = None) -> Path:
    """Write RGB frames to an MP4 (mp4v) file; return its path."""
    import cv2
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = None
    try:
        for frame in frames:
            if writer is None:
                h, w = frame.shape[:2] if size is None else size[::-1]
                writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*'mp4v'), fps,
                                         (w, h))
            writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    finally:
        if writer is not None:
            writer.release()
    return path


def side_by_side(panels: Sequence[tuple[np.ndarray, str]]) -> np.ndarray:
    """Label each (H, W, 3) image in its top-left corner and join them left to right."""
    import cv2
    for image, label in panels:
        cv2.putText(image, label, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1,
                    cv2.LINE_AA)
    return np.concatenate([image for image, _ in panels], axis=1)
