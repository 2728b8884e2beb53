# OccupancyPredictionNodelet parameters (private namespace). Defaults as in the code; units in the names.
# Band values of the input grids are read as the centre of their band (20 -> 0.15, 40 -> 0.3,
# 70 -> 0.575, 100 -> 0.875; 0 -> 0; -1 -> unknown).
use_static_layer: true        # combine with the static layer; false = the dynamic occupancy alone
static_grid_topic: static_grid  # topic of the static layer: the dynamic grid's static_grid, or prob_map
                              # (Gmapping's map converted); another geometry / frame is resampled via tf
use_v2x: true                 # subscribe rsu/objects (the RSU's V2XObjectList, any frame, via tf)
update_on_v2x: true           # a V2X list with news updates the occupancy outputs at once, at its stamp
tf_timeout_s: 0.05            # s (wall) to wait for a transform of a V2X list or of the static layer
update_period_s: 0.2          # s of grid time between updates (extraction, tracking, prediction); 0 = every grid
display_horizon_s: 5.0        # s; predicted_grid shows the horizon nearest to this
full_grid_period_s: 0.0       # s; > 0: predicted_grid and v2x_grid in full every this, as updates in between
                              # (dynamic_grid_updates and <static_grid_topic>_updates are read in any case)
# Object extraction (connected components of the dynamic layer)
seed_probability: 0.4         # p; dynamic cells at or above it form objects (0.4 = band 70 and up)
min_cells: 2                  # cells; smaller clusters are noise
connectivity: 8               # 4 or 8 neighbours
max_gap_cells: 2              # cells; seed cells this far apart still form one object (lidar arcs have gaps)
object_radius_m: 0.25         # m; round objects (pedestrians) are completed from their visible arc: a disc of this
                              # radius fitted to the cells is the object (centre and footprint); 0 = cells as seen
max_fit_extent: 2.0           # only clusters within this times object_radius_m of their centroid are completed
min_fit_cells: 6              # cells; smaller clusters are not completed
sensor_frame: base_link       # frame at the lidar (its origin, via tf at the grid's stamp): round objects are completed
                              # away from it; "" = unknown (the side from the fit alone)
max_fit_rms_m: 0.04           # m; a fit with a larger RMS distance of the cells from the circle, or whose other
                              # side fits nearly as well, is no arc: the cluster stays as seen
# Tracking (constant-velocity Kalman filter, global nearest neighbour association)
white_acceleration_psd_m2ps3: 0.0005 # m^2/s^3 per axis; smaller = smoother velocity, slower to follow speed changes
initial_velocity_std_mps: 1.0       # m/s, prior std of each velocity component of a new track
measurement_std_m: 0.03             # m per axis, centroid noise (plus the weighted cluster covariance)
footprint_covariance_weight: 0.1    # weight of the cluster's own covariance in the measurement covariance
gate_chi2: 9.21                     # squared Mahalanobis gate (chi^2, 2 dof, 99 %)
confirm_hits: 3                     # associated detections before a track is confirmed
max_misses: 5                       # consecutive misses before a confirmed track is deleted (one confirmed k updates
                                    # ago: after min(k, this))
max_tentative_misses: 1             # consecutive misses before a tentative track is deleted
max_position_std_m: 1.0             # m; tracks with a larger position std are deleted
max_init_speed_mps: 15.0            # m/s; a new track missed at its second update continues with a detection within
                                    # this speed times the time since (two-point initialisation); 0 = off
reacquire_distance_m: 0.3           # m; a missed confirmed track takes a free detection this near its path from
                                    # its last detection to its predicted position (stop-and-go); 0 = off
max_reacquire_acceleration_mps2: 5.0  # m/s^2; ... if the velocity change that implies is possible
fragment_gap_cells: 3               # cells; no track is born from a detection this near an associated object's
                                    # footprint (a fragment of it); -1 = off
min_birth_cells: 3                  # cells; smaller detections update tracks but start none
coast_merge_distance_m: 0.5         # m; a coasting track this near a confirmed track seen now is deleted; 0 = off
stop_and_go_prior_s: 2.0            # s of walking and of standing added to the record of a track seen to stop (its rates)
steady_window_max_s: 10.0           # s; steady velocity: a line fitted to the detections over the longest window
steady_window_min_s: 2.0            # s; ... halved down to this, on which they lie within
steady_residual_sigmas: 2.0         # ... this many measurement_std_m of it (and of its end)
# Prediction
mode: tracked                 # tracked (estimated velocity) or paper_exact (known speed and direction, the paper)
horizon_max_s: 30.0           # s, last horizon (the paper: 30)
horizon_step_s: 1.0           # s between horizons
prediction_acceleration_psd_m2ps3: 1.0e-5 # m^2/s^3; position variance grows by this * t^3 / 3 per axis
blocked_static_probability: 0.75 # static cells at or above are obstacles: no occupancy predicted on them, the
                              # object's mass there goes to its other cells; 0 = off
min_speed_mps: 0.03           # m/s; slower objects are predicted to stand still
standing_speed_sigmas: 2.0    # objects slower than this many speed std are predicted to stand still
paper_speed_mps: 0.1          # m/s, paper_exact: speed of every object (the paper's pedestrian)
paper_heading_deg: 90.0       # deg ccw from x, paper_exact: direction of every object (+Y)
paper_spread_growth_mps: 0.005  # m/s, paper_exact: isotropic spread std grows by this per second
kernel_radius_sigmas: 3.0     # Gaussian kernels cut at this many std (mass renormalised)
min_cell_probability: 0.005   # p; smaller object contributions are left out of the banded layers
free_as_unknown: false        # export free cells as -1 (literally Table 1)
# V2X objects (rsu/objects) in the tracks and the prediction
v2x_max_age_s: 1.0            # s; objects whose measurement is older at a grid update are dropped
v2x_gate_chi2: 13.8           # squared Mahalanobis gate of a lidar track and a V2X object (chi^2, 2 dof, 99.9 %)
v2x_association_std_m: 0.2    # m per axis, added to both in the association (lidar arcs sit toward the sensor)
v2x_acceleration_psd_m2ps3: 0.5  # m^2/s^3; position variance added while a report is moved to the grid stamp
v2x_min_position_std_m: 0.05  # m; floor of a reported position std per axis
v2x_footprint_probability: 0.9  # p of a V2X-only object's footprint cells (times its existence confidence)
v2x_pedestrian_size_m: 0.5    # m; footprint diameter of a pedestrian reported without dimensions
v2x_own_station_id: 0         # this vehicle's station id: RSU objects fused only from its own are echoes, dropped; 0 = none
