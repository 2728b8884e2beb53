"""Camera section node: image + aligned depth + CameraInfo -> detections -> 3D -> global frame."""

import collections
import dataclasses
import math
import threading

import numpy as np
import rospy
import tf2_ros
from sensor_msgs.msg import CameraInfo, Image

from v2x_perception.msg import V2XObjectList
from v2x_perception.obu import camera_model as cm
from v2x_perception.obu.detectors import make_detector
from v2x_perception.obu.geodesy import rotate_covariance
from v2x_perception.obu.ros_conversions import MountParams, lookup_rigid, transform_stamped
from v2x_perception.v2x.conversions import object_list_to_msg
from v2x_perception.v2x.objects import ObjectList, Sensor, StationType, V2XObject
from v2x_perception.node_runner import config_from_params, run_node


@dataclasses.dataclass
class CameraNodeConfig(MountParams):
    """The camera_detector_node's private parameters (field = parameter name), checked at
    start."""

    target_frame: str = "map"
    optical_frame: str = "camera_color_optical_frame"
    depth_scale_m: float = 0.001
    box_shrink: float = 0.5
    max_depth_m: float = 40.0
    sync_tolerance_s: float = 0.05
    sync_wait_s: float = 0.2
    tf_timeout_s: float = 0.3
    depth_std_coeff_per_m: float = 0.01
    pixel_std_px: float = 5.0
    model_path: str = ""
    input_size: int = 640
    conf_threshold: float = 0.25
    iou_threshold: float = 0.45
    score_threshold: float = 0.5
    hog_upscale: float = 1.0

    def __post_init__(self):
        super().__post_init__()
        if not self.target_frame or not self.optical_frame:
            raise ValueError("~target_frame and ~optical_frame must not be empty")
        if not 0.0 < self.box_shrink <= 1.0:
            raise ValueError("~box_shrink must be in (0, 1], got %r" % self.box_shrink)
        for name in ("depth_scale_m", "max_depth_m", "input_size", "hog_upscale"):
            if not getattr(self, name) > 0:
                raise ValueError("~%s must be > 0, got %r" % (name, getattr(self, name)))
        for name in ("sync_tolerance_s", "sync_wait_s", "tf_timeout_s", "depth_std_coeff_per_m",
                     "pixel_std_px"):
            if not getattr(self, name) >= 0.0:
                raise ValueError("~%s must be >= 0, got %r" % (name, getattr(self, name)))


class CameraDetectorNode:
    """Subscribes ``image_raw``, ``depth`` (aligned to the colour image, e.g. RealSense
    ``aligned_depth_to_color/image_raw``) and ``camera_info``; publishes ``camera/objects``
    (V2XObjectList in ``~target_frame``). The latest image is processed by a worker thread; older
    ones are dropped, so a slow detector adds latency, not a queue."""

    def __init__(self):
        cfg = config_from_params(CameraNodeConfig)
        self.target_frame = cfg.target_frame
        self.depth_scale = cfg.depth_scale_m
        self.box_shrink = cfg.box_shrink
        self.max_depth = cfg.max_depth_m
        self.sync_tol = cfg.sync_tolerance_s
        self.sync_wait = cfg.sync_wait_s
        self.tf_timeout = cfg.tf_timeout_s
        self.depth_std_coeff = cfg.depth_std_coeff_per_m
        self.pixel_std = cfg.pixel_std_px
        try:
            self.detector = make_detector(
                cfg.model_path, input_size=cfg.input_size, conf_threshold=cfg.conf_threshold,
                iou_threshold=cfg.iou_threshold, score_threshold=cfg.score_threshold,
                upscale=cfg.hog_upscale)
        except (FileNotFoundError, RuntimeError) as exc:
            rospy.logfatal("camera_detector: %s", exc)
            raise SystemExit(1)
        rospy.loginfo("camera_detector: detector %s", self.detector.name)
        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        if cfg.publish_mount_tf:
            # base_frame -> optical frame of the images (a RealSense driver publishes its own
            # camera_link -> *_optical_frame chain: leave this off then).
            self._static_tf = tf2_ros.StaticTransformBroadcaster()
            self._static_tf.sendTransform(transform_stamped(
                cfg.mount(optical=True), cfg.base_frame, cfg.optical_frame, rospy.Time(0)))
        self.pub = rospy.Publisher("camera/objects", V2XObjectList, queue_size=5)
        self._info = None
        self._depths = collections.deque(maxlen=10)
        self._latest = None
        self._cond = threading.Condition()
        rospy.Subscriber("camera_info", CameraInfo, self._on_info, queue_size=1)
        rospy.Subscriber("depth", Image, self._on_depth, queue_size=5, buff_size=1 << 24)
        rospy.Subscriber("image_raw", Image, self._on_image, queue_size=1, buff_size=1 << 24)
        threading.Thread(target=self._worker, name="camera_detector", daemon=True).start()

    def _on_info(self, msg):
        try:
            self._info = cm.PinholeCamera.from_camera_info(msg)
        except ValueError as exc:
            rospy.logwarn_throttle(10.0, "camera_detector: bad camera_info: %s" % exc)

    def _on_depth(self, msg):
        with self._cond:
            self._depths.append(msg)
            self._cond.notify()

    def _on_image(self, msg):
        with self._cond:
            self._latest = msg
            self._cond.notify()

    def _worker(self):
        while not rospy.is_shutdown():
            with self._cond:
                self._cond.wait_for(lambda: self._latest is not None or rospy.is_shutdown(), 0.5)
                msg, self._latest = self._latest, None
                depths = list(self._depths)
            if msg is None:
                continue
            # The depth image of this frame may still be on its way (another topic, another
            # thread): wait a little for it rather than dropping the frame.
            stamp = msg.header.stamp.to_sec()
            with self._cond:
                self._cond.wait_for(
                    lambda: self._matching_depth(stamp, self._depths) is not None
                    or self._latest is not None or rospy.is_shutdown(), self.sync_wait)
                depths = list(self._depths)
            try:
                self._process(msg, depths)
            except (cm.ImageFormatError, ValueError) as exc:
                rospy.logwarn_throttle(5.0, "camera_detector: image dropped: %s" % exc)

    def _matching_depth(self, stamp_s, depths):
        best = min(depths, key=lambda d: abs(d.header.stamp.to_sec() - stamp_s), default=None)
        if best is None or abs(best.header.stamp.to_sec() - stamp_s) > self.sync_tol:
            return None
        return best

    def _process(self, msg, depths):
        cam = self._info
        if cam is None:
            rospy.logwarn_throttle(5.0, "camera_detector: no camera_info yet")
            return
        stamp = msg.header.stamp.to_sec()
        depth_msg = self._matching_depth(stamp, depths)
        if depth_msg is None:
            rospy.logwarn_throttle(5.0, "camera_detector: no depth image within %.3f s of the "
                                   "colour image" % self.sync_tol)
            return
        bgr = cm.to_bgr8(cm.image_to_numpy(msg), msg.encoding)
        depth = cm.depth_to_meters(cm.image_to_numpy(depth_msg), depth_msg.encoding,
                                   self.depth_scale)
        if cam.width and (cam.width, cam.height) != (msg.width, msg.height):
            cam = cam.scaled(msg.width, msg.height)
        sx, sy = depth.shape[1] / float(msg.width), depth.shape[0] / float(msg.height)
        t_target_cam = lookup_rigid(self.tf_buffer, self.target_frame, msg.header.frame_id,
                                    msg.header.stamp, self.tf_timeout, "camera_detector", "frame")
        if t_target_cam is None:
            return
        objects = []
        for det in self.detector.detect(bgr):
            z = cm.median_depth_in_box(depth, (det.x * sx, det.y * sy, det.w * sx, det.h * sy),
                                       self.box_shrink, max_depth_m=self.max_depth)
            if not math.isfinite(z):
                continue
            u, v = det.center
            p_cam = cam.back_project(u, v, z)
            p = t_target_cam.apply(p_cam)
            # Optical axes: x lateral (pixel noise), z depth (stereo error ~ c * Z^2).
            sl, sd = z * self.pixel_std / cam.fx, max(self.depth_std_coeff * z * z, 0.05)
            cov3 = rotate_covariance(t_target_cam.rotation, np.diag([sl * sl, sl * sl, sd * sd]))
            objects.append(V2XObject(
                object_id=len(objects), stamp_s=stamp, classification=det.object_class,
                classification_confidence=det.score, position=p[:2], position_cov=cov3[:2, :2],
                z=float(p[2]), velocity_cov=np.eye(2) * 100.0,   # no tracking: unknown velocity
                dimensions=(det.w * z / cam.fx, det.w * z / cam.fx, det.h * z / cam.fy),
                source_sensors=Sensor.CAMERA, existence_confidence=det.score))
        out = ObjectList(station_id=0, stamp_s=stamp, frame_id=self.target_frame,
                         station_type=StationType.UNKNOWN, objects=objects)
        self.pub.publish(object_list_to_msg(out))


def main():
    run_node("camera_detector", CameraDetectorNode)
