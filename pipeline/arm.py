"""A robot arm's kinematics as the pipeline needs it: σ and the wrist centre from joint angles.

The preprocessing stages never import :mod:`pipeline.simulate`; this module is the arm
model both share. A robot log that holds joint angles but no σ (a ROS 2 bag's
``sensor_msgs/msg/JointState``) gets σ and the wrist-centre position from here
(:func:`sigma_and_wrist`), through the same Denavit–Hartenberg chain the simulator's
:class:`pipeline.simulate.kinematics.ArmModel` is tested against.

σ is the arm's 3×3 Jacobian's smallest singular value (joints 1–3 at the wrist centre,
the origin of DH frame 4), scaled to 1 at :data:`REFERENCE_POSE` (see
:mod:`pipeline.simulate.kinematics` for why the arm's Jacobian and not the flange's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DHParameters:
    """Standard Denavit–Hartenberg parameters of a 6-joint arm (metres, radians)."""

    d: tuple[float, ...]
    a: tuple[float, ...]
    alpha: tuple[float, ...]


UR10 = DHParameters(
    d=(0.1273, 0.0, 0.0, 0.163941, 0.1157, 0.0922),
    a=(0.0, -0.612, -0.5723, 0.0, 0.0, 0.0),
    alpha=(math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0),
)
"""The UR10's standard DH parameters (Universal Robots)."""

REFERENCE_POSE = (0.0, -math.pi / 2, math.pi / 2, 0.0, 0.0, 0.0)
"""The pose where σ = 1: upper arm vertical, elbow at a right angle."""

WRIST_FRAME = 4
"""Index of the DH frame whose origin is the wrist centre (wrist-1 and wrist-2 axes meet there)."""


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """The 4×4 homogeneous transform of one standard DH link: Rz(θ) Tz(d) Tx(a) Rx(α)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def forward_kinematics(q, dh: DHParameters = UR10) -> np.ndarray:
    """Every frame of the chain in the base frame.

    Parameters
    ----------
    q : array-like, shape (6,)
        Joint angles in radians.
    dh : DHParameters
        The arm (default: the UR10).

    Returns
    -------
    frames : ndarray, shape (7, 4, 4)
        ``frames[0]`` is the base, ``frames[i]`` the frame after joint ``i``;
        ``frames[6]`` is the flange.
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (len(dh.d),):
        raise ValueError(f"q must have shape ({len(dh.d)},), got {q.shape}")
    frames = np.empty((len(q) + 1, 4, 4))
    frames[0] = np.eye(4)
    for i, theta in enumerate(q):
        frames[i + 1] = frames[i] @ dh_transform(theta, dh.d[i], dh.a[i], dh.alpha[i])
    return frames


def geometric_jacobian(q, dh: DHParameters = UR10, *, frame: int | None = None,
                       n_joints: int | None = None) -> np.ndarray:
    """The geometric Jacobian (linear rows on top of angular rows) at a frame's origin.

    Column ``i`` is ``[z_i × (p − o_i); z_i]`` for the revolute joint ``i`` whose
    axis ``z_i`` passes through ``o_i``.

    Parameters
    ----------
    q : array-like, shape (6,)
        Joint angles in radians.
    dh : DHParameters
        The arm.
    frame : int | None
        The frame whose origin ``p`` the linear velocity refers to (default:
        the flange, frame 6).
    n_joints : int | None
        Use only the first ``n_joints`` joints (default: all joints up to ``frame``).

    Returns
    -------
    jacobian : ndarray, shape (6, n_joints)
    """
    frames = forward_kinematics(q, dh)
    frame = len(frames) - 1 if frame is None else frame
    n_joints = frame if n_joints is None else n_joints
    point = frames[frame][:3, 3]
    axes = frames[:n_joints, :3, 2]
    origins = frames[:n_joints, :3, 3]
    return np.vstack([np.cross(axes, point - origins).T, axes.T])


def arm_jacobian(q, dh: DHParameters = UR10) -> np.ndarray:
    """The arm's 3×3 Jacobian: positional Jacobian of joints 1–3 at the wrist centre."""
    return geometric_jacobian(q, dh, frame=WRIST_FRAME, n_joints=3)[:3]


def singular_values(jacobian: np.ndarray) -> np.ndarray:
    """Singular values of a Jacobian, largest first."""
    return np.linalg.svd(np.asarray(jacobian, dtype=float), compute_uv=False)


def singularity_measure(q, dh: DHParameters = UR10) -> float:
    """σ: the arm Jacobian's smallest singular value, 1 at :data:`REFERENCE_POSE`, 0 at the elbow singularity."""
    return float(singular_values(arm_jacobian(q, dh))[-1] / reference_sigma(dh))


def reference_sigma(dh: DHParameters) -> float:
    """σ_min of the arm Jacobian at :data:`REFERENCE_POSE`: the scale that makes σ 1 there."""
    return float(singular_values(arm_jacobian(REFERENCE_POSE, dh))[-1])


UR5E = DHParameters(
    d=(0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996),
    a=(0.0, -0.425, -0.3922, 0.0, 0.0, 0.0),
    alpha=(math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0),
)
"""The UR5e's standard DH parameters (Universal Robots)."""

UR10E = DHParameters(
    d=(0.1807, 0.0, 0.0, 0.17415, 0.11985, 0.11655),
    a=(0.0, -0.6127, -0.57155, 0.0, 0.0, 0.0),
    alpha=(math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0),
)
"""The UR10e's standard DH parameters (Universal Robots)."""

#: The arms a manifest's ``robot.arm`` names.
ARMS: dict[str, DHParameters] = {"ur10": UR10, "ur10e": UR10E, "ur5e": UR5E}


def _batched_frames(q: np.ndarray, dh: DHParameters, n_frames: int) -> np.ndarray:
    """Frames 0…``n_frames`` of the DH chain for every row of ``q``: shape (n, n_frames + 1, 4, 4)."""
    n = len(q)
    frames = np.empty((n, n_frames + 1, 4, 4))
    frames[:, 0] = np.eye(4)
    for i in range(n_frames):
        ct, st = np.cos(q[:, i]), np.sin(q[:, i])
        ca, sa = math.cos(dh.alpha[i]), math.sin(dh.alpha[i])
        link = np.zeros((n, 4, 4))
        link[:, 0, 0], link[:, 0, 1], link[:, 0, 2], link[:, 0, 3] = ct, -st * ca, st * sa, dh.a[i] * ct
        link[:, 1, 0], link[:, 1, 1], link[:, 1, 2], link[:, 1, 3] = st, ct * ca, -ct * sa, dh.a[i] * st
        link[:, 2, 1], link[:, 2, 2], link[:, 2, 3] = sa, ca, dh.d[i]
        link[:, 3, 3] = 1.0
        frames[:, i + 1] = frames[:, i] @ link
    return frames


def sigma_and_wrist(q: np.ndarray, dh: DHParameters = UR10) -> tuple[np.ndarray, np.ndarray]:
    """σ and the wrist-centre position of every row of joint angles (vectorised over the rows).

    The same chain as :func:`forward_kinematics` and :func:`arm_jacobian`, evaluated for all
    poses at once (a 30-minute log at 500 Hz is 900 000 poses).

    Parameters
    ----------
    q : ndarray, shape (n, 6)
        Joint angles in radians, one pose per row (a row with NaN gives NaN).
    dh : DHParameters
        The arm.

    Returns
    -------
    sigma : ndarray, shape (n,)
        :func:`singularity_measure` of each pose.
    wrist : ndarray, shape (n, 3)
        The origin of frame :data:`WRIST_FRAME` in the base frame (m).
    """
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != len(dh.d):
        raise ValueError(f"q must have shape (n, {len(dh.d)}), got {q.shape}")
    sigma = np.full(len(q), np.nan)
    wrist = np.full((len(q), 3), np.nan)
    finite = np.isfinite(q).all(axis=1)
    if finite.any():
        frames = _batched_frames(q[finite], dh, WRIST_FRAME)
        point = frames[:, WRIST_FRAME, :3, 3]
        axes, origins = frames[:, :3, :3, 2], frames[:, :3, :3, 3]
        jacobian = np.cross(axes, point[:, None, :] - origins).transpose(0, 2, 1)  # columns: joints 1-3
        sigma[finite] = np.linalg.svd(jacobian, compute_uv=False)[:, -1] / reference_sigma(dh)
        wrist[finite] = point
    return sigma, wrist
