"""Scenario runs without rclpy, below the nodes: scenario files, the verdict tally and summary, the figure of a run."""
