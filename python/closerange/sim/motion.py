"""Motions of a scene: smooth keyframe and sinusoid trajectories (robot joints, platform) and
walking, reaching people made of boxes, spheres and capsules.

Keyframe interpolation is a cosine blend: between keyframes (t_i, v_i) and (t_{i+1}, v_{i+1})
v(t) = v_i + (v_{i+1} − v_i)·(1 − cos(π·τ))/2, τ = (t − t_i)/(t_{i+1} − t_i): velocity zero
at every keyframe, continuous, and at most (π/2)·|Δv|/Δt. Before the first keyframe and after
the last the value is held.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from typing import Protocol, TypeAlias

import numpy as np
import numpy.typing as npt

from closerange.sim import geometry as geo
from closerange.sim.geometry import F64

#: Meshes of body parts by shape and size, built once per person: ("box", size), ("sphere", radius),
#: ("capsule", radius, length).
MeshTemplates: TypeAlias = dict[tuple[Hashable, ...], geo.Mesh]


class Keyframes:
    """Cosine-blended keyframes of a vector value: times (K,) strictly increasing, values (K, D)."""

    def __init__(self, times: npt.ArrayLike, values: npt.ArrayLike) -> None:
        self.times = np.asarray(times, float)
        self.values = np.asarray(values, float).reshape(len(self.times), -1)

    def _segment(self, t: float) -> tuple[int | None, float]:
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        if k < 0 or k >= len(self.times) - 1:
            return None, 0.0
        dt = self.times[k + 1] - self.times[k]
        return k, (t - self.times[k]) / dt

    def value(self, t: float) -> F64:
        k, tau = self._segment(t)
        if k is None:
            held: F64 = self.values[0 if t < self.times[0] else -1].copy()
            return held
        s = 0.5 * (1.0 - math.cos(math.pi * tau))
        blend: F64 = self.values[k] + (self.values[k + 1] - self.values[k]) * s
        return blend

    def velocity(self, t: float) -> F64:
        k, tau = self._segment(t)
        if k is None:
            return np.zeros(self.values.shape[1])
        dt = self.times[k + 1] - self.times[k]
        rate: F64 = (self.values[k + 1] - self.values[k]) * (0.5 * math.pi * math.sin(math.pi * tau) / dt)
        return rate

    def peak_speeds(self) -> F64:
        """Per segment and component: the largest |velocity|, (K − 1, D)."""
        peaks: F64 = 0.5 * math.pi * np.abs(np.diff(self.values, axis=0)) / np.diff(self.times)[:, None]
        return peaks


@dataclass
class Sinusoid:
    """q(t) = offset + amplitude·sin(2π·t/period + phase)."""

    amplitude: float
    period: float
    phase: float = 0.0
    offset: float = 0.0

    def value(self, t: float) -> float:
        return self.offset + self.amplitude * math.sin(2 * math.pi * t / self.period + self.phase)

    def velocity(self, t: float) -> float:
        w = 2 * math.pi / self.period
        return self.amplitude * w * math.cos(w * t + self.phase)

    @property
    def peak_speed(self) -> float:
        return abs(self.amplitude) * 2 * math.pi / self.period


class PeriodicMotion(Protocol):
    """A joint motion the simulator checks as it checks a Sinusoid: its peak speed and the range
    offset ± amplitude it covers (Sinusoid, bench's LimitSweep)."""

    def value(self, t: float) -> float: ...

    def velocity(self, t: float) -> float: ...

    @property
    def peak_speed(self) -> float: ...

    @property
    def offset(self) -> float: ...

    @property
    def amplitude(self) -> float: ...


@dataclass
class JointTrajectory:
    """Per joint a Keyframes (1-D) or a Sinusoid (or another PeriodicMotion); joints not listed stay at 0."""

    motions: dict[str, Keyframes | PeriodicMotion] = field(default_factory=dict)

    def positions(self, names: Sequence[str], t: float) -> F64:
        q = np.zeros(len(names))
        for i, name in enumerate(names):
            m = self.motions.get(name)
            if m is not None:
                q[i] = float(np.ravel(m.value(t))[0])
        return q

    def velocities(self, names: Sequence[str], t: float) -> F64:
        v = np.zeros(len(names))
        for i, name in enumerate(names):
            m = self.motions.get(name)
            if m is not None:
                v[i] = float(np.ravel(m.velocity(t))[0])
        return v


class PlatformMotion(Protocol):
    """What the simulator reads of the platform's motion (PlatformTrajectory, bench's
    MaxVelocityPlatform); `keyframes` bound its extent, None when it stays at the origin."""

    @property
    def keyframes(self) -> Keyframes | None: ...

    def pose(self, t: float) -> tuple[float, float, float]: ...

    def T_world_base(self, t: float) -> F64: ...

    def velocity_base(self, t: float) -> F64: ...


class PlatformTrajectory:
    """The platform's pose in the world, keyframes [t, x, y, yaw] (cosine blend); the world
    frame is the platform (frame B) at t = 0, so a missing trajectory is the identity."""

    def __init__(self, keyframes: Keyframes | None = None) -> None:
        self.keyframes = keyframes

    def pose(self, t: float) -> tuple[float, float, float]:
        if self.keyframes is None:
            return 0.0, 0.0, 0.0
        x, y, yaw = self.keyframes.value(t)
        return float(x), float(y), float(yaw)

    def T_world_base(self, t: float) -> F64:
        return geo.planar_pose(*self.pose(t))

    def velocity_base(self, t: float) -> F64:
        """(vx, vy, ω) in frame B at time t [m/s, m/s, rad/s]."""
        if self.keyframes is None:
            return np.zeros(3)
        vx, vy, w = self.keyframes.velocity(t)
        yaw = self.pose(t)[2]
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array([c * vx + s * vy, -s * vx + c * vy, w])


# ---------------------------------------------------------------------------------------------
# People


@dataclass
class Reach:
    t_start: float
    t_end: float
    target_world: F64  # (3,) [m]
    arm: str | None = None  # "left" | "right" | None = the side of the target


@dataclass
class BodyPart:
    """One rigid part of a person at one time, in the world frame."""

    name: str
    shape: str  # "box" | "capsule" | "sphere"
    dark: bool
    size: tuple[float, ...] | None = None  # box
    T_world_part: F64 | None = None  # box: centre pose
    a: F64 | None = None  # capsule: segment end points
    b: F64 | None = None
    radius: float = 0.0  # capsule, sphere
    center: F64 | None = None  # sphere

    def mesh(self, templates: MeshTemplates) -> geo.Mesh:
        if self.shape == "box":
            assert self.T_world_part is not None
            return geo.transform_mesh(self.T_world_part, templates[("box", self.size)])
        if self.shape == "sphere":
            assert self.center is not None
            v, f = templates[("sphere", self.radius)]
            return v + self.center, f
        assert self.a is not None and self.b is not None
        length = float(np.linalg.norm(self.b - self.a))
        key = ("capsule", self.radius, round(length, 4))
        if key not in templates:
            templates[key] = geo.capsule_mesh(self.radius, length)
        return geo.transform_mesh(geo.frame_from_z(self.a, self.b), templates[key])

    def ground_truth(self, T_base_world: F64) -> dict[str, object]:
        """JSON-ready description in frame B."""
        out: dict[str, object] = {"name": self.name, "shape": self.shape}
        if self.shape == "box":
            assert self.size is not None and self.T_world_part is not None
            out["size"] = list(self.size)
            out["pose"] = (T_base_world @ self.T_world_part).tolist()
        elif self.shape == "sphere":
            assert self.center is not None
            out["center"] = geo.transform_points(T_base_world, self.center[None])[0].tolist()
            out["radius"] = self.radius
        else:
            assert self.a is not None and self.b is not None
            ab = geo.transform_points(T_base_world, np.stack([self.a, self.b]))
            out["a"], out["b"], out["radius"] = ab[0].tolist(), ab[1].tolist(), self.radius
        return out


class Person:
    """An articulated person (x forward, y left, z up; origin on the floor between the feet):
    a box torso, a sphere head, capsule legs and upper and lower arms, scaled to `height`.
    Walks between waypoints (piecewise linear in x, y and yaw; legs and arms swing with the
    distance walked, stride 1.4 m, swing growing with speed up to 1.2 m/s) and reaches with
    one arm (two-link inverse kinematics, the hand on the target when it is within reach)."""

    STRIDE = 1.4  # m per gait cycle
    MAX_SWING = 0.45  # rad, leg swing amplitude at full walking speed
    FULL_SPEED = 1.2  # m/s

    def __init__(
        self, name: str, waypoints: npt.ArrayLike, reaches: list[Reach], dark_clothing: bool, height: float = 1.75
    ) -> None:
        self.name = name
        self.waypoints = np.asarray(waypoints, float).reshape(-1, 4)
        self.reaches = reaches
        self.dark_clothing = dark_clothing
        k = height / 1.75
        self.hip_z = 0.92 * k
        self.hip_y = 0.10 * k
        self.leg_radius = 0.075 * k
        self.torso_size = (0.24 * k, 0.40 * k, 0.56 * k)
        self.torso_z = (0.92 + 0.28) * k
        self.shoulder = (0.0, 0.255 * k, 1.42 * k)
        self.upper_arm = (0.05 * k, 0.28 * k)  # radius, length
        self.lower_arm = (0.045 * k, 0.32 * k)
        self.head_radius = 0.11 * k
        self.head_z = 1.64 * k
        # cumulative distance at each waypoint, for the gait phase
        steps = np.linalg.norm(np.diff(self.waypoints[:, 1:3], axis=0), axis=1)
        self._distance = np.concatenate([[0.0], np.cumsum(steps)])
        self.templates: MeshTemplates = {
            ("box", self.torso_size): geo.box_mesh(self.torso_size),
            ("sphere", self.head_radius): geo.sphere_mesh(self.head_radius),
        }

    # ---- motion ----
    def planar(self, t: float) -> tuple[float, float, float, float, float]:
        """x, y, yaw, walked distance, speed at t."""
        w = self.waypoints
        if len(w) == 1 or t <= w[0, 0]:
            return w[0, 1], w[0, 2], w[0, 3], 0.0, 0.0
        if t >= w[-1, 0]:
            return w[-1, 1], w[-1, 2], w[-1, 3], self._distance[-1], 0.0
        k = int(np.searchsorted(w[:, 0], t, side="right")) - 1
        dt = w[k + 1, 0] - w[k, 0]
        tau = (t - w[k, 0]) / dt
        x, y = w[k, 1:3] + (w[k + 1, 1:3] - w[k, 1:3]) * tau
        dyaw = math.remainder(w[k + 1, 3] - w[k, 3], 2 * math.pi)
        step = self._distance[k + 1] - self._distance[k]
        return x, y, w[k, 3] + dyaw * tau, self._distance[k] + step * tau, step / dt

    def T_world_person(self, t: float) -> F64:
        x, y, yaw, _, _ = self.planar(t)
        return geo.planar_pose(x, y, yaw)

    def _reach_weight(self, reach: Reach, t: float) -> float:
        if t <= reach.t_start or t >= reach.t_end:
            return 0.0
        ramp = min(0.6, 0.5 * (reach.t_end - reach.t_start))
        a = min(1.0, (t - reach.t_start) / ramp, (reach.t_end - t) / ramp)
        return 0.5 * (1.0 - math.cos(math.pi * a))

    def parts(self, t: float) -> list[BodyPart]:
        """The body at time t, in the world frame."""
        T = self.T_world_person(t)
        _, _, _, walked, speed = self.planar(t)
        swing = self.MAX_SWING * min(1.0, speed / self.FULL_SPEED) * math.sin(2 * math.pi * walked / self.STRIDE)
        dark = self.dark_clothing

        def world(p: npt.ArrayLike) -> F64:
            point: F64 = geo.transform_points(T, np.asarray(p, float)[None])[0]
            return point

        parts = [
            BodyPart(
                "torso", "box", dark, size=self.torso_size, T_world_part=T @ geo.pose_matrix((0, 0, self.torso_z))
            ),
            BodyPart("head", "sphere", False, radius=self.head_radius, center=world((0, 0, self.head_z))),
        ]
        leg_length = self.hip_z - self.leg_radius
        for side, sign in (("left", 1.0), ("right", -1.0)):
            theta = sign * swing
            hip = np.array([0.0, sign * self.hip_y, self.hip_z])
            foot = hip + leg_length * np.array([math.sin(theta), 0.0, -math.cos(theta)])
            parts.append(BodyPart(f"{side}_leg", "capsule", dark, a=world(hip), b=world(foot), radius=self.leg_radius))

        T_person_world = geo.invert(T)
        for side, sign in (("left", 1.0), ("right", -1.0)):
            shoulder = np.array([self.shoulder[0], sign * self.shoulder[1], self.shoulder[2]])
            arm_length = self.upper_arm[1] + self.lower_arm[1]
            theta = -0.7 * sign * swing  # arms swing against the legs
            hand = shoulder + arm_length * np.array([math.sin(theta), 0.0, -math.cos(theta)])
            for reach in self.reaches:
                w = self._reach_weight(reach, t)
                if w <= 0.0:
                    continue
                target = geo.transform_points(T_person_world, reach.target_world[None])[0]
                arm = reach.arm or ("left" if self._target_side(reach) > 0 else "right")
                if arm == side:
                    hand = (1.0 - w) * hand + w * target
            elbow, hand = self._two_link(shoulder, hand)
            parts.append(
                BodyPart(
                    f"{side}_upper_arm", "capsule", dark, a=world(shoulder), b=world(elbow), radius=self.upper_arm[0]
                )
            )
            parts.append(
                BodyPart(f"{side}_lower_arm", "capsule", dark, a=world(elbow), b=world(hand), radius=self.lower_arm[0])
            )
        return parts

    def _target_side(self, reach: Reach) -> float:
        """y of the target in the person frame at the start of the reach (>0: left)."""
        T = geo.invert(self.T_world_person(reach.t_start))
        return float(geo.transform_points(T, reach.target_world[None])[0, 1])

    def _two_link(self, shoulder: F64, goal: F64) -> tuple[F64, F64]:
        """Elbow and hand for a hand goal (person frame); the elbow bends down and back."""
        l1, l2 = self.upper_arm[1], self.lower_arm[1]
        d_vec = goal - shoulder
        d = float(np.linalg.norm(d_vec))
        u = d_vec / d if d > 1e-9 else np.array([0.0, 0.0, -1.0])
        d = min(max(d, abs(l1 - l2) + 1e-6), l1 + l2)
        hand = shoulder + u * d
        a = (l1 * l1 - l2 * l2 + d * d) / (2 * d)
        h = math.sqrt(max(l1 * l1 - a * a, 0.0))
        bend = np.array([-0.3, 0.0, -1.0])
        w = bend - (bend @ u) * u
        n = np.linalg.norm(w)
        w = w / n if n > 1e-9 else np.array([-1.0, 0.0, 0.0])
        return shoulder + a * u + h * w, hand
