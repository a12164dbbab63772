"""Mission bags: rosbag2 bags in MCAP storage, written without rclpy (the ROS part is ros/recorder.py)."""
