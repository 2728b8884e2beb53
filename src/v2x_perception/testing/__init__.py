"""Test scaffolding (import rospy only where needed): the rostest runner and waits, the harness of
stations on their own ROS masters (:mod:`.multimaster`) with its probe and synthetic OBU nodes,
a seeded lossy UDP relay (:mod:`.lossy_relay`), raw grids, codec cases, rviz screenshots, CAN
logs for the radar (:mod:`.can_log`), PointCloud2 messages of simulated clouds (:mod:`.harness`)."""
