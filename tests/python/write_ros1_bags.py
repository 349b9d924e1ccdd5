"""Writes ROS 1 bags of known frames with Debian's python3-rosbag (the ROS 1 reference implementation), for
discern's tests of its own bag reader.

  /usr/bin/python3 write_ros1_bags.py SPEC.json

SPEC.json is the one tests/node/write_recordings.js reads (written by tests/testing/node_recordings.h): frame
sizes, intrinsics, per frame its stamp and raw files (rgb: R G B bytes; depth_m: float32 little-endian metres),
and the outputs. Variants:
  ros1_bz2   bz2 chunks: rgb8 colour, 16UC1 depth in millimetres (registered: the colour frame), CameraInfo for
             both cameras on /camera/{color,aligned_depth_to_color}/camera_info
  ros1_lz4   lz4 chunks: bgr8 colour, 32FC1 depth in metres in its own frame, joined to colour by /tf_static
             (camera_link -> camera_depth_frame translation 0.015 0 0; camera_link -> camera_color_frame
             translation 0 0.025 0); the colour CameraInfo only
  ros1_cut   ros1_bz2's bag with its last 40% cut off (a recorder killed mid-write)
"""

import json
import os
import struct
import sys

import genpy
import rosbag
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import CameraInfo, Image
from tf2_msgs.msg import TFMessage


def stamp(ns):
    ns = int(ns)
    return genpy.Time(ns // 1000000000, ns % 1000000000)


def camera_info(spec, k, ns, frame_id):
    fx, fy, cx, cy = k
    m = CameraInfo()
    m.header.stamp = stamp(ns)
    m.header.frame_id = frame_id
    m.width, m.height = spec["width"], spec["height"]
    m.distortion_model = "plumb_bob"
    m.D = [0.0] * 5
    m.K = [fx, 0, cx, 0, fy, cy, 0, 0, 1]
    m.R = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    m.P = [fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0]
    return m


def image(spec, ns, frame_id, encoding, step, data):
    m = Image()
    m.header.stamp = stamp(ns)
    m.header.frame_id = frame_id
    m.height, m.width = spec["height"], spec["width"]
    m.encoding = encoding
    m.is_bigendian = 0
    m.step = step
    m.data = data
    return m


def read(spec_dir, name):
    with open(os.path.join(spec_dir, name), "rb") as f:
        return f.read()


def depth_mm(f32):
    n = len(f32) // 4
    return struct.pack("<%dH" % n, *(int(round(z * 1000)) for z in struct.unpack("<%df" % n, f32)))


def bgr(rgb):
    out = bytearray(rgb)
    out[0::3], out[2::3] = rgb[2::3], rgb[0::3]
    return bytes(out)


def write_bz2(spec, spec_dir, path):
    color = "camera_color_optical_frame"
    with rosbag.Bag(path, "w", compression="bz2") as bag:
        for i, f in enumerate(spec["frames"]):
            t = stamp(f["stamp_ns"])
            if i == 0:
                bag.write("/camera/color/camera_info", camera_info(spec, spec["color_k"], f["stamp_ns"], color), t)
                bag.write("/camera/aligned_depth_to_color/camera_info",
                          camera_info(spec, spec["depth_k"], f["stamp_ns"], color), t)
            bag.write("/camera/color/image_raw",
                      image(spec, f["stamp_ns"], color, "rgb8", spec["width"] * 3, read(spec_dir, f["rgb"])), t)
            depth_ns = int(f["stamp_ns"]) + 4000000  # 4 ms after colour
            bag.write("/camera/aligned_depth_to_color/image_raw",
                      image(spec, depth_ns, color, "16UC1", spec["width"] * 2,
                            depth_mm(read(spec_dir, f["depth_m"]))), stamp(depth_ns))


def transform(parent, child, ns, x, y, z):
    t = TransformStamped()
    t.header.stamp = stamp(ns)
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = x, y, z
    t.transform.rotation.w = 1.0
    return t


def write_lz4(spec, spec_dir, path):
    with rosbag.Bag(path, "w", compression="lz4") as bag:
        t0 = spec["frames"][0]["stamp_ns"]
        tf = TFMessage(transforms=[transform("camera_link", "camera_depth_frame", t0, 0.015, 0, 0),
                                   transform("camera_link", "camera_color_frame", t0, 0, 0.025, 0)])
        bag.write("/tf_static", tf, stamp(t0))
        bag.write("/camera/color/camera_info",
                  camera_info(spec, spec["color_k"], t0, "camera_color_frame"), stamp(t0))
        for f in spec["frames"]:
            t = stamp(f["stamp_ns"])
            bag.write("/camera/color/image_raw",
                      image(spec, f["stamp_ns"], "camera_color_frame", "bgr8", spec["width"] * 3,
                            bgr(read(spec_dir, f["rgb"]))), t)
            bag.write("/camera/depth/image_rect_raw",
                      image(spec, f["stamp_ns"], "camera_depth_frame", "32FC1", spec["width"] * 4,
                            read(spec_dir, f["depth_m"])), t)


def write_cut(spec, spec_dir, path):
    write_bz2(spec, spec_dir, path + ".full")
    with open(path + ".full", "rb") as f:
        data = f.read()
    os.unlink(path + ".full")
    with open(path, "wb") as f:
        f.write(data[: int(len(data) * 0.6)])


VARIANTS = {"ros1_bz2": write_bz2, "ros1_lz4": write_lz4, "ros1_cut": write_cut}


def main():
    spec_path = sys.argv[1]
    with open(spec_path) as f:
        spec = json.load(f)
    spec_dir = os.path.dirname(spec_path)
    for out in spec["outputs"]:
        VARIANTS[out["variant"]](spec, spec_dir, os.path.join(spec_dir, out["path"]))


if __name__ == "__main__":
    main()
