# Demo scenario of `cdpr-stability demo`: requests inside, near the boundary and outside the
# usable stability domain, plus deliberately bad requests. Times are simulated seconds (the
# player divides them by the plant's time_scale). For the default model the first
# instability along rays is at |q_r| ~ 0.12 m (PID: Hopf; PD: fold ~0.126 on +x, ~0.107 on -y).
name: demo
rate_hz: 2.0
frame: cdpr_base
segments:
  - hold: {duration: 2}
  - step: {to: [0.05, 0.0], label: inside}                 # accepted
  - hold: {duration: 15}
  - step: {to: [0.10, 0.0], label: near the boundary}      # accepted, small margin
  - hold: {duration: 15}
  - step: {to: [0.20, 0.0], label: outside}                # OUTSIDE_STABLE_DOMAIN
  - hold: {duration: 5}
  - step: {to: [.nan, 0.0], label: not finite}             # NOT_FINITE
  - step: {to: [0.05, 0.0], frame: world, label: wrong frame}   # WRONG_FRAME
  - step: {to: [0.05, 0.0], stale: true, label: stale stamp}    # STALE_STAMP
  - hold: {duration: 3}
  - step: {to: [0.06, 0.0], label: circle start}
  - hold: {duration: 10}
  - circle: {center: [0.0, 0.0], radius: 0.06, period: 60, duration: 60, label: circle}
  - step: {to: [0.0, 0.0], label: back to the centre}
  - hold: {duration: 10}
