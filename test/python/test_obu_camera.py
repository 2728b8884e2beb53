"""OBU camera section: image conversion, depth, pinhole model, detectors (pure, no ROS master)."""

import os
import types

import cv2
import numpy as np
import pytest

from v2x_perception.obu import camera_model as cm
from v2x_perception.obu.detectors import (COCO_NAMES, Detection, HogPeopleDetector, Letterbox,
                                          YoloV5OnnxDetector, decode_yolov5, letterbox,
                                          make_detector)
from v2x_perception.v2x.objects import ObjectClass

VTEST = "/usr/share/doc/opencv-doc/examples/data/vtest.avi"
needs_vtest = pytest.mark.skipif(
    not os.path.exists(VTEST),
    reason="%s absent: install Debian's opencv-doc for the real-footage tests" % VTEST)


def vtest_frame(index):
    cap = cv2.VideoCapture(VTEST)
    cap.set(cv2.CAP_PROP_POS_FRAMES, index)
    ok, frame = cap.read()
    cap.release()
    assert ok, "cannot read frame %d of %s" % (index, VTEST)
    return frame


def _msg(**fields):
    return types.SimpleNamespace(**fields)


# --- sensor_msgs/Image <-> numpy ---

@pytest.mark.parametrize("encoding, dtype, shape", [
    ("bgr8", np.uint8, (5, 7, 3)), ("rgb8", np.uint8, (5, 7, 3)), ("mono8", np.uint8, (5, 7)),
    ("16UC1", np.uint16, (5, 7)), ("32FC1", np.float32, (5, 7))])
def test_image_round_trip(encoding, dtype, shape):
    rng = np.random.default_rng(1)
    arr = (rng.uniform(0, 60000, shape)).astype(dtype)
    fields = cm.numpy_to_image_fields(arr, encoding)
    assert fields["step"] == shape[1] * (shape[2] if len(shape) == 3 else 1) * arr.itemsize
    back = cm.image_to_numpy(_msg(**fields))
    np.testing.assert_array_equal(back, arr)


def test_image_with_row_padding_and_big_endian():
    arr = np.arange(12, dtype=np.uint16).reshape(3, 4) * 1000
    rows = [r.astype(">u2").tobytes() + b"\xee\xee" for r in arr]      # 2 padding bytes per row
    msg = _msg(height=3, width=4, encoding="16UC1", is_bigendian=1, step=10, data=b"".join(rows))
    np.testing.assert_array_equal(cm.image_to_numpy(msg), arr)


def test_bad_images_raise_clear_errors():
    with pytest.raises(cm.ImageFormatError, match="unsupported"):
        cm.image_to_numpy(_msg(height=1, width=1, encoding="yuv422", is_bigendian=0, step=2,
                               data=b"\0\0"))
    with pytest.raises(cm.ImageFormatError, match="too small"):
        cm.image_to_numpy(_msg(height=2, width=2, encoding="mono8", is_bigendian=0, step=2,
                               data=b"\0\0\0"))


def test_rgb_to_bgr():
    rgb = np.zeros((1, 1, 3), np.uint8)
    rgb[0, 0] = (255, 0, 0)
    assert tuple(cm.to_bgr8(rgb, "rgb8")[0, 0]) == (0, 0, 255)
    assert cm.to_bgr8(np.zeros((2, 2), np.uint8), "mono8").shape == (2, 2, 3)


# --- depth ---

def test_depth_units_and_invalid():
    mm = np.array([[0, 1500], [65535, 2000]], np.uint16)
    np.testing.assert_allclose(cm.depth_to_meters(mm, "16UC1"), [[np.nan, 1.5], [65.535, 2.0]])
    m = np.array([[np.inf, -1.0], [3.0, np.nan]], np.float32)
    out = cm.depth_to_meters(m, "32FC1")
    assert np.isnan(out[0, 0]) and np.isnan(out[0, 1]) and out[1, 0] == 3.0
    with pytest.raises(cm.ImageFormatError):
        cm.depth_to_meters(mm, "bgr8")


def test_median_depth_ignores_background_and_holes():
    depth = np.full((100, 100), 20.0, np.float32)
    depth[30:90, 40:60] = 6.0        # the person
    depth[55:60, 45:55] = np.nan     # a hole
    # A box with a lot of background around the person: the central half sees only the person.
    assert cm.median_depth_in_box(depth, (30, 20, 40, 80)) == pytest.approx(6.0)
    assert np.isnan(cm.median_depth_in_box(np.full((10, 10), np.nan, np.float32), (0, 0, 10, 10)))
    assert np.isnan(cm.median_depth_in_box(depth, (200, 200, 10, 10)))   # outside the image


# --- pinhole ---

def test_back_projection_round_trip_and_camera_info():
    info = _msg(K=[600.0, 0, 320.0, 0, 610.0, 240.0, 0, 0, 1], D=[0.0] * 5, width=640, height=480)
    cam = cm.PinholeCamera.from_camera_info(info)
    assert cam.distortion is None
    p = cam.back_project(470.0, 118.0, 6.0)
    np.testing.assert_allclose(p, [150 * 6 / 600.0, -122 * 6 / 610.0, 6.0])
    assert cam.project(p) == pytest.approx((470.0, 118.0))
    np.testing.assert_allclose(cam.back_project(320, 240, 4.0), [0, 0, 4.0])
    half = cam.scaled(320, 240)
    assert (half.fx, half.cx) == (300.0, 160.0)
    with pytest.raises(ValueError):
        cm.PinholeCamera.from_camera_info(_msg(K=[0.0] * 9, D=[], width=1, height=1))


def test_back_projection_with_distortion_inverts_opencv_projection():
    k = np.array([[600.0, 0, 320.0], [0, 600.0, 240.0], [0, 0, 1]])
    d = np.array([-0.2, 0.05, 0.001, -0.001, 0.0])
    cam = cm.PinholeCamera(600.0, 600.0, 320.0, 240.0, 640, 480, d)
    point = np.array([1.2, -0.4, 5.0])
    uv, _ = cv2.projectPoints(point.reshape(1, 1, 3), np.zeros(3), np.zeros(3), k, d)
    np.testing.assert_allclose(cam.back_project(*uv.ravel(), 5.0), point, atol=1e-4)


# --- detectors ---

def test_missing_onnx_model_raises_clear_error():
    with pytest.raises(FileNotFoundError, match="YOLOv5 ONNX model not found.*HOG"):
        YoloV5OnnxDetector("/nonexistent/yolov5s.onnx")
    with pytest.raises(FileNotFoundError):
        make_detector("/nonexistent/yolov5s.onnx")


def test_broken_onnx_model_raises_runtime_error(tmp_path):
    path = tmp_path / "broken.onnx"
    path.write_bytes(b"not a model")
    with pytest.raises(RuntimeError, match="could not load"):
        YoloV5OnnxDetector(str(path))


def test_default_detector_is_hog():
    assert isinstance(make_detector(""), HogPeopleDetector)
    assert Detection(0, 0, 1, 1, 1.0, "person").object_class is ObjectClass.PEDESTRIAN
    assert Detection(0, 0, 1, 1, 1.0, "truck").object_class is ObjectClass.VEHICLE
    assert Detection(0, 0, 1, 1, 1.0, "kite").object_class is ObjectClass.UNKNOWN


def test_letterbox_geometry():
    img, lb = letterbox(np.zeros((576, 768, 3), np.uint8), 640)
    assert img.shape == (640, 640, 3)
    assert lb.scale == pytest.approx(640 / 768) and lb.pad_x == 0 and lb.pad_y == 80
    assert img[0, 0, 0] == 114 and img[320, 320, 0] == 0


def test_decode_yolov5_maps_boxes_and_suppresses_duplicates():
    lb = Letterbox(scale=0.5, pad_x=0.0, pad_y=80.0)
    rows = np.zeros((4, 85), np.float32)

    def row(i, cx, cy, w, h, obj, cls, p):
        rows[i, :5] = (cx, cy, w, h, obj)
        rows[i, 5 + cls] = p

    row(0, 100, 200, 40, 100, 0.9, 0, 0.95)   # person
    row(1, 102, 201, 40, 100, 0.8, 0, 0.9)    # the same person again: suppressed
    row(2, 104, 200, 60, 40, 0.9, 2, 0.9)     # a car overlapping it: other class, kept
    row(3, 400, 300, 40, 40, 0.2, 0, 0.5)     # below the confidence threshold
    dets = decode_yolov5(rows[None], lb, (960, 1280))
    assert sorted(d.label for d in dets) == ["car", "person"]
    person = next(d for d in dets if d.label == "person")
    # (cx - w/2 - pad_x) / scale etc.
    assert (person.x, person.y, person.w, person.h) == pytest.approx((160, 140, 80, 200))
    assert person.score == pytest.approx(0.9 * 0.95)
    assert [d.label for d in decode_yolov5(rows, lb, (960, 1280), keep_labels=("car",))] == ["car"]
    with pytest.raises(ValueError, match="columns"):
        decode_yolov5(np.zeros((1, 10)), lb, (10, 10))
    assert len(COCO_NAMES) == 80


@needs_vtest
def test_hog_finds_people_in_vtest():
    frame = vtest_frame(100)
    dets = HogPeopleDetector().detect(frame)
    assert dets, "HOG found nobody in vtest.avi frame 100"
    # Hand-annotated centres of two walkers in frame 100 (x, y) [px].
    walkers = [(603, 192), (362, 238)]
    assert any(d.contains(u, v) for d in dets for u, v in walkers)
    assert all(d.label == "person" and 0.5 <= d.score <= 1.0 for d in dets)
    assert all(d.y + d.h < 420 for d in dets)     # nothing on the empty lawn below


@needs_vtest
def test_hog_finds_a_pasted_person_where_it_was_pasted():
    """The synthetic image the rostest uses: a walker from vtest pasted onto a grey canvas."""
    crop = vtest_frame(100)[95:270, 555:650]
    canvas = np.full((480, 640, 3), 128, np.uint8)
    canvas[150:150 + crop.shape[0], 300:300 + crop.shape[1]] = crop
    dets = HogPeopleDetector().detect(canvas)
    assert len(dets) == 1 and dets[0].contains(300 + 47, 150 + 87)
