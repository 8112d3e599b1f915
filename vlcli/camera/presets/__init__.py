"""Camera presets shipped with vl (ROS camera_info YAML)."""
