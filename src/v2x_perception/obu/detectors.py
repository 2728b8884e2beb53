"""Image object detectors for the OBU's camera section, behind one interface.

* :class:`HogPeopleDetector` -- OpenCV's built-in HOG + linear SVM people detector (Dalal and
  Triggs); needs no download, finds upright pedestrians only. The default.
* :class:`YoloV5OnnxDetector` -- a YOLOv5 model exported to ONNX (``export.py --include onnx``),
  run with OpenCV's dnn module: letterbox, output decoding, per-class NMS.

:func:`make_detector` picks one from a model path. No ROS in here.
"""

import abc
import dataclasses
import math
import os
from typing import List, Optional, Sequence, Tuple

import cv2
import numpy as np

from v2x_perception.v2x.objects import ObjectClass

#: The 80 COCO class names in YOLOv5's order.
COCO_NAMES = (
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat",
    "traffic light", "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat", "dog",
    "horse", "sheep", "cow", "elephant", "bear", "zebra", "giraffe", "backpack", "umbrella",
    "handbag", "tie", "suitcase", "frisbee", "skis", "snowboard", "sports ball", "kite",
    "baseball bat", "baseball glove", "skateboard", "surfboard", "tennis racket", "bottle",
    "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple", "sandwich",
    "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch",
    "potted plant", "bed", "dining table", "toilet", "tv", "laptop", "mouse", "remote",
    "keyboard", "cell phone", "microwave", "oven", "toaster", "sink", "refrigerator", "book",
    "clock", "vase", "scissors", "teddy bear", "hair drier", "toothbrush")

#: Detector label -> V2X (CPM) class; anything else is UNKNOWN.
LABEL_TO_CLASS = {"person": ObjectClass.PEDESTRIAN, "bicycle": ObjectClass.BICYCLE,
                  "car": ObjectClass.VEHICLE, "motorcycle": ObjectClass.VEHICLE,
                  "bus": ObjectClass.VEHICLE, "truck": ObjectClass.VEHICLE}


@dataclasses.dataclass
class Detection:
    """One detection: axis-aligned box [px] (top-left x, y, width, height), score in [0, 1]."""

    x: float
    y: float
    w: float
    h: float
    score: float
    label: str

    @property
    def object_class(self) -> ObjectClass:
        return LABEL_TO_CLASS.get(self.label, ObjectClass.UNKNOWN)

    @property
    def center(self) -> Tuple[float, float]:
        return self.x + self.w / 2.0, self.y + self.h / 2.0

    def contains(self, u: float, v: float) -> bool:
        return self.x <= u <= self.x + self.w and self.y <= v <= self.y + self.h


class Detector(abc.ABC):
    """Interface: ``detect(bgr image) -> detections``."""

    name = "detector"

    @abc.abstractmethod
    def detect(self, image_bgr: np.ndarray) -> List[Detection]:
        """Detect objects in an HxWx3 uint8 BGR image."""


def _nms(dets: List[Detection], iou_threshold: float, score_threshold: float) -> List[Detection]:
    """Per-label non-maximum suppression (OpenCV's NMSBoxes, labels kept apart by an offset)."""
    if not dets:
        return []
    labels = sorted({d.label for d in dets})
    offset = {lab: i * 100000.0 for i, lab in enumerate(labels)}
    boxes = [[d.x + offset[d.label], d.y, d.w, d.h] for d in dets]
    keep = cv2.dnn.NMSBoxes(boxes, [float(d.score) for d in dets], score_threshold, iou_threshold)
    return [dets[i] for i in np.asarray(keep, dtype=int).reshape(-1)]


class HogPeopleDetector(Detector):
    """OpenCV's default HOG people detector (64x128 window).

    :param hit_threshold: SVM margin threshold (OpenCV's ``hitThreshold``).
    :param upscale: resize factor before detection; > 1 finds people smaller than ~128 px tall
        (cost grows with its square).
    :param score_threshold: minimum score; the score is ``sigmoid(SVM margin)``, not calibrated.
    """

    name = "hog_people"

    def __init__(self, hit_threshold: float = 0.0, win_stride: int = 8, scale: float = 1.05,
                 upscale: float = 1.0, score_threshold: float = 0.5, nms_iou: float = 0.4):
        self._hog = cv2.HOGDescriptor()
        self._hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())
        self.hit_threshold = float(hit_threshold)
        self.win_stride = int(win_stride)
        self.scale = float(scale)
        self.upscale = float(upscale)
        self.score_threshold = float(score_threshold)
        self.nms_iou = float(nms_iou)

    def detect(self, image_bgr: np.ndarray) -> List[Detection]:
        img = image_bgr
        if self.upscale != 1.0:
            img = cv2.resize(img, None, fx=self.upscale, fy=self.upscale,
                             interpolation=cv2.INTER_LINEAR)
        rects, weights = self._hog.detectMultiScale(
            img, hitThreshold=self.hit_threshold, winStride=(self.win_stride, self.win_stride),
            padding=(8, 8), scale=self.scale)
        dets = []
        for (x, y, w, h), margin in zip(np.asarray(rects).reshape(-1, 4),
                                        np.asarray(weights).reshape(-1)):
            score = 1.0 / (1.0 + math.exp(-float(margin)))
            dets.append(Detection(x / self.upscale, y / self.upscale, w / self.upscale,
                                  h / self.upscale, score, "person"))
        return _nms(dets, self.nms_iou, self.score_threshold)


@dataclasses.dataclass(frozen=True)
class Letterbox:
    """How an image was fitted into the square network input: ``input = image * scale + pad``."""

    scale: float
    pad_x: float
    pad_y: float


def letterbox(image_bgr: np.ndarray, size: int) -> Tuple[np.ndarray, Letterbox]:
    """Resize keeping the aspect ratio and pad to ``size`` x ``size`` with grey 114 (YOLOv5)."""
    h, w = image_bgr.shape[:2]
    scale = min(size / w, size / h)
    nw, nh = int(round(w * scale)), int(round(h * scale))
    resized = cv2.resize(image_bgr, (nw, nh), interpolation=cv2.INTER_LINEAR)
    pad_x, pad_y = (size - nw) / 2.0, (size - nh) / 2.0
    top, left = int(round(pad_y - 0.1)), int(round(pad_x - 0.1))
    out = cv2.copyMakeBorder(resized, top, size - nh - top, left, size - nw - left,
                             cv2.BORDER_CONSTANT, value=(114, 114, 114))
    return out, Letterbox(scale, float(left), float(top))


def decode_yolov5(output: np.ndarray, lb: Letterbox, image_shape: Tuple[int, int],
                  class_names: Sequence[str] = COCO_NAMES, conf_threshold: float = 0.25,
                  iou_threshold: float = 0.45,
                  keep_labels: Optional[Sequence[str]] = None) -> List[Detection]:
    """Decode a YOLOv5 head output into detections in original-image pixels.

    :param output: ``(1, N, 5 + C)`` or ``(N, 5 + C)``: ``cx, cy, w, h`` [input px], objectness,
        then C class probabilities (already sigmoid-activated in the exported model).
    :param lb: the letterbox used to build the input.
    :param image_shape: (height, width) of the original image, for clipping.
    :param keep_labels: only these labels (None = all).
    """
    pred = np.asarray(output, dtype=np.float32)
    pred = pred.reshape(-1, pred.shape[-1])
    if pred.shape[1] != 5 + len(class_names):
        raise ValueError("YOLOv5 output has %d columns, expected 5 + %d classes"
                         % (pred.shape[1], len(class_names)))
    cls = np.argmax(pred[:, 5:], axis=1)
    score = pred[:, 4] * pred[np.arange(len(pred)), 5 + cls]
    sel = np.nonzero(score >= conf_threshold)[0]
    height, width = image_shape
    dets = []
    for i in sel:
        label = class_names[cls[i]]
        if keep_labels is not None and label not in keep_labels:
            continue
        cx, cy, w, h = pred[i, :4]
        x1 = (cx - w / 2.0 - lb.pad_x) / lb.scale
        y1 = (cy - h / 2.0 - lb.pad_y) / lb.scale
        x2 = (cx + w / 2.0 - lb.pad_x) / lb.scale
        y2 = (cy + h / 2.0 - lb.pad_y) / lb.scale
        x1, x2 = float(np.clip(x1, 0, width)), float(np.clip(x2, 0, width))
        y1, y2 = float(np.clip(y1, 0, height)), float(np.clip(y2, 0, height))
        if x2 - x1 < 1.0 or y2 - y1 < 1.0:
            continue
        dets.append(Detection(x1, y1, x2 - x1, y2 - y1, float(score[i]), label))
    return _nms(dets, iou_threshold, conf_threshold)


class YoloV5OnnxDetector(Detector):
    """YOLOv5 exported to ONNX, run by ``cv2.dnn``.

    :param model_path: the ``.onnx`` file.
    :param input_size: the export's square image size [px] (``--imgsz``, 640 by default).
    :raises FileNotFoundError: when ``model_path`` does not exist (with what to do about it).
    :raises RuntimeError: when OpenCV cannot load the model.
    """

    name = "yolov5_onnx"

    def __init__(self, model_path: str, input_size: int = 640, conf_threshold: float = 0.25,
                 iou_threshold: float = 0.45, class_names: Sequence[str] = COCO_NAMES,
                 keep_labels: Optional[Sequence[str]] = None):
        if not model_path or not os.path.isfile(model_path):
            raise FileNotFoundError(
                "YOLOv5 ONNX model not found: %r. Export one with YOLOv5's "
                "`python export.py --weights yolov5s.pt --include onnx`, or leave the model path "
                "empty to use the built-in HOG people detector." % (model_path,))
        try:
            self._net = cv2.dnn.readNetFromONNX(model_path)
        except cv2.error as exc:
            raise RuntimeError("OpenCV could not load %r as ONNX: %s" % (model_path, exc)) from exc
        self.input_size = int(input_size)
        self.conf_threshold = float(conf_threshold)
        self.iou_threshold = float(iou_threshold)
        self.class_names = tuple(class_names)
        self.keep_labels = tuple(keep_labels) if keep_labels else None

    def detect(self, image_bgr: np.ndarray) -> List[Detection]:
        img, lb = letterbox(image_bgr, self.input_size)
        blob = cv2.dnn.blobFromImage(img, 1.0 / 255.0, (self.input_size, self.input_size),
                                     swapRB=True, crop=False)
        self._net.setInput(blob)
        out = self._net.forward()
        return decode_yolov5(out, lb, image_bgr.shape[:2], self.class_names, self.conf_threshold,
                             self.iou_threshold, self.keep_labels)


def make_detector(model_path: str = "", **kwargs) -> Detector:
    """YOLOv5 ONNX when ``model_path`` is given, else the HOG people detector.

    ``kwargs`` go to the chosen class (unknown keys for it are ignored).
    """
    if model_path:
        keys = ("input_size", "conf_threshold", "iou_threshold", "keep_labels")
        return YoloV5OnnxDetector(model_path, **{k: v for k, v in kwargs.items() if k in keys})
    keys = ("hit_threshold", "win_stride", "scale", "upscale", "score_threshold", "nms_iou")
    return HogPeopleDetector(**{k: v for k, v in kwargs.items() if k in keys})
