# One boundary curve of the usable domain in the reference plane (x_r, y_r), z unused.
geometry_msgs/Point[] vertices  # m
uint8[] kinds                   # BoundaryKind value of each vertex (same length as vertices)
bool closed                     # true if the last vertex connects back to the first
