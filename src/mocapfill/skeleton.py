"""Forward kinematics for skeletal motion formats (BVH, ASF/AMC).

Skeletal files store joint angles; mocapfill works on 3D points, so each joint becomes one
point through forward kinematics, in the file's own world frame and length units.
"""

from __future__ import annotations

import numpy as np


def axis_rotation(axis: str, angles_deg: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about one coordinate axis ('X', 'Y' or 'Z').

    Examples
    --------
    >>> import numpy as np
    >>> np.round(axis_rotation("Z", 90.0) @ [1.0, 0.0, 0.0], 6).tolist()
    [0.0, 1.0, 0.0]
    >>> axis_rotation("Z", [0.0, 45.0, 90.0]).shape
    (3, 3, 3)
    """
    a = np.deg2rad(np.asarray(angles_deg, dtype=np.float64))
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    axis = axis.upper()
    if axis == "X":
        rows = ((one, zero, zero), (zero, c, -s), (zero, s, c))
    elif axis == "Y":
        rows = ((c, zero, s), (zero, one, zero), (-s, zero, c))
    elif axis == "Z":
        rows = ((c, -s, zero), (s, c, zero), (zero, zero, one))
    else:
        raise ValueError(f"unknown rotation axis {axis!r}")
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def euler_matrix(angles_deg: np.ndarray, axes: str) -> np.ndarray:
    """``R = R_axes[0](a0) @ R_axes[1](a1) @ ...`` for angles (..., len(axes)) in degrees.

    This is the BVH convention (channels listed outermost first). For Acclaim's "XYZ"
    (rotate about X first, in fixed axes) pass the reversed axes and angles.

    Examples
    --------
    >>> import numpy as np
    >>> r = euler_matrix([90.0, 90.0], "ZX")
    >>> bool(np.allclose(r, axis_rotation("Z", 90.0) @ axis_rotation("X", 90.0)))
    True
    """
    angles_deg = np.asarray(angles_deg, dtype=np.float64)
    shape = angles_deg.shape[:-1]
    out = np.broadcast_to(np.eye(3), shape + (3, 3)).copy()
    for k, axis in enumerate(axes):
        out = out @ axis_rotation(axis, angles_deg[..., k])
    return out
