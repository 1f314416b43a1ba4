"""dtwm_msg_adapters: the only place ROS message layouts are known (pure functions, no rclpy)."""
