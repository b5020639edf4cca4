"""The platform's odometry over time, so that each sensor frame can be placed in the current base
frame B(t) (SPEC §1.10): T_B(t)←B(t_i) = T_odom←B(t)⁻¹ · T_odom←B(t_i).

    history = OdometryHistory(platform, box_radius_xy=3.5)
    history.add(stamp, T_odom_base)                  # ValueError: the message is rejected
    T_now_capture, margin = history.motion(t, t_i)   # (4, 4), [m]

Poses are interpolated between messages (position linearly, rotation by slerp). A stamp that no
two close messages bracket — beyond the newest message, before the oldest, or inside a gap longer
than `max_gap` — takes the nearest message's pose, and the platform's possible motion in the time
g to it, v_xy·g + ψ̇·g·ρ, is added to the margin (for t and for t_i). Without any message the
transform is the identity and the margin the motion possible in |t − t_i|, as without odometry.

Bad input: a pose with NaN or inf, or a stamp earlier than the newest one, is rejected
(`ValueError`, the caller warns and skips it). A jump — a move faster than the platform's maximum
velocities allow (with `JUMP_FACTOR` and `JUMP_SLACK_*` of headroom for noise) — restarts the
history at the new message (`add` returns a warning): the odometry frame was reset, so poses
before and after it do not compose, and frames captured before it take the margin of the gap.
"""

from __future__ import annotations

import bisect
import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from closerange.setup import PlatformSetup

JUMP_FACTOR = 1.5  #: a step above this times the platform's maximum motion (plus the slack) is a jump
JUMP_SLACK_M = 0.05  #: [m] noise allowed on a step's translation
JUMP_SLACK_RAD = 0.05  #: [rad] noise allowed on a step's rotation


def _rotation_angle(R: np.ndarray) -> float:
    return math.acos(max(-1.0, min(1.0, (float(np.trace(R)) - 1.0) / 2.0)))


def _quaternion(R: np.ndarray) -> np.ndarray:
    from closerange.bags.messages import _matrix_to_quaternion

    return np.array(_matrix_to_quaternion(R))


def _slerp_matrix(R0: np.ndarray, R1: np.ndarray, w: float) -> np.ndarray:
    """The rotation a fraction w ∈ [0, 1] of the way from R0 to R1 (shortest arc)."""
    delta = R0.T @ R1
    angle = _rotation_angle(delta)
    if angle < 1e-12:
        return np.array(R0, dtype=np.float64)
    # axis from the skew part (angle < π; at π any axis of the symmetric part, via the quaternion)
    q = _quaternion(delta)
    axis = q[:3] / max(np.linalg.norm(q[:3]), 1e-300)
    theta = w * angle
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.asarray(R0 @ (np.eye(3) + math.sin(theta) * K + (1 - math.cos(theta)) * K @ K), dtype=np.float64)


class OdometryHistory:
    """Time-ordered poses T_odom←B of the platform (a `PlatformSetup` bounds its motion; None: a
    base whose motion nothing bounds)."""

    def __init__(
        self, platform: PlatformSetup | None, box_radius_xy: float, *, max_gap: float = 0.1, keep: float = 5.0
    ) -> None:
        # Without a platform (None) nothing bounds the base's motion: unbounded velocities, so a
        # stamp that no two messages bracket gets an infinite margin and no step is a jump.
        self.v_xy = math.inf  #: [m/s]
        self.yaw_rate = math.inf  #: [rad/s]
        if platform is not None:
            self.v_xy = math.hypot(platform.max_velocity_x, platform.max_velocity_y)
            self.yaw_rate = platform.max_velocity_yaw
        self.rho = box_radius_xy  #: [m] the box's farthest point from B's z axis
        self.max_gap = max_gap  #: [s] messages farther apart than this are not interpolated between
        self.keep = keep
        self._stamps: list[float] = []
        self._poses: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self._stamps)

    def latest_stamp(self) -> float | None:
        return self._stamps[-1] if self._stamps else None

    def possible_motion(self, duration: float) -> float:
        """[m] how far any point of the box can move with the platform in `duration` [s]."""
        duration = abs(duration)
        if duration == 0.0:
            return 0.0  # also with unbounded velocities (inf · 0 is NaN)
        return self.v_xy * duration + self.yaw_rate * duration * self.rho

    def add(self, stamp: float, T_odom_base: np.ndarray) -> str | None:
        """Adds a pose (4, 4); raises ValueError for a rejected message; returns a warning (the
        history restarted after a jump) or None."""
        T = np.asarray(T_odom_base, np.float64)
        if T.shape != (4, 4) or not np.isfinite(T).all():
            raise ValueError("odometry pose is not finite (NaN or inf in position or orientation)")
        if not math.isfinite(stamp):
            raise ValueError(f"odometry stamp {stamp} is not finite")
        if self._stamps and stamp < self._stamps[-1]:
            raise ValueError(f"odometry stamp {stamp:.9f} is earlier than {self._stamps[-1]:.9f}")
        warning = None
        if self._stamps:
            dt = stamp - self._stamps[-1]
            step = np.linalg.inv(self._poses[-1]) @ T
            moved, turned = float(np.linalg.norm(step[:3, 3])), _rotation_angle(step[:3, :3])
            if (
                moved > JUMP_FACTOR * self.v_xy * dt + JUMP_SLACK_M
                or turned > JUMP_FACTOR * self.yaw_rate * dt + JUMP_SLACK_RAD
            ):
                warning = (
                    f"odometry jumps {moved:.3f} m and {math.degrees(turned):.1f} deg in {dt:.3f} s at "
                    f"{stamp:.6f} (the platform moves at most {self.v_xy:.3g} m/s, {self.yaw_rate:.3g} rad/s): "
                    f"odometry history restarted"
                )
                self._stamps.clear()
                self._poses.clear()
        if self._stamps and stamp == self._stamps[-1]:
            self._poses[-1] = T
        else:
            self._stamps.append(float(stamp))
            self._poses.append(T)
        while len(self._stamps) > 2 and self._stamps[1] < stamp - self.keep:
            del self._stamps[0]
            del self._poses[0]
        return warning

    def pose(self, stamp: float) -> tuple[np.ndarray, float]:
        """(T_odom←B at `stamp` (4, 4), g [s]): interpolated (g = 0) between two messages at most
        `max_gap` apart, else the nearest message's pose and g the time to it. Raises LookupError
        when empty."""
        if not self._stamps:
            raise LookupError("no odometry message yet")
        i = bisect.bisect_right(self._stamps, stamp)
        if i == 0:
            return self._poses[0].copy(), self._stamps[0] - stamp
        if i == len(self._stamps):
            return self._poses[-1].copy(), stamp - self._stamps[-1]
        t0, t1 = self._stamps[i - 1], self._stamps[i]
        if stamp == t0:
            return self._poses[i - 1].copy(), 0.0
        if t1 - t0 > self.max_gap:
            if stamp - t0 <= t1 - stamp:
                return self._poses[i - 1].copy(), stamp - t0
            return self._poses[i].copy(), t1 - stamp
        w = (stamp - t0) / (t1 - t0)
        P0, P1 = self._poses[i - 1], self._poses[i]
        T = np.eye(4)
        T[:3, :3] = _slerp_matrix(P0[:3, :3], P1[:3, :3], w)
        T[:3, 3] = (1.0 - w) * P0[:3, 3] + w * P1[:3, 3]
        return T, 0.0

    def motion(self, t: float, t_i: float) -> tuple[np.ndarray, float]:
        """(T_B(t)←B(t_i) (4, 4), platform margin [m]) for a frame captured at t_i used at t."""
        if not self._stamps:
            return np.eye(4), self.possible_motion(t - t_i)
        T_now, g_now = self.pose(t)
        T_capture, g_capture = self.pose(t_i)
        return np.linalg.inv(T_now) @ T_capture, self.possible_motion(g_now) + self.possible_motion(g_capture)
