"""dtwm_bags: EgoTouch episodes to rosbag2 bags, bag reading and replay scheduling."""
