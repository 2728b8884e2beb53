"""The paper's DVS observation on real footage, measured: walking people fire many events,
people standing still (and the static background) nearly none.

The event model runs over OpenCV's sample video ``vtest.avi`` (10 fps). Ground truth comes from
hand-checked person boxes (``test/data/vtest_people.yaml``: HOG detections linked and checked by
eye, labelled ``still`` or ``moving``), not from the event model. The density of a region is the
number of events inside it per pixel and per second [events / (px s)], over the frames of its
range. The rest of the frame (everything outside the annotated boxes, so also the walkers that
are not annotated and a fluttering barrier tape) is reported as ``rest_of_frame``.
Writes ``<prefix>.png`` (the frame next to its event image, boxes drawn) and ``<prefix>.json``.
"""

import argparse
import dataclasses
import json
import os
import sys
from typing import Dict, List

import cv2
import numpy as np
import yaml

from v2x_perception.dvs.accumulator import EventAccumulator, render_event_image
from v2x_perception.dvs.event_model import EventCamera, EventCameraOptions

VTEST_AVI = "/usr/share/doc/opencv-doc/examples/data/vtest.avi"
DEFAULT_ANNOTATIONS = os.path.join(os.path.dirname(__file__), "..", "..", "..", "test", "data",
                                   "vtest_people.yaml")


@dataclasses.dataclass
class Person:
    """One annotated person: box of ``size_px`` centred on keyframes, linearly interpolated."""

    name: str
    state: str                 #: "still" or "moving"
    first_frame: int
    last_frame: int
    size_px: tuple             #: (width, height) [px]
    keyframes: np.ndarray      #: rows (frame, centre x [px], centre y [px])

    def box(self, frame: int):
        """(x0, y0, x1, y1) [px], half-open, or None outside the frame range."""
        if not self.first_frame <= frame <= self.last_frame:
            return None
        cx = np.interp(frame, self.keyframes[:, 0], self.keyframes[:, 1])
        cy = np.interp(frame, self.keyframes[:, 0], self.keyframes[:, 2])
        w, h = self.size_px
        return (int(round(cx - w / 2.0)), int(round(cy - h / 2.0)),
                int(round(cx + w / 2.0)), int(round(cy + h / 2.0)))


def load_annotations(path: str) -> List[Person]:
    with open(path) as f:
        doc = yaml.safe_load(f)
    persons = []
    for p in doc["persons"]:
        if p["state"] not in ("still", "moving"):
            raise ValueError("%s: state must be still or moving, got %r" % (p["name"], p["state"]))
        kf = np.asarray(p["keyframes"], float).reshape(-1, 3)
        persons.append(Person(p["name"], p["state"], int(p["frames"][0]), int(p["frames"][1]),
                              tuple(p["size_px"]), kf[np.argsort(kf[:, 0])]))
    return persons


def read_gray_frames(path: str, last_frame: int) -> List[np.ndarray]:
    cap = cv2.VideoCapture(path)
    if not cap.isOpened():
        raise OSError("cannot open video %s" % path)
    frames = []
    while len(frames) <= last_frame:
        ok, bgr = cap.read()
        if not ok:
            break
        frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))
    fps = cap.get(cv2.CAP_PROP_FPS) or 10.0
    cap.release()
    return frames, float(fps)


def measure(video: str, persons: List[Person], options: EventCameraOptions,
            figure_frame: int = 550, figure_window_s: float = 0.3) -> Dict:
    """Runs the event model over the video and returns the report dict (plus two images)."""
    last = max(p.last_frame for p in persons)
    frames, fps = read_gray_frames(video, max(last, figure_frame))
    if len(frames) <= last:
        raise ValueError("%s has %d frames, the annotations need %d" % (video, len(frames), last + 1))
    h, w = frames[0].shape
    camera = EventCamera(options)
    acc = EventAccumulator(w, h, window_s=figure_window_s)
    per_person = {p.name: [0, 0] for p in persons}   # events, box pixel-frames
    rest = [0, 0]
    total_on = total_off = 0
    figure = None
    for k, frame in enumerate(frames):
        stamp = k / fps
        ev = camera.process(frame, stamp)
        total_on += ev.on_count
        total_off += ev.off_count
        if k >= figure_frame - int(round(figure_window_s * fps)) + 1:
            acc.add(ev, now_s=stamp)
        if k == 0:
            continue   # the first frame only sets the references
        count = np.bincount(ev.y.astype(np.int64) * w + ev.x, minlength=w * h).reshape(h, w)
        mask = np.zeros((h, w), bool)
        for p in persons:
            b = p.box(k)
            if b is None:
                continue
            x0, y0, x1, y1 = max(b[0], 0), max(b[1], 0), min(b[2], w), min(b[3], h)
            per_person[p.name][0] += int(count[y0:y1, x0:x1].sum())
            per_person[p.name][1] += (x1 - x0) * (y1 - y0)
            mask[y0:y1, x0:x1] = True
        rest[0] += int(count[~mask].sum())
        rest[1] += int(np.count_nonzero(~mask))
        if k == figure_frame:
            on, off = acc.counts(stamp)
            figure = _figure(frame, on, off, persons, k)

    def density(events, pixel_frames):
        return events * fps / pixel_frames if pixel_frames else float("nan")

    result_persons = []
    for p in persons:
        e, pf = per_person[p.name]
        result_persons.append({"name": p.name, "state": p.state,
                               "frames": [p.first_frame, p.last_frame], "events": e,
                               "density_events_per_px_s": density(e, pf)})
    by_state = {}
    for state in ("moving", "still"):
        e = sum(per_person[p.name][0] for p in persons if p.state == state)
        pf = sum(per_person[p.name][1] for p in persons if p.state == state)
        by_state[state] = density(e, pf)
    report = {
        "video": video, "frames": len(frames), "fps": fps, "size_px": [w, h],
        "event_model": dataclasses.asdict(options),
        "ground_truth": "hand-checked person boxes (test/data/vtest_people.yaml), independent "
                        "of the event model",
        "total_events": {"on": total_on, "off": total_off},
        "persons": result_persons,
        "density_events_per_px_s": {"moving_people": by_state["moving"],
                                    "still_people": by_state["still"],
                                    "rest_of_frame": density(*rest)},
    }
    d = report["density_events_per_px_s"]
    report["moving_to_still_ratio"] = d["moving_people"] / max(d["still_people"], 1e-12)
    report["moving_to_rest_ratio"] = d["moving_people"] / max(d["rest_of_frame"], 1e-12)
    return report, figure


def _figure(frame, on, off, persons, k):
    left = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    right = render_event_image(on, off)
    for img in (left, right):
        for p in persons:
            b = p.box(k)
            if b is not None:
                colour = (0, 255, 0) if p.state == "still" else (0, 255, 255)
                cv2.rectangle(img, (b[0], b[1]), (b[2], b[3]), colour, 2)
                cv2.putText(img, p.state, (b[0], b[1] - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                            colour, 1)
    cv2.putText(left, "vtest.avi frame %d" % k, (10, 25), cv2.FONT_HERSHEY_SIMPLEX, 0.7,
                (255, 255, 255), 2)
    cv2.putText(right, "DVS events, last 0.3 s (ON blue, OFF red)", (10, 25),
                cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 2)
    return np.hstack([left, right])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("output_prefix", help="writes OUTPUT_PREFIX.png and OUTPUT_PREFIX.json")
    ap.add_argument("--video", default=VTEST_AVI)
    ap.add_argument("--annotations", default=os.path.normpath(DEFAULT_ANNOTATIONS))
    ap.add_argument("--contrast-threshold", type=float, default=0.3,
                    help="log-intensity step of an event, ON and OFF [log units]")
    ap.add_argument("--figure-frame", type=int, default=550)
    args = ap.parse_args(argv)
    if not os.path.exists(args.video):
        print("dvs_report: %s not found (Debian package opencv-doc); nothing to do" % args.video,
              file=sys.stderr)
        return 2
    opts = EventCameraOptions(positive_threshold=args.contrast_threshold,
                              negative_threshold=args.contrast_threshold)
    report, figure = measure(args.video, load_annotations(args.annotations), opts,
                             figure_frame=args.figure_frame)
    out_dir = os.path.dirname(os.path.abspath(args.output_prefix))
    os.makedirs(out_dir, exist_ok=True)
    if figure is not None:
        cv2.imwrite(args.output_prefix + ".png", figure)
    with open(args.output_prefix + ".json", "w") as f:
        json.dump(report, f, indent=2)
    d = report["density_events_per_px_s"]
    print("dvs_report: events / (px s): moving people %.3f, still people %.3f, rest of frame "
          "%.3f (moving/still %.1fx) -> %s.{png,json}"
          % (d["moving_people"], d["still_people"], d["rest_of_frame"],
             report["moving_to_still_ratio"], args.output_prefix))
    return 0
