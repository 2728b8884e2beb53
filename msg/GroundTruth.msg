# Ground truth of a simulated scene at one instant, published by scenario_node on
# "ground_truth" right after the scan simulated at the same instant.
# header.stamp: equal to the scan's header.stamp (simulated time, /clock).
# header.frame_id: the map frame (scenario_node's ~map_frame, default "map").
Header header

# Every pedestrian of the scenario, also those outside the lidar's field of view or occluded,
# in the order of the scenario file.
PedestrianState[] pedestrians
