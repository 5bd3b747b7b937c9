"""Conversions between ROS messages and numpy/sim types (cv_bridge is not on PyPI; this is all we need)."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from geometry_msgs.msg import Pose as PoseMsg
from sensor_msgs.msg import CameraInfo, Image

from snare_ros.sim.camera import CameraSpec
from snare_ros.sim.geometry import Pose
from snare_ros.timing import Timings

ENCODINGS = {"rgb8": (np.uint8, 3), "mono8": (np.uint8, 1), "32FC1": (np.float32, 1), "32SC1": (np.int32, 1)}


def image_problem(msg: Image) -> str | None:
    """Why an image message cannot be read (an unknown encoding, a step or size that disagree); None if it can."""
    if msg.encoding not in ENCODINGS:
        return f"unsupported image encoding {msg.encoding!r} (supported: {', '.join(ENCODINGS)})"
    dtype, channels = ENCODINGS[msg.encoding]
    step = msg.width * channels * np.dtype(dtype).itemsize
    if msg.step != step or len(msg.data) != msg.step * msg.height:
        return f"{msg.encoding} image {msg.width}x{msg.height} has step {msg.step} and {len(msg.data)} bytes; " \
               f"expected step {step}"
    return None


def image_to_numpy(msg: Image) -> np.ndarray:
    """HxW or HxWxC array of an image message; ValueError (image_problem's) when it cannot be read."""
    problem = image_problem(msg)
    if problem is not None:
        raise ValueError(problem)
    dtype, channels = ENCODINGS[msg.encoding]
    array = np.frombuffer(bytes(msg.data), dtype=dtype).reshape(msg.height, msg.width, channels)
    return array[..., 0] if channels == 1 else array


def crop_problem(msg: Image) -> str | None:
    """Why an object's crop cannot go to the model (it takes a non-empty, readable rgb8 image); None if it can.
    Checked without decoding: the grounder decodes the crop when it uses it."""
    if msg.encoding != "rgb8" or msg.width == 0 or msg.height == 0:
        return f"the crop is {msg.encoding or 'unencoded'} {msg.width}x{msg.height}; a non-empty rgb8 image is needed"
    return image_problem(msg)


def numpy_to_image(array: np.ndarray, encoding: str, header=None) -> Image:
    dtype, channels = ENCODINGS[encoding]
    array = np.ascontiguousarray(array, dtype=dtype)
    if (array.ndim == 2 and channels != 1) or (array.ndim == 3 and array.shape[2] != channels):
        raise ValueError(f"array of shape {array.shape} does not fit encoding {encoding}")
    msg = Image()
    if header is not None:
        msg.header = header
    msg.height, msg.width = array.shape[:2]
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = msg.width * channels * array.itemsize
    msg.data = array.tobytes()
    return msg


def box_mask(mask: np.ndarray, box: tuple[int, int, int, int], header=None) -> Image:
    """The part of a full-frame boolean mask inside box (x, y, width, height), as mono8."""
    x, y, width, height = box
    return numpy_to_image(mask[y:y + height, x:x + width].astype(np.uint8) * 255, "mono8", header)


def full_mask(obj, shape: tuple[int, int]) -> np.ndarray:
    """A SegmentedObject's box-sized mask pasted into a boolean frame of shape (height, width)."""
    mask = np.zeros(shape, bool)
    x, y = obj.box.x_offset, obj.box.y_offset
    mask[y:y + obj.box.height, x:x + obj.box.width] = image_to_numpy(obj.mask) == 255
    return mask


def camera_info(spec: CameraSpec, header=None) -> CameraInfo:
    info = CameraInfo()
    if header is not None:
        info.header = header
    info.width, info.height = spec.width, spec.height
    info.distortion_model = "plumb_bob"
    info.d = [0.0] * 5
    k = spec.matrix
    info.k = k.flatten().tolist()
    info.r = np.eye(3).flatten().tolist()
    info.p = np.hstack([k, np.zeros((3, 1))]).flatten().tolist()
    return info


def intrinsics_from_info(info: CameraInfo) -> np.ndarray:
    k = np.asarray(info.k, float).reshape(3, 3)
    if info.width == 0 or info.height == 0 or k[0, 0] <= 0 or k[1, 1] <= 0:
        raise ValueError(f"camera info has no usable intrinsics (size {info.width}x{info.height}, K={k.tolist()})")
    return k


def pose_to_msg(pose: Pose) -> PoseMsg:
    msg = PoseMsg()
    msg.position.x, msg.position.y, msg.position.z = (float(v) for v in pose.position)
    o = msg.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in pose.orientation)
    return msg


def msg_to_pose(msg: PoseMsg) -> Pose:
    o = msg.orientation
    q = np.array([o.x, o.y, o.z, o.w])
    if not np.isfinite(q).all() or np.linalg.norm(q) < 1e-9:
        raise ValueError(f"pose orientation {q.tolist()} is not a rotation")
    return Pose.of((msg.position.x, msg.position.y, msg.position.z), q)


def point(xyz) -> Point:
    x, y, z = (float(v) for v in xyz)
    return Point(x=x, y=y, z=z)


def stamp_seconds(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def to_stamp(t: float) -> Time:
    """A builtin_interfaces/Time of t seconds since the epoch."""
    ns = int(t * 1e9)
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


def timings_of(result) -> Timings:
    """A snare_msgs/GroundingResult's breakdown (its motion_time includes the waits for the arm)."""
    return Timings(arm_wait=result.arm_wait_time, motion=result.motion_time - result.arm_wait_time,
                   motion_sim_s=result.motion_sim_time, frame_wait=result.frame_wait_time,
                   rendering=result.render_time, transport=result.transport_time,
                   segmentation=result.segmentation_time, encoding=result.encoding_time, head=result.head_time,
                   publication=result.publication_time)
