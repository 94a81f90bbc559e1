"""Suite logic that needs no rclpy: scenarios, process supervision, plots and reports."""
