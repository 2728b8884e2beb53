#!/usr/bin/python3
"""Real rviz under Xvfb (software GL) paints the paper's Table 1 bands in the costmap colours.

1. ``test_band_colours_where_the_grid_has_them``: a latched nav_msgs/OccupancyGrid in frame
   ``map`` with six 2 m x 2 m blocks (top row 20, 40, 70; bottom row, i.e. grid rows 0..19, 100,
   0, -1) is shown by rviz with ``rviz_costmap_colours.rviz`` (one Map display, costmap scheme,
   alpha 1, dark green background, top-down orthographic camera at 100 px/m). The grid is located
   in the screenshot from the colours themselves (inside the render area, which is the only place
   with the background colour), then the centre of every block must have its band's colour class
   (blue, purple, red, pink, teal-grey; 0 transparent = the background), the grid's on-screen
   size must be 600 x 400 px, and each block's median colour must match the measured palette.
2. ``test_config_<name>`` for every shipped ``rviz/*.rviz``: the config parses, uses the fixed
   frame ``map`` and the costmap scheme on its Map displays; rviz loads it with no error record,
   stays up, shows the config's background, and the synthetic grid published on its enabled Map
   topics appears in all five band colours.
3. ``test_shipped_configs_present`` / ``test_shipped_configs_consistent`` (no rviz needed, never
   skipped): the four configs exist; fixed frame, topics and colour schemes as in 2.

Every wait polls screenshots until the condition holds or ``TIMEOUT_S`` passes; no fixed sleeps.
Xvfb and rviz are killed in every case. Screenshots and rviz logs are kept next to the result
XML (``<results>/v2x_perception/rviz_costmap_colours/``, or ``/tmp/rviz_costmap_colours``); the
test logs their paths. Skipped, with the reason, where rviz, Xvfb, xwd or convert are missing.
"""
import glob
import os
import sys
import time
import unittest

import numpy as np
import rospkg
import rospy
import yaml
from nav_msgs.msg import OccupancyGrid

from v2x_perception.testing import rostest_runner
from v2x_perception.testing.rviz_screen import (BAND_CLASS, CLASS_NAMES, MEASURED_RGB,
                                                RvizProcess, VirtualScreen, class_counts,
                                                classify, missing_tools, rviz_log_problems,
                                                save_png, screenshot)

PKG = "v2x_perception"
TIMEOUT_S = 120.0          # wall clock per rviz start; software GL on a loaded 2-core machine
POLL_S = 0.5
SCREEN = (1280, 800)

# The synthetic grid: 3 x 2 blocks of BLOCK_CELLS cells at RESOLUTION_M. Rows are listed top
# (high y, image top) first; grid row 0 is the bottom row.
RESOLUTION_M = 0.1
BLOCK_CELLS = 20
LAYOUT = ((20, 40, 70),
          (100, 0, -1))

# The colour test config (next to this file) and its fixed camera.
TEST_CONFIG = os.path.join(os.path.dirname(os.path.abspath(__file__)), "rviz_costmap_colours.rviz")
TEST_TOPIC = "/rviz_colour_test/grid"
TEST_BACKGROUND = (0, 96, 0)
TEST_SCALE_PX_PER_M = 100.0
CENTRE_FRACTION = 0.5      # the central half (per axis) of a block is checked
MIN_CLASS_SHARE = 0.95     # of its pixels in the expected class
RGB_TOLERANCE = 16         # per channel, block median vs the measured palette
SIZE_TOLERANCE = 0.03      # on-screen grid size vs 6 m x 4 m at 100 px/m

SHIPPED_CONFIGS = ("occupancy", "prediction", "static_mapping", "sil")
#: Topics of the package a shipped config may show, by display class (README, ROS API).
KNOWN_TOPICS = {
    "rviz/Map": {"/prob_grid", "/static_grid", "/dynamic_grid", "/binary_grid", "/prob_map",
                 "/predicted_grid", "/v2x_grid", "/cloud_binary_grid", "/static_map"},
    "rviz/MarkerArray": {"/tracked_objects_markers", "/occupied_voxels"},
    "rviz/LaserScan": {"/scan", "/cloud_scan"},
    "rviz/PointCloud2": {"/points", "/carla/lidar/points", "/map_cloud"},
    "rviz/Image": {"/dvs/event_image", "/carla/dvs/event_image"},
}
#: Map topics that may use rviz's "map" scheme: Gmapping-style binary grids (100 black, 0 white).
MAP_SCHEME_ALLOWED = {"/binary_grid"}
#: Tests that need neither rviz nor a screen (never skipped).
NO_GUI_TESTS = ("test_shipped_configs_present", "test_shipped_configs_consistent")
MIN_CLASS_PIXELS = 100     # each band colour must cover at least this many pixels (shipped configs)
MIN_BACKGROUND_SHARE = 0.1  # of the screen showing the config's background colour

RVIZ_DIR = os.path.join(rospkg.RosPack().get_path(PKG), "rviz")


def artifact_dir():
    """Directory for screenshots and rviz logs: next to rostest's result XML, else /tmp."""
    for arg in sys.argv:
        if arg.startswith(rostest_runner.XML_OUTPUT_FLAG):
            base = os.path.dirname(arg[len(rostest_runner.XML_OUTPUT_FLAG):])
            break
    else:
        base = "/tmp"
    path = os.path.join(base, "rviz_costmap_colours")
    os.makedirs(path, exist_ok=True)
    for stale in glob.glob(os.path.join(path, "*.png")) + glob.glob(os.path.join(path, "*.log")):
        os.remove(stale)                       # only this test writes here
    return path


def make_grid(centre_x=0.0, centre_y=0.0):
    """The synthetic OccupancyGrid of :data:`LAYOUT`, centred on (centre_x, centre_y) in map."""
    rows, cols = len(LAYOUT), len(LAYOUT[0])
    height, width = rows * BLOCK_CELLS, cols * BLOCK_CELLS
    data = np.zeros((height, width), dtype=np.int8)
    for r, row in enumerate(LAYOUT):
        grid_r = rows - 1 - r                       # LAYOUT lists the top (high y) row first
        for c, value in enumerate(row):
            data[grid_r * BLOCK_CELLS:(grid_r + 1) * BLOCK_CELLS,
                 c * BLOCK_CELLS:(c + 1) * BLOCK_CELLS] = value
    msg = OccupancyGrid()
    msg.header.frame_id = "map"
    msg.header.stamp = rospy.Time.now()
    msg.info.map_load_time = msg.header.stamp
    msg.info.resolution = RESOLUTION_M
    msg.info.width, msg.info.height = width, height
    msg.info.origin.position.x = centre_x - width * RESOLUTION_M / 2.0
    msg.info.origin.position.y = centre_y - height * RESOLUTION_M / 2.0
    msg.info.origin.orientation.w = 1.0
    msg.data = data.ravel().tolist()
    return msg


def bounding_box(mask):
    """``(x0, y0, x1, y1)`` (inclusive) of the true pixels of ``mask``, or None."""
    ys, xs = np.nonzero(mask)
    if xs.size == 0:
        return None
    return int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max())


def check_band_layout(image):
    """Checks the colour test screenshot. Returns ``(ok, report lines, measured RGB by value)``."""
    report = []
    render = bounding_box((np.abs(image.astype(np.int16) - TEST_BACKGROUND) <= 3).all(axis=-1))
    if render is None:
        return False, ["no render area yet (background %s not on screen)" % (TEST_BACKGROUND,)], {}
    rx0, ry0, rx1, ry1 = render
    area = image[ry0:ry1 + 1, rx0:rx1 + 1]
    labels = classify(area, background=TEST_BACKGROUND)
    band_labels = [CLASS_NAMES.index(n) for n in ("blue", "purple", "red", "pink", "teal-grey")]
    grid_box = bounding_box(np.isin(labels, band_labels))
    if grid_box is None:
        return False, ["render area %s shows no band colour yet" % (render,)], {}
    gx0, gy0, gx1, gy1 = grid_box
    width_px, height_px = gx1 - gx0 + 1, gy1 - gy0 + 1
    rows, cols = len(LAYOUT), len(LAYOUT[0])
    expected_w = cols * BLOCK_CELLS * RESOLUTION_M * TEST_SCALE_PX_PER_M
    expected_h = rows * BLOCK_CELLS * RESOLUTION_M * TEST_SCALE_PX_PER_M
    ok = True
    line = "grid on screen at x %d..%d, y %d..%d: %d x %d px (expected %.0f x %.0f)" % (
        rx0 + gx0, rx0 + gx1, ry0 + gy0, ry0 + gy1, width_px, height_px, expected_w, expected_h)
    if (abs(width_px - expected_w) > SIZE_TOLERANCE * expected_w
            or abs(height_px - expected_h) > SIZE_TOLERANCE * expected_h):
        ok = False
        line += "  WRONG SIZE"
    report.append(line)
    measured = {}
    block_w, block_h = width_px / cols, height_px / rows
    margin = (1.0 - CENTRE_FRACTION) / 2.0
    for r, row in enumerate(LAYOUT):
        for c, value in enumerate(row):
            x0 = int(round(gx0 + (c + margin) * block_w))
            x1 = int(round(gx0 + (c + 1 - margin) * block_w))
            y0 = int(round(gy0 + (r + margin) * block_h))
            y1 = int(round(gy0 + (r + 1 - margin) * block_h))
            patch = labels[y0:y1, x0:x1]
            expected = BAND_CLASS[value]
            share = float(np.mean(patch == CLASS_NAMES.index(expected)))
            counts = class_counts(patch)
            found = max(counts, key=counts.get)
            median = tuple(int(v) for v in np.median(area[y0:y1, x0:x1].reshape(-1, 3), axis=0))
            measured[value] = median
            status = "ok"
            if share < MIN_CLASS_SHARE:
                ok, status = False, "WRONG (mostly %s)" % found
            elif value in MEASURED_RGB and max(abs(a - b) for a, b in
                                               zip(median, MEASURED_RGB[value])) > RGB_TOLERANCE:
                ok, status = False, "WRONG RGB (palette %s)" % (MEASURED_RGB[value],)
            report.append("value %4d: expected %-10s %5.1f %% of the centre, median RGB %s  %s"
                          % (value, expected, 100.0 * share, median, status))
    return ok, report, measured


def poll_screen(display, rviz, condition, timeout_s=TIMEOUT_S):
    """Screenshots until ``condition(image)`` returns ``(True, ...)``, rviz dies or time is up.

    :return: ``(last image, last condition result)``.
    """
    deadline = time.monotonic() + timeout_s
    image, result, error = None, (False, ["no screenshot taken"]), None
    while True:
        try:
            image = screenshot(display)
            result = condition(image)
        except RuntimeError as e:          # a transient X error while rviz maps its windows
            error = e
        if result[0] or not rviz.alive() or time.monotonic() >= deadline:
            if image is None:
                raise AssertionError("no screenshot of %s within %.0f s: %s"
                                     % (display, timeout_s, error))
            return image, result
        time.sleep(POLL_S)


def load_config(path):
    with open(path) as f:
        return yaml.safe_load(f)


def displays_of(config):
    """Flat list of the display dicts of an rviz config (groups expanded)."""
    out = []

    def walk(displays):
        for d in displays or []:
            out.append(d)
            if d.get("Class") == "rviz/Group":
                walk(d.get("Displays"))
    walk(config["Visualization Manager"].get("Displays"))
    return out


def view_centre(config):
    """(x, y) in the fixed frame that the config's camera looks at."""
    view = config["Visualization Manager"]["Views"]["Current"]
    if view["Class"] == "rviz/TopDownOrtho":
        return float(view.get("X", 0.0)), float(view.get("Y", 0.0))
    focal = view.get("Focal Point", {})
    return float(focal.get("X", 0.0)), float(focal.get("Y", 0.0))


def parse_rgb(text):
    return tuple(int(v) for v in str(text).split(";"))


class TestRvizCostmapColours(unittest.TestCase):
    screen = None
    missing = []

    @classmethod
    def setUpClass(cls):
        cls.missing = missing_tools()
        cls.artifacts = artifact_dir()
        cls.publishers = {}
        if not cls.missing:
            cls.screen = VirtualScreen(*SCREEN)
            rospy.loginfo("Xvfb on display %s; screenshots and rviz logs in %s",
                          cls.screen.display, cls.artifacts)

    @classmethod
    def tearDownClass(cls):
        if cls.screen is not None:
            cls.screen.close()

    def setUp(self):
        if self.missing and self._testMethodName not in NO_GUI_TESTS:
            self.skipTest("not installed: %s (Debian: rviz xvfb x11-apps imagemagick)"
                          % ", ".join(self.missing))

    def publish_grid(self, topic, centre):
        if topic not in self.publishers:
            self.publishers[topic] = rospy.Publisher(topic, OccupancyGrid, queue_size=1, latch=True)
        self.publishers[topic].publish(make_grid(*centre))

    def start_rviz(self, config, name):
        rviz = RvizProcess(config, self.screen.display, os.path.join(self.artifacts, name + ".log"))
        self.addCleanup(rviz.close)
        return rviz

    def run_rviz(self, config, name, condition):
        """Starts rviz with ``config`` and polls screenshots until ``condition`` holds.

        rviz under software GL on a loaded machine occasionally dies of a signal (SIGSEGV) while
        it creates its GL context, before it has drawn anything. Such a start-up crash, and only
        that, is retried once (logged, its log kept); a second crash, an exit with a status, or a
        crash after the condition held fails the test.

        :return: ``(rviz, last image, condition result, seconds)``.
        """
        for attempt in (1, 2):
            label = name if attempt == 1 else name + "_retry"
            started = time.monotonic()
            rviz = self.start_rviz(config, label)
            image, result = poll_screen(self.screen.display, rviz, condition)
            elapsed = time.monotonic() - started
            code = rviz.proc.poll()
            if attempt == 2 or result[0] or code is None or code >= 0:
                return rviz, image, result, elapsed
            rospy.logwarn("rviz died of signal %d %.1f s into its start-up with %s, before "
                          "drawing it (log %s); starting it once more", -code, elapsed,
                          os.path.basename(config), rviz.log_path)

    def keep(self, image, name):
        path = save_png(image, os.path.join(self.artifacts, name + ".png"))
        rospy.loginfo("screenshot: %s", path)
        print("screenshot: %s" % path)
        return path

    def test_band_colours_where_the_grid_has_them(self):
        self.publish_grid(TEST_TOPIC, (0.0, 0.0))
        rviz, image, (ok, report, measured), elapsed = self.run_rviz(
            TEST_CONFIG, "colour_test", check_band_layout)
        path = self.keep(image, "colour_test")
        text = "\n".join(report)
        rospy.loginfo("colour test after %.1f s:\n%s", elapsed, text)
        print(text)
        self.assertTrue(rviz.alive(), "rviz exited (code %s); log %s:\n%s"
                        % (rviz.proc.poll(), rviz.log_path, rviz.output()[-3000:]))
        self.assertTrue(ok, "Table 1 colours not where the grid has them within %.0f s "
                        "(screenshot %s):\n%s" % (TIMEOUT_S, path, text))
        self.assertEqual(rviz_log_problems(rviz.output()), [])

    def test_shipped_configs_present(self):
        found = {os.path.splitext(os.path.basename(p))[0]
                 for p in glob.glob(os.path.join(RVIZ_DIR, "*.rviz"))}
        self.assertLessEqual(set(SHIPPED_CONFIGS), found)

    def test_shipped_configs_consistent(self):
        for path in sorted(glob.glob(os.path.join(RVIZ_DIR, "*.rviz"))):
            self.lint_config(os.path.splitext(os.path.basename(path))[0], load_config(path))

    def lint_config(self, name, config):
        """Fixed frame map, package topics, costmap scheme. Returns the enabled costmap topics."""
        manager = config["Visualization Manager"]
        self.assertEqual(manager["Global Options"]["Fixed Frame"], "map", name)
        map_topics = []
        for display in displays_of(config):
            cls = display.get("Class")
            topic = display.get("Topic", display.get("Marker Topic", display.get("Image Topic")))
            if cls in KNOWN_TOPICS:
                self.assertIn(topic, KNOWN_TOPICS[cls], "%s: %s %r is not a topic of the package"
                              % (name, cls, display.get("Name")))
            if cls == "rviz/Map":
                if topic not in MAP_SCHEME_ALLOWED:
                    self.assertEqual(display.get("Color Scheme"), "costmap",
                                     "%s: Map display %r" % (name, display.get("Name")))
                if display.get("Enabled") and display.get("Color Scheme") == "costmap":
                    map_topics.append(topic)
        self.assertTrue(map_topics, "%s: no enabled costmap Map display" % name)
        return map_topics

    def check_shipped_config(self, path):
        name = os.path.splitext(os.path.basename(path))[0]
        config = load_config(path)
        map_topics = self.lint_config(name, config)
        options = config["Visualization Manager"]["Global Options"]
        background = parse_rgb(options["Background Color"])
        for topic in map_topics:
            self.publish_grid(topic, view_centre(config))

        wanted = ("blue", "purple", "red", "pink", "teal-grey")

        def shows_everything(image):
            is_background = (np.abs(image.astype(np.int16) - background) <= 3).all(axis=-1)
            bg_share = float(np.mean(is_background))
            render = bounding_box(is_background)   # colours are counted in the render area only
            if render is None:
                return False, ["%s: background %s not on screen yet" % (name, background)]
            x0, y0, x1, y1 = render
            counts = class_counts(classify(image[y0:y1 + 1, x0:x1 + 1]))
            ok = (all(counts[c] >= MIN_CLASS_PIXELS for c in wanted)
                  and bg_share >= MIN_BACKGROUND_SHARE)
            return ok, ["%s: %s; background %s on %.0f %% of the screen" % (
                name, ", ".join("%s %d px" % (c, counts[c]) for c in wanted), background,
                100.0 * bg_share)]

        rviz, image, (ok, report), elapsed = self.run_rviz(path, "config_" + name,
                                                           shows_everything)
        shot = self.keep(image, "config_" + name)
        rospy.loginfo("%s after %.1f s: %s", name, elapsed, report[0])
        print(report[0])
        self.assertTrue(rviz.alive(), "rviz exited with %s (code %s); log %s:\n%s"
                        % (name, rviz.proc.poll(), rviz.log_path, rviz.output()[-3000:]))
        self.assertTrue(ok, "within %.0f s (screenshot %s): %s" % (TIMEOUT_S, shot, report[0]))
        self.assertEqual(rviz_log_problems(rviz.output()), [], "rviz log %s" % rviz.log_path)


def _add_config_tests():
    for path in sorted(glob.glob(os.path.join(RVIZ_DIR, "*.rviz"))):
        name = os.path.splitext(os.path.basename(path))[0]

        def test(self, path=path):
            self.check_shipped_config(path)
        test.__name__ = "test_config_%s" % name
        test.__doc__ = "rviz/%s.rviz loads under Xvfb and shows the costmap colours" % name
        setattr(TestRvizCostmapColours, test.__name__, test)


_add_config_tests()

if __name__ == "__main__":
    rospy.init_node("test_rviz_costmap_colours")
    rostest_runner.rosrun(PKG, "test_rviz_costmap_colours", TestRvizCostmapColours)
