"""The run-time tunable parameters of the nodelets (dynamic_reconfigure): one source for the
``cfg/*.cfg`` files (name, type, default, range, description) and the README's "Run-time
tuning" tables (``tools/tunables-table`` writes them; ``test_tunables`` checks they are current
and that the defaults are the C++ ones, which the nodelets write to the parameter server).

Geometry, frames, topics and anything that fixes what was already exported (``free_as_unknown``,
``binary_occupied_threshold``, the horizons) stay load-time parameters. A value outside its range
is clamped by dynamic_reconfigure; a combination the model refuses (its ``validate()``) leaves the
previous configuration in place.

Plain Python without ROS imports: the cfg generators run it at build time."""
from collections import namedtuple

Tunable = namedtuple("Tunable", "name type default min max description")


def _t(name, default, lo, hi, description):
    kind = "bool" if isinstance(default, bool) else "int" if isinstance(default, int) else "double"
    return Tunable(name, kind, default, lo, hi, description)


DYNAMIC_GRID = [
    _t("publish_period_s", 0.0, 0.0, 10.0, "s of scan time between publications; 0 = every scan"),
    _t("no_return_clear_range_m", 20.0, 0.0, 100.0, "m cleared by a no-return beam (capped at range_max); 0 = off"),
    _t("max_hit_range_m", 0.0, 0.0, 100.0, "m; farther echoes count as no return; 0 = range_max"),
    _t("zero_range_is_no_return", False, None, None, "a range of 0 clears like +inf (drivers that send 0 for no echo)"),
    _t("static_hit_probability", 0.7, 0.5, 0.999, "p, hit on a cell not known to be free; > 0.5"),
    _t("static_miss_probability", 0.4, 0.001, 0.5, "p, beam passes through; < 0.5"),
    _t("static_slow_hit_probability", 0.505, 0.5, 0.999, "p, hit on a known-free cell (slow learning)"),
    _t("static_min_probability", 0.03, 0.001, 0.099, "p, lower clamp of the static layer"),
    _t("static_max_probability", 0.97, 0.75, 0.999, "p, upper clamp of the static layer"),
    _t("static_free_threshold", 0.12, 0.001, 0.499, "p below which a cell counts as seen free; > static_min_probability"),
    _t("static_neighbourhood_cells", 1, 0, 5, "cells; no dynamic evidence next to static structure; 0 = off"),
    _t("structure_by_segment", True, None, None, "echoes judged with their scan segment (structure / mover)"),
    _t("isolated_echoes_static", True, None, None, "isolated echoes (alone, or a grazing line) static unless their cell is dynamic"),
    _t("clear_between_beams", True, None, None, "a dynamic cell between two beams that pass it is seen free"),
    _t("dropout_hold_s", 0.5, 0.0, 10.0, "s a no-return beam stops at static structure seen this recently"),
    _t("dynamic_hit_probability", 0.8, 0.001, 0.999, "p of a dynamic hit"),
    _t("dynamic_free_factor", 0.2, 0.0, 0.999, "factor on p_d when seen free"),
    _t("dynamic_decay_time_s", 2.0, 0.01, 60.0, "s, decay time constant while not observed"),
    _t("dynamic_keep_threshold", 0.1, 0.001, 0.999, "p_d above which a cell keeps taking dynamic evidence"),
    _t("dynamic_min_probability", 0.01, 0.0001, 0.099, "p_d below which it is dropped"),
]

BINARY_GRID_CONVERSION = [
    _t("occupied_probability", 0.8, 0.501, 0.999, "p per map for a 100"),
    _t("free_probability", 0.05, 0.001, 0.499, "p per map for a 0"),
    _t("min_probability", 0.02, 0.001, 0.499, "p, lower clamp; <= free_probability"),
    _t("max_probability", 0.98, 0.501, 0.999, "p, upper clamp; >= occupied_probability"),
    _t("spatial_sigma_m", 0.0625, 0.0, 1.0, "m, std of the spatial spread (pose and sensor uncertainty)"),
]

OCCUPANCY_PREDICTION = [
    _t("update_period_s", 0.2, 0.0, 10.0, "s of grid time between updates; 0 = every grid"),
    _t("display_horizon_s", 5.0, 0.0, 60.0, "s; predicted_grid shows the horizon nearest to this"),
    _t("update_on_v2x", True, None, None, "a V2X list with news updates the occupancy outputs at once"),
    _t("seed_probability", 0.4, 0.01, 1.0, "p; dynamic cells at or above it form objects"),
    _t("min_cells", 2, 1, 10000, "cells; smaller clusters are noise"),
    _t("connectivity", 8, 4, 8, "4 or 8 neighbours"),
    _t("max_gap_cells", 2, 0, 10, "cells; seed cells this far apart still form one object"),
    _t("object_radius_m", 0.25, 0.0, 2.0, "m; round objects are completed as a disc of this radius; 0 = as seen"),
    _t("max_fit_extent", 2.0, 1.0, 10.0, "only clusters within this times object_radius_m are completed"),
    _t("min_fit_cells", 6, 3, 10000, "cells; smaller clusters are not completed"),
    _t("max_fit_rms_m", 0.04, 0.0, 1.0, "m; a worse circle fit leaves the cluster as seen"),
    _t("white_acceleration_psd_m2ps3", 0.0005, 0.0, 100.0, "m^2/s^3 per axis, the tracker's process noise"),
    _t("initial_velocity_std_mps", 1.0, 0.001, 100.0, "m/s, prior std of a new track's velocity"),
    _t("measurement_std_m", 0.03, 0.001, 10.0, "m per axis, centroid noise"),
    _t("footprint_covariance_weight", 0.1, 0.0, 10.0, "weight of the cluster's covariance in the measurement's"),
    _t("gate_chi2", 9.21, 0.1, 1000.0, "squared Mahalanobis gate (chi^2, 2 dof)"),
    _t("confirm_hits", 3, 1, 100, "detections before a track is confirmed"),
    _t("max_misses", 5, 0, 1000, "misses before a confirmed track is deleted"),
    _t("max_tentative_misses", 1, 0, 100, "misses before a tentative track is deleted"),
    _t("max_position_std_m", 1.0, 0.01, 100.0, "m; tracks with a larger position std are deleted"),
    _t("max_init_speed_mps", 15.0, 0.0, 100.0, "m/s, two-point initialisation radius rate; 0 = off"),
    _t("reacquire_distance_m", 0.3, 0.0, 10.0, "m; a missed track takes a detection this near its path; 0 = off"),
    _t("max_reacquire_acceleration_mps2", 5.0, 0.0, 100.0, "m/s^2 a reacquisition may imply"),
    _t("fragment_gap_cells", 3, -1, 100, "cells; no birth this near an associated footprint; -1 = off"),
    _t("min_birth_cells", 3, 1, 10000, "cells; smaller detections start no track"),
    _t("steady_window_max_s", 10.0, 0.1, 600.0, "s, longest window of the steady-velocity fit"),
    _t("steady_window_min_s", 2.0, 0.1, 600.0, "s, shortest window of the steady-velocity fit"),
    _t("steady_residual_sigmas", 2.0, 0.1, 100.0, "measurement stds the detections may lie off the line"),
    _t("coast_merge_distance_m", 0.5, 0.0, 10.0, "m; a coasting track this near a seen one is deleted; 0 = off"),
    _t("stop_and_go_prior_s", 2.0, 0.0, 600.0, "s of walking and standing added to a stopping track's record"),
    _t("prediction_acceleration_psd_m2ps3", 0.00001, 0.0, 100.0, "m^2/s^3, white-acceleration noise of the prediction"),
    _t("blocked_static_probability", 0.75, 0.0, 1.0, "p; static cells this likely take no dynamic occupancy"),
    _t("min_speed_mps", 0.03, 0.0, 10.0, "m/s; slower objects are predicted to stand"),
    _t("standing_speed_sigmas", 2.0, 0.0, 100.0, "objects within this many speed stds of 0 stand"),
    _t("kernel_radius_sigmas", 3.0, 0.5, 10.0, "the Gaussian is cut at this many stds"),
    _t("min_cell_probability", 0.005, 0.0, 0.1, "p below which a predicted cell is dropped"),
    _t("paper_speed_mps", 0.1, 0.0, 50.0, "m/s, mode paper_exact: the known speed"),
    _t("paper_heading_deg", 90.0, -360.0, 360.0, "deg, mode paper_exact: the known heading"),
    _t("paper_spread_growth_mps", 0.005, 0.0, 10.0, "m/s, mode paper_exact: spread growth"),
    _t("v2x_max_age_s", 1.0, 0.0, 60.0, "s; V2X objects whose measurement is older are dropped"),
    _t("v2x_gate_chi2", 13.8, 0.1, 1000.0, "squared Mahalanobis gate lidar track <-> V2X object"),
    _t("v2x_association_std_m", 0.2, 0.0, 10.0, "m per axis, added to both covariances in the association"),
    _t("v2x_acceleration_psd_m2ps3", 0.5, 0.0, 100.0, "m^2/s^3 added while an object is moved to the grid stamp"),
    _t("v2x_min_position_std_m", 0.05, 0.0, 10.0, "m; floor of a reported position std"),
    _t("v2x_footprint_probability", 0.9, 0.0, 1.0, "p of a V2X-only footprint's cells"),
    _t("v2x_pedestrian_size_m", 0.5, 0.01, 10.0, "m, footprint of a V2X pedestrian without dimensions"),
]

#: cfg name -> (nodelet, tunables)
CONFIGS = {
    "DynamicGrid": ("DynamicGridNodelet", DYNAMIC_GRID),
    "BinaryGridConversion": ("BinaryGridConversionNodelet", BINARY_GRID_CONVERSION),
    "OccupancyPrediction": ("OccupancyPredictionNodelet", OCCUPANCY_PREDICTION),
}


def add_to(gen, tunables):
    """Adds ``tunables`` to a dynamic_reconfigure ParameterGenerator (level 0 for all)."""
    types = {"double": "double_t", "int": "int_t", "bool": "bool_t"}
    import dynamic_reconfigure.parameter_generator_catkin as pg
    for t in tunables:
        kind = getattr(pg, types[t.type])
        if t.type == "bool":
            gen.add(t.name, kind, 0, t.description, t.default)
        else:
            gen.add(t.name, kind, 0, t.description, t.default, t.min, t.max)


def markdown_table(tunables):
    rows = ["| name | type | default | range | meaning |", "|---|---|---|---|---|"]
    for t in tunables:
        rng = "-" if t.type == "bool" else "%s .. %s" % (_fmt(t.min), _fmt(t.max))
        rows.append("| `%s` | %s | %s | %s | %s |" % (t.name, t.type, _fmt(t.default), rng, t.description))
    return "\n".join(rows)


def _fmt(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) and ("e" in repr(v)) else str(v)


BEGIN = "<!-- tunables:%s -->"  # the table up to END is generated: tools/tunables-table --write
END = "<!-- /tunables -->"


def update_readme(text):
    """``text`` with every tunables section regenerated from the tables above."""
    for cfg, (_, tunables) in CONFIGS.items():
        begin = BEGIN % cfg
        i = text.index(begin) + len(begin)
        j = text.index(END, i)
        text = text[:i] + "\n" + markdown_table(tunables) + "\n" + text[j:]
    return text
