"""dtwm_ros: ROS 2 nodes of the Dexterous Tactile World Model and the ``dtwm`` command line.

Importing this package does not import rclpy; only the node modules do.
"""
