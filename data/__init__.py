"""dtwm_data: the EgoTouch corpus as DTWM eats it (reader, channels, skeletons, clips, splits,
synthetic corpus, contact statistics). Pure numpy/OpenCV; no rclpy, no torch."""
