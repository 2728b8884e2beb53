# Every live track of OccupancyPredictionNodelet at one update.
# header.stamp: the stamp of the dynamic_grid the update used (sim or sensor time).
# header.frame_id: the grid frame (the dynamic_grid's frame_id).
Header header

TrackedObject[] objects
