"""Core types -> messages for cleanbot_sim (the only module of the package that builds messages)."""
from __future__ import annotations

from geometry_msgs.msg import PoseStamped, Quaternion
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan

from cleanbot_models.planar import quaternion_of_yaw
from cleanbot_tools.stamps import s_to_stamp


def yaw_to_quaternion(yaw: float) -> Quaternion:
    x, y, z, w = quaternion_of_yaw(yaw)
    return Quaternion(x=x, y=y, z=z, w=w)


def pose_stamped(pose, stamp_s: float, frame_id: str) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp = s_to_stamp(stamp_s)
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y = float(pose[0]), float(pose[1])
    msg.pose.orientation = yaw_to_quaternion(pose[2])
    return msg


def odometry(pose, velocity, stamp_s: float, odom_frame: str, base_frame: str, pose_variance) -> Odometry:
    msg = Odometry()
    msg.header.stamp = s_to_stamp(stamp_s)
    msg.header.frame_id = odom_frame
    msg.child_frame_id = base_frame
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(pose[0]), float(pose[1])
    msg.pose.pose.orientation = yaw_to_quaternion(pose[2])
    var_xy, var_yaw = pose_variance
    covariance = [0.0] * 36
    covariance[0] = covariance[7] = float(var_xy)
    covariance[35] = float(var_yaw)
    covariance[14] = covariance[21] = covariance[28] = 1e6  # z, roll, pitch: not measured by a floor robot
    msg.pose.covariance = covariance
    msg.twist.twist.linear.x = float(velocity[0])
    msg.twist.twist.angular.z = float(velocity[1])
    return msg


def laser_scan(ranges, geometry, period_s: float, stamp, frame_id: str) -> LaserScan:
    msg = LaserScan(angle_min=float(geometry.angle_min), angle_increment=float(geometry.angle_increment),
                    range_min=float(geometry.min_range_m), range_max=float(geometry.max_range_m),
                    scan_time=float(period_s), ranges=[float(r) for r in ranges])
    msg.angle_max = float(geometry.angle_min + geometry.angle_increment * (geometry.beams - 1))
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    return msg
