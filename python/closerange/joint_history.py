"""Joint states over time, so each sensor frame can use the joint state at its capture time
(SPEC §1.9)."""

from __future__ import annotations

import bisect
import math

import numpy as np


class JointHistory:
    """Time-ordered joint positions of the actuated joints `joint_names`.

    `at(stamp)` interpolates linearly between the two nearest samples and holds the first or
    last sample outside them. A joint missing from a message keeps its previous value; a joint
    never seen is NaN (the robot model then reports it by name). A message with a NaN or ±inf
    position of one of `joint_names` is refused whole (its other values may be as wrong). Only
    the last `keep` seconds are kept.
    """

    def __init__(self, joint_names: list[str], keep: float = 5.0):
        self.joint_names = list(joint_names)
        self._column = {name: i for i, name in enumerate(self.joint_names)}
        self._stamps: list[float] = []
        self._positions: list[np.ndarray] = []
        self._given = np.full(len(self.joint_names), -math.inf)  #: per joint, the stamp of its newest value
        self._keep = keep

    def __len__(self) -> int:
        return len(self._stamps)

    def add(self, stamp: float, names: list[str], positions: np.ndarray) -> None:
        """Adds a sample: positions (len(names),) float64 [rad or m]. Stamps must not go backwards."""
        if self._stamps and stamp < self._stamps[-1]:
            raise ValueError(f"joint state stamp {stamp:.9f} is earlier than {self._stamps[-1]:.9f}")
        row = self._positions[-1].copy() if self._positions else np.full(len(self.joint_names), np.nan)
        for name, value in zip(names, positions):
            column = self._column.get(name)
            if column is None:
                continue
            if not math.isfinite(float(value)):
                raise ValueError(f"joint {name} position {float(value)} is not finite")
            row[column] = float(value)
        for name in names:
            column = self._column.get(name)
            if column is not None:
                self._given[column] = stamp
        if self._stamps and stamp == self._stamps[-1]:
            self._positions[-1] = row
        else:
            self._stamps.append(stamp)
            self._positions.append(row)
        while len(self._stamps) > 2 and self._stamps[1] < stamp - self._keep:
            del self._stamps[0]
            del self._positions[0]

    def latest_stamp(self) -> float | None:
        return self._stamps[-1] if self._stamps else None

    def known_stamp(self) -> float | None:
        """The stamp up to which every joint is known: the oldest of the joints' newest values (a
        joint a message left out keeps its old value, and so its old stamp). A joint never given
        does not count (it is NaN in `at`, which the robot model reports by name). None when empty."""
        given = self._given[np.isfinite(self._given)]
        return float(given.min()) if len(given) else None

    def at(self, stamp: float) -> np.ndarray:
        """Joint positions (n,) float64 at `stamp`; raises LookupError when empty."""
        if not self._stamps:
            raise LookupError("no joint state received yet")
        i = bisect.bisect_right(self._stamps, stamp)
        if i == 0:
            return np.array(self._positions[0], dtype=float)
        if i == len(self._stamps):
            return np.array(self._positions[-1], dtype=float)
        t0, t1 = self._stamps[i - 1], self._stamps[i]
        w = (stamp - t0) / (t1 - t0)
        return (1.0 - w) * self._positions[i - 1] + w * self._positions[i]
