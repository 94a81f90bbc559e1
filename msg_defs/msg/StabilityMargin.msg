# Margin of the live reference to the usable-domain boundary.
std_msgs/Header header
geometry_msgs/Point reference      # m, reference in force (x_r, y_r)
float64 margin                     # m, signed distance to the boundary: positive inside
bool inside                        # margin > 0
BoundaryKind nearest_kind          # kind of the nearest boundary
geometry_msgs/Point nearest_point  # m, nearest point of the boundary
string domain_id                   # domain the margin was computed on
