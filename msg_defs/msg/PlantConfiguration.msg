# What the plant node simulates (published latched, transient local).
std_msgs/Header header
string controller             # "pd" or "pid"
float64 omega0                # rad/s
float64 damping_ratio         # xi, dimensionless
float64 mass                  # kg
float64 inertia               # kg m^2, winder inertia I
float64 radius                # m, winder radius R
float64 friction              # N/(m/s), viscous friction b
float64 mean_torque           # N m, constant winding torque C_moy
geometry_msgs/Point[3] winders  # m, positions A_1..A_3
bool unilateral_cables        # slack cables carry zero tension instead of pushing
float64 rate_hz               # state publication rate
float64 step_s                # integration step
string config_hash            # hash of the fields above that change the dynamics
