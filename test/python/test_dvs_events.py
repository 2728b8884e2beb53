"""DVS event model, accumulator and Carla event layouts on synthetic frames and buffers."""
import numpy as np
import pytest
from sensor_msgs.msg import PointCloud2, PointField

from v2x_perception.dvs.accumulator import EventAccumulator, render_event_image
from v2x_perception.dvs.carla_events import (CARLA_DVS_EVENT_DTYPE, carla_point_array,
                                             events_from_carla_raw, events_from_pointcloud2)
from v2x_perception.dvs.event_model import EventCamera, EventCameraOptions, Events
from v2x_perception.pointcloud_fields import PointCloudFormatError, pointcloud2_fields

W, H = 64, 32


def bar_frame(left_px, width_px=8, bright=200, dark=40):
    img = np.full((H, W), dark, np.uint8)
    img[:, left_px:left_px + width_px] = bright
    return img


def test_first_frame_sets_references_only():
    cam = EventCamera()
    assert len(cam.process(bar_frame(10), 0.0)) == 0
    assert cam.reference_log.shape == (H, W)


def test_static_scene_fires_nothing_after_the_first_frame():
    rng = np.random.default_rng(7)
    scene = rng.integers(0, 256, (H, W), dtype=np.uint8)   # any texture, held still
    cam = EventCamera()
    for k in range(5):
        assert len(cam.process(scene, 0.1 * k)) == 0


def test_moving_bar_fires_at_its_edges_with_polarity():
    cam = EventCamera(EventCameraOptions(positive_threshold=0.3, negative_threshold=0.3))
    cam.process(bar_frame(10), 0.0)
    ev = cam.process(bar_frame(12), 0.1)          # the bar moved 2 px to the right
    cols_on = set(ev.x[ev.polarity].tolist())
    cols_off = set(ev.x[~ev.polarity].tolist())
    assert cols_on == {18, 19}                     # leading edge: dark -> bright, ON
    assert cols_off == {10, 11}                    # trailing edge: bright -> dark, OFF
    # log(200/255 + eps) - log(40/255 + eps) = 1.61 -> 5 events per pixel of each edge
    assert ev.on_count == ev.off_count == 2 * H * 5
    assert np.all((ev.t_s > 0.0) & (ev.t_s <= 0.1)) and np.all(np.diff(ev.t_s) >= 0)


def test_threshold_and_residual_are_kept():
    opts = EventCameraOptions(positive_threshold=0.5, negative_threshold=0.5, log_eps=1e-3)
    cam = EventCamera(opts)
    base = 0.2
    step = np.exp(0.3) * (base + 1e-3) - 1e-3     # +0.3 in log: below the threshold
    cam.process(np.full((2, 2), base, np.float32), 0.0)
    assert len(cam.process(np.full((2, 2), step, np.float32), 0.1)) == 0
    # another +0.3 (0.6 in total since the reference): one event per pixel, residual 0.1 kept
    step2 = np.exp(0.6) * (base + 1e-3) - 1e-3
    ev = cam.process(np.full((2, 2), step2, np.float32), 0.2)
    assert len(ev) == 4 and ev.on_count == 4
    np.testing.assert_allclose(cam.reference_log, np.log(base + 1e-3) + 0.5, atol=1e-6)
    # a smaller threshold splits the same change into more events
    fine = EventCamera(EventCameraOptions(positive_threshold=0.1, negative_threshold=0.1))
    fine.process(np.full((2, 2), base, np.float32), 0.0)
    assert len(fine.process(np.full((2, 2), step2, np.float32), 0.1)) == 4 * 5


def test_darkening_gives_off_events_and_refractory_period_silences():
    cam = EventCamera(EventCameraOptions(refractory_period_s=0.15))
    cam.process(np.full((4, 4), 200, np.uint8), 0.0)
    ev = cam.process(np.full((4, 4), 60, np.uint8), 0.1)
    assert len(ev) > 0 and ev.on_count == 0
    assert len(cam.process(np.full((4, 4), 200, np.uint8), 0.2)) == 0   # 0.1 s after firing
    # the silenced change was not absorbed into the reference: it fires once the period is over
    later = cam.process(np.full((4, 4), 200, np.uint8), 0.4)
    assert later.on_count > 0 and later.off_count == 0


def test_time_going_back_or_new_size_restarts():
    cam = EventCamera()
    cam.process(bar_frame(10), 1.0)
    assert len(cam.process(bar_frame(20), 0.5)) == 0                    # stamp went back
    assert len(cam.process(np.zeros((8, 8), np.uint8), 2.0)) == 0       # other size
    assert cam.shape == (8, 8)


def test_colour_frames_and_bad_options():
    cam = EventCamera()
    bgr = np.repeat(bar_frame(10)[:, :, None], 3, axis=2)
    cam.process(bgr, 0.0)
    assert len(cam.process(np.repeat(bar_frame(14)[:, :, None], 3, axis=2), 0.1)) > 0
    with pytest.raises(ValueError, match="positive_threshold"):
        EventCamera(EventCameraOptions(positive_threshold=0.0))
    with pytest.raises(ValueError, match="channels"):
        cam.process(np.zeros((4, 4, 2), np.uint8), 0.2)


def events(xs, ys, ts, pols):
    return Events(np.array(xs, np.uint16), np.array(ys, np.uint16), np.array(ts, float),
                  np.array(pols, bool))


def test_window_accumulator_forgets_old_events():
    acc = EventAccumulator(4, 3, window_s=0.1)
    acc.add(events([0, 0, 3], [0, 0, 2], [0.00, 0.01, 0.02], [True, True, False]))
    on, off = acc.counts()
    assert on[0, 0] == 2 and off[2, 3] == 1 and on.sum() == 2
    acc.add(events([1], [1], [0.15], [False]))
    on, off = acc.counts()
    assert on.sum() == 0 and off[2, 3] == 0 and off[1, 1] == 1   # the first batch aged out
    acc.add(events([9], [0], [0.16], [True]))                    # outside the 4x3 sensor
    assert acc.dropped_out_of_bounds == 1


def test_decay_accumulator_weighs_by_age():
    acc = EventAccumulator(2, 1, window_s=1.0, decay_time_s=0.1)
    acc.add(events([0], [0], [0.0], [True]), now_s=0.1)
    on, _ = acc.counts()
    assert on[0, 0] == pytest.approx(np.exp(-1.0))


def test_render_colours_on_blue_off_red():
    on = np.array([[3.0, 0.0, 0.0]])
    off = np.array([[0.0, 1.0, 0.0]])
    img = render_event_image(on, off, saturation_count=2.0)
    assert tuple(img[0, 0]) == (255, 0, 0)      # BGR: blue
    assert tuple(img[0, 1]) == (0, 0, 127)      # half-saturated red
    assert tuple(img[0, 2]) == (0, 0, 0)


def carla_raw(xs, ys, ts_ns, pols):
    arr = np.zeros(len(xs), CARLA_DVS_EVENT_DTYPE)
    arr["x"], arr["y"], arr["t"], arr["pol"] = xs, ys, ts_ns, pols
    return arr.tobytes()


def test_carla_raw_events():
    raw = carla_raw([5, 639], [7, 479], [1_500_000_000, 1_500_000_123], [True, False])
    assert len(raw) == 26                          # packed 13-byte events
    ev = events_from_carla_raw(raw)
    assert ev.x.tolist() == [5, 639] and ev.y.tolist() == [7, 479]
    np.testing.assert_allclose(ev.t_s, [1.5, 1.500000123])
    assert ev.polarity.tolist() == [True, False]
    with pytest.raises(ValueError, match="13-byte"):
        events_from_carla_raw(raw[:-1])


def to_msg(array):
    fields, step = pointcloud2_fields(array)
    return PointCloud2(height=1, width=array.size, point_step=step, row_step=step * array.size,
                       fields=[PointField(name=n, offset=o, datatype=d, count=c)
                               for n, o, d, c in fields], is_bigendian=False,
                       data=array.tobytes(), is_dense=True)


def test_carla_bridge_pointcloud_layout_round_trip():
    ev = events([1, 2], [3, 4], [0.25, 0.5], [True, False])
    arr = carla_point_array(ev)
    msg = to_msg(arr)
    assert msg.point_step == 13
    assert [(f.name, f.offset, f.datatype) for f in msg.fields] == \
        [("x", 0, PointField.UINT16), ("y", 2, PointField.UINT16), ("t", 4, PointField.FLOAT64),
         ("pol", 12, PointField.INT8)]
    back = events_from_pointcloud2(msg)
    assert back.x.tolist() == [1, 2] and back.y.tolist() == [3, 4]
    np.testing.assert_allclose(back.t_s, [0.25, 0.5])
    assert back.polarity.tolist() == [True, False]


def test_bad_event_clouds_are_rejected_clearly():
    arr = np.zeros(2, [("x", "<f4"), ("y", "<f4"), ("z", "<f4")])
    with pytest.raises(PointCloudFormatError, match="lacks field.*t, pol"):
        events_from_pointcloud2(to_msg(arr))
    good = to_msg(carla_point_array(events([1], [1], [0.0], [True])))
    good.data = good.data[:-1]
    with pytest.raises(PointCloudFormatError, match="data bytes"):
        events_from_pointcloud2(good)
