# DynamicGridNodelet parameters (private namespace). Defaults as in the code; units in the names.
# Grid geometry
grid_frame: map              # frame of the grid; the laser pose is looked up in it
resolution_m: 0.05           # cell edge [m] (the paper: 0.05)
width_m: 40.0                # grid extent along x [m]
height_m: 40.0               # grid extent along y [m]
origin_x_m: -20.0            # lower-left corner in grid_frame [m] (fixed grid)
origin_y_m: -20.0
rolling_window: false        # true: the grid follows the sensor (origin ignored)
rolling_window_shift_m: 1.0  # re-centre when the sensor is this far from the centre [m]
tf_timeout_s: 0.1            # wall-clock wait for the laser pose at the scan stamp [s]; then the scan is dropped
tf_tolerance_s: 0.01         # the latest transform is used if it is this close to the scan stamp [s]
publish_period_s: 0.0        # 0 = publish after every scan; else at most every this [s] (scan time)
full_grid_period_s: 0.0      # 0 = every publish is a full grid; else full (latched) every this [s] and on a
                             # geometry change, map_msgs/OccupancyGridUpdate on <layer>_updates in between
# Inverse sensor model
no_return_clear_range_m: 20.0  # no-return beams (inf, >= range_max) clear up to this [m]; 0 = off (paper)
max_hit_range_m: 0.0           # echoes beyond this count as no return [m]; 0 = range_max
zero_range_is_no_return: false # true for drivers that send 0 for "no echo" (several SICK/Hokuyo drivers): 0 clears
                               # like REP 117's +inf; false: 0 is below range_min, ignored
# Static layer (log-odds, clamped)
static_hit_probability: 0.7        # hit on a cell not known to be free (mapping unknown structure)
static_miss_probability: 0.4       # beam passes through
static_slow_hit_probability: 0.505 # hit on a known-free cell: slow long-term learning (standing objects)
static_min_probability: 0.03       # clamp; must be < 0.1 so free cells reach the free band
static_max_probability: 0.97       # clamp; must be >= 0.75 so walls reach band 100
static_free_threshold: 0.12        # a hit is dynamic only where the static layer is below this (seen free)
static_neighbourhood_cells: 1      # ... and no cell within this many cells has P_s > 0.5 (wall flicker); 0 = off
structure_by_segment: true         # echoes judged with their scan segment (>= 3 consecutive echoes): >= 1 m and mostly not
                                   # motion -> static hits (kerbs, walls while driving); shorter, mostly motion -> dynamic
isolated_echoes_static: true       # isolated echoes (alone in their segment, or a line of echoes far apart: a kerb seen at
                                   # grazing incidence from afar) are static hits unless their cell is dynamic already
clear_between_beams: true          # a dynamic cell no beam crossed, between two beams whose echoes lie beyond it, is seen free
dropout_hold_s: 0.5                # s; a no-return beam stops at static structure only if it had an echo this recently
                                   # (near it): older, the object that stood there has gone; 0 = always stop
# Dynamic layer
dynamic_hit_probability: 0.8   # p_d <- 1 - (1 - p_d)(1 - this) on a dynamic hit
dynamic_free_factor: 0.2       # p_d <- p_d * this when the cell is seen free
dynamic_decay_time_s: 2.0      # p_d decays as exp(-t / this) while the cell is not observed [s]
dynamic_keep_threshold: 0.1    # cells with p_d above this keep taking dynamic evidence
dynamic_min_probability: 0.01  # below this p_d is dropped to 0
# Export
binary_occupied_threshold: 0.25  # binary_grid: 100 above this total probability (Gmapping's 25 %)
free_as_unknown: false           # export free (< 0.1) as -1, literally as Table 1; default 0
