# Kind of boundary of the usable stability domain, in the reference plane (x_r, y_r).
uint8 NONE=0          # no boundary (e.g. domain not ready)
uint8 FOLD=1          # limit point (LP): a real eigenvalue crosses zero
uint8 HOPF=2          # Hopf point (H): a complex pair crosses the imaginary axis
uint8 BRANCH_POINT=3  # branch point (BP): symmetry-breaking bifurcation
uint8 TENSION=4       # a cable tension reaches the configured minimum
uint8 WORKSPACE=5     # edge of the winder triangle (workspace)

uint8 value
