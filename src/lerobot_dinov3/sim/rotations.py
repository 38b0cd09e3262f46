"""rotation_6d, Diffusion Policy's action rotation representation, on top of scipy.

The 6-d vector is the first two *rows* of the rotation matrix, flattened (pytorch3d's
`matrix_to_rotation_6d`, which Diffusion Policy's RotationTransformer uses). The inverse
Gram-Schmidt-orthonormalises those rows and completes the frame with their cross product.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def matrix_to_rotation_6d(matrix: np.ndarray) -> np.ndarray:
    matrix = np.asarray(matrix, dtype=np.float64)
    return matrix[..., :2, :].reshape(*matrix.shape[:-2], 6)


def rotation_6d_to_matrix(rot6d: np.ndarray) -> np.ndarray:
    rot6d = np.asarray(rot6d, dtype=np.float64)
    a1, a2 = rot6d[..., :3], rot6d[..., 3:6]
    b1 = a1 / np.linalg.norm(a1, axis=-1, keepdims=True)
    b2 = a2 - np.sum(b1 * a2, axis=-1, keepdims=True) * b1
    b2 = b2 / np.linalg.norm(b2, axis=-1, keepdims=True)
    b3 = np.cross(b1, b2)
    return np.stack([b1, b2, b3], axis=-2)


def axis_angle_to_rotation_6d(rotvec: np.ndarray) -> np.ndarray:
    rotvec = np.asarray(rotvec, dtype=np.float64)
    flat = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix()
    return matrix_to_rotation_6d(flat).reshape(*rotvec.shape[:-1], 6)


def rotation_6d_to_axis_angle(rot6d: np.ndarray) -> np.ndarray:
    rot6d = np.asarray(rot6d, dtype=np.float64)
    flat = rotation_6d_to_matrix(rot6d.reshape(-1, 6))
    return Rotation.from_matrix(flat).as_rotvec().reshape(*rot6d.shape[:-1], 3)
