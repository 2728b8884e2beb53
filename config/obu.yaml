# Vehicle onboard unit (OBU), project issue 7. One section per node; launch/obu.launch loads
# this file into the launch namespace, so each section becomes that node's private parameters.
# Datums, station id, CAN source and detector model are launch arguments (see obu.launch).

geo_nav_transform:
  local_frame: enu              # name of the local ENU frame about the vehicle's datum
  base_frame: base_link         # vehicle body frame (REP-103: x forward, y left, z up)
  antenna_offset_m: [0.0, 0.0, 1.5]  # GNSS antenna position in base_frame [m]
  zero_altitude: false          # true: publish z = 0 (planar use)
  min_course_speed_mps: 1.0     # below this speed [m/s] the course over ground is not a heading
  nav_odom_timeout_s: 0.5       # nav_odom older than this [s] (vs. the fix) is not used
  unknown_position_std_m: 5.0   # position std [m] for fixes with COVARIANCE_TYPE_UNKNOWN
  course_heading_std_rad: 0.1   # heading std [rad] of a course-over-ground heading

global_frame:
  global_frame: map             # the shared global frame (ENU about the shared datum)
  publish_tf: true              # broadcast global_frame -> local_frame -> base_frame

ars408_radar:
  frame_id: radar               # radar frame (x forward = DistLong, y left = DistLat)
  base_frame: base_link         # frame the ego odometry's twist is expressed in
  bitrate: 500000               # CAN bitrate [bit/s]; 0 = leave the interface's setting
  sensor_id: 0                  # RadarCfg_SensorID 0..7 (CAN ids offset by 0x10 * id)
  expect_quality: true          # wait for 0x60C frames before publishing a cycle
  expect_extended: true         # wait for 0x60D frames before publishing a cycle
  cycle_timeout_s: 0.2          # publish an incomplete cycle after this silence [s]
  ego_timeout_s: 0.5            # max |cycle stamp - odom stamp| [s] for ego compensation
  replay_rate: 1.0              # log replay speed factor; 0 = as fast as possible
  replay_start_time_s: 0.0      # ROS time [s] of the log's first frame; 0 = when replay starts
  publish_mount_tf: true        # publish base_frame -> frame_id from the two keys below
  mount_xyz_m: [3.6, 0.0, 0.5]  # radar position in base_frame [m]
  mount_rpy_deg: [0.0, 0.0, 0.0]  # radar roll, pitch, yaw in base_frame [deg]

camera_detector:
  target_frame: map             # frame of the published camera objects (the global frame)
  base_frame: base_link         # parent of the camera mount tf
  optical_frame: camera_color_optical_frame  # the images' frame_id
  publish_mount_tf: true        # publish base_frame -> optical_frame (off with a RealSense driver)
  mount_xyz_m: [1.8, 0.0, 1.3]  # camera position in base_frame [m]
  mount_rpy_deg: [0.0, 0.0, 0.0]  # camera body roll, pitch, yaw in base_frame [deg]
  input_size: 640               # YOLOv5 network input size [px]
  conf_threshold: 0.25          # YOLOv5 minimum score (objectness * class) [0..1]
  iou_threshold: 0.45           # NMS overlap threshold (IoU) [0..1]
  score_threshold: 0.5          # HOG minimum score (sigmoid of the SVM margin) [0..1]
  hog_upscale: 1.0              # HOG image upscale factor (> 1 finds smaller people, slower)
  depth_scale_m: 0.001          # 16UC1 depth unit [m] (RealSense: millimetres)
  box_shrink: 0.5               # fraction of a box (around its centre) used for the median depth
  max_depth_m: 40.0             # depths beyond this [m] are ignored
  sync_tolerance_s: 0.05        # max |colour stamp - depth stamp| [s]
  sync_wait_s: 0.2              # wait up to this long (wall) [s] for the depth of an image
  tf_timeout_s: 0.3             # wait at most this long [s] for the camera's tf
  depth_std_coeff_per_m: 0.01   # depth std = coeff * Z^2 [1/m]
  pixel_std_px: 5.0             # box centre std [px] (lateral position uncertainty)

obu:
  global_frame: map             # frame of the sent object list
  check_period_s: 0.02          # how often the send rules are evaluated [s] (<= min_interval_s)
  check_on_new_data: true       # also evaluate them the moment radar, camera or lidar tracks deliver
  min_interval_s: 0.1           # T_GenCamMin [s]
  max_interval_s: 1.0           # T_GenCamMax [s]
  distance_threshold_m: 4.0     # send after this ego travel [m]
  heading_threshold_deg: 4.0    # send after this change of the velocity heading [deg]
  speed_threshold_mps: 0.5      # send after this change of the speed (|v|, all components) [m/s]
  heading_min_speed_mps: 0.5    # below this speed [m/s] the heading is not compared
  n_gen: 3                      # N_GenCam: timer sends before T_GenCam returns to the maximum
  pedestrian_max_unsent_s: 0.5  # CPM: send all pedestrians when one is unsent this long [s]
  send_on_vru_update: false     # also send when a pedestrian was measured again since its last send
                                # (at most every min_interval_s; not an ETSI rule)
  vru_max_size_m: 2.0           # lidar-only objects (tracks: no class) no larger than this [m], or of unknown
                                # size, count as pedestrians for the rule above (class stays unknown); 0 = off
  lidar_centroid_bias_std_m: 0.15  # added to lidar tracks' position std per axis [m]: the near-side arc's
                                # centroid sits toward the sensor (other vehicles see the other side)
  max_object_age_s: 0.5         # a section's objects older than this [s] are not sent
  fusion_gate_m: 1.5            # camera-radar and lidar-radar/camera association distance [m]
  min_existence: 0.0            # drop radar objects below this existence probability [0..1]
  lidar_include_coasting: false  # also send COASTING lidar tracks (TENTATIVE ones: never)
  tf_timeout_s: 0.3             # wait at most this long [s] for the radar's / lidar grid's tf
  ego_timeout_s: 1.0            # send nothing if global_odom is older than this [s]
  extrapolate_ego: true         # extrapolate the ego position to the check time (constant v)
