"""Live use of closerange: a `Monitor` fed from message callbacks, as a ROS 2 node would.

In a ROS 2 node (rclpy) the three callbacks below are the subscriptions' callbacks and `on_timer`
a timer at the control rate:

    node.create_subscription(JointState, "/joint_states", lambda m: live.on_joint_state(
        stamp(m.header), list(m.name), np.asarray(m.position)), 10)
    node.create_subscription(Image, topic, lambda m: live.on_depth_image(name, stamp(m.header),
        DepthImage(m.width, m.height, m.encoding, bool(m.is_bigendian), m.step, bytes(m.data),
                   m.header.frame_id)), 10)
    node.create_subscription(LaserScan, topic, lambda m: live.on_scan(name, stamp(m.header),
        LaserScanMsg(m.angle_min, m.angle_max, m.angle_increment, m.range_min, m.range_max,
                     np.asarray(m.ranges, np.float32), m.header.frame_id)), 10)
    node.create_subscription(Odometry, "/odom", lambda m: live.on_odometry(stamp(m.header),
        OdometryMsg(pose_matrix(m.pose.pose), (p.x, p.y, p.z), (q.x, q.y, q.z, q.w),
                    m.header.frame_id, m.child_frame_id)), 10)   # p, q: m.pose.pose's position, orientation
    node.create_timer(0.05, lambda: publish(live.on_timer(node_clock_now())))

with `stamp(h) = h.stamp.sec + 1e-9 * h.stamp.nanosec`. One Monitor is used from one thread
(rclpy's default single-threaded executor does that); `threads=` parallelises the sensors of one
update inside the C++ pipeline.

Run without ROS, this script plays synthetic data through the same callbacks: the built-in robot
standing still, its two depth cameras and two laser scanners seeing a wall that walks towards the
robot at 1 m/s, the platform's odometry saying it stands still; every timer tick prints the
distance and the speed factor:

    python examples/python/live_monitor.py [--duration S]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import closerange
from closerange.bags import DepthImage, LaserScanMsg, OdometryMsg
from closerange.monitor import sensor_model
from closerange.setup import DepthCameraSetup, LaserScannerSetup, Setup


class LiveMonitor:
    """The callbacks of a node around one `closerange.Monitor`."""

    def __init__(self, setup: Setup, *, threads: int = 1) -> None:
        self.monitor = closerange.Monitor(setup, threads=threads)
        self.warnings: list[str] = []

    def on_joint_state(self, stamp: float, names: list[str], positions: np.ndarray) -> None:
        self._take(lambda: self.monitor.add_joint_state(stamp, names, positions))

    def on_depth_image(self, sensor: str, stamp: float, image: DepthImage) -> None:
        self._take(lambda: self.monitor.add_sensor_data(sensor, stamp, image))

    def on_scan(self, sensor: str, stamp: float, scan: LaserScanMsg) -> None:
        self._take(lambda: self.monitor.add_sensor_data(sensor, stamp, scan))

    def on_odometry(self, stamp: float, odometry: OdometryMsg) -> None:
        """The platform's pose in the odometry frame (setup `topics.odometry`): older sensor frames
        are placed where the platform is now (SPEC §1.10)."""
        self._take(lambda: self.monitor.add_odometry(stamp, odometry))

    def on_timer(self, now: float) -> dict[str, object] | None:
        """One fused frame at `now`: the results.jsonl record (distance, speed factor, ...), or
        None before the first joint state."""
        try:
            frame = self.monitor.update(now)
        except closerange.CloserangeError as err:
            self.warnings.append(str(err))
            return None
        self.warnings.extend(self.monitor.take_warnings())
        return frame.record()

    def _take(self, add: object) -> None:
        # A bad message (wrong size, unknown encoding) is skipped with a warning, never raised
        # into the executor: the node keeps running on the other sensors.
        try:
            add()  # type: ignore[operator]
        except closerange.MessageRejected as err:
            self.warnings.append(str(err))


# ---------------------------------------------------------------------------------------
# Synthetic data, in place of the sensor drivers
# ---------------------------------------------------------------------------------------


def wall_ranges(sensor: DepthCameraSetup | LaserScannerSetup, wall_x: float) -> np.ndarray:
    """What `sensor` measures of the plane x = wall_x in B (z-depth for cameras, distance along
    the beam for scanners), NaN where a ray misses it. The sensors of the built-in setup are
    mounted on base_link, so T_frame_sensor is their pose in B."""
    T = np.asarray(sensor.T_frame_sensor, float)
    rays = sensor_model(sensor).rays()  # (H, W, 3) in the sensor frame
    along_x = rays @ T[:3, :3].T[:, 0]  # x component in B of each ray
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (wall_x - T[0, 3]) / along_x
    return np.where(t > 0, t, np.nan).astype(np.float32)


def play(setup: Setup, duration: float, rate: float = 20.0) -> list[dict[str, object]]:
    """Plays `duration` s of synthetic messages through the callbacks; returns the records."""
    live = LiveMonitor(setup)
    joints = live.monitor.joint_names
    records = []
    for k in range(round(duration * rate) + 1):
        t = k / rate
        wall_x = 3.0 - 1.0 * t  # the wall walks towards the robot at 1 m/s
        live.on_joint_state(t, joints, np.zeros(len(joints)))
        if setup.topics.odometry is not None:  # standing still at the odometry frame's origin
            live.on_odometry(
                t, OdometryMsg(np.eye(4), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), "odom", setup.robot.base_frame)
            )
        for sensor in setup.sensors:
            ranges = wall_ranges(sensor, wall_x)
            if isinstance(sensor, DepthCameraSetup):
                data = np.nan_to_num(ranges, nan=0.0).astype("<f4")  # 0 = no return (REP 118)
                image = DepthImage(
                    sensor.width, sensor.height, "32FC1", False, 4 * sensor.width, data.tobytes(), sensor.name
                )
                live.on_depth_image(sensor.name, t, image)
            elif isinstance(sensor, LaserScannerSetup):
                scan = LaserScanMsg(
                    sensor.angle_min_rad,
                    sensor.angle_min_rad + (sensor.count - 1) * sensor.angle_increment_rad,
                    sensor.angle_increment_rad,
                    sensor.range_min,
                    sensor.range_max,
                    np.where(np.isnan(ranges[0]), np.inf, ranges[0]),
                    sensor.name,
                )
                live.on_scan(sensor.name, t, scan)
        record = live.on_timer(t)
        if record is not None:
            records.append(record)
            distance = record["min_distance_bound"]
            shown = "none" if distance is None else f"{distance:.3f} m"
            print(
                f"t = {t:5.2f} s  wall at x = {wall_x:4.2f} m  min_distance_bound {shown:>8}  "
                f"speed factor {record['speed_factor']:.2f}"
            )
    for warning in live.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    return records


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=2.0, metavar="S", help="seconds to play (default 2)")
    args = parser.parse_args(argv)
    play(closerange.load_default_setup(), args.duration)
    return 0


if __name__ == "__main__":
    sys.exit(main())
