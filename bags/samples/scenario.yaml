# Sample-bag scenario (a shortened copy of config/demo_scenario.yaml): an accepted request inside,
# one near the boundary, one outside (OUTSIDE_STABLE_DOMAIN), then NaN, wrong-frame and stale requests,
# and back to the centre. Times are simulated seconds (the player divides them by time_scale).
name: sample
rate_hz: 2.0
frame: cdpr_base
segments:
  - hold: {duration: 10}                                 # 2 s wall at x5: the recorder subscribes to every topic
  - step: {to: [0.05, 0.0], label: inside}                 # accepted
  - hold: {duration: 8}
  - step: {to: [0.10, 0.0], label: near the boundary}      # accepted, small margin
  - hold: {duration: 8}
  - step: {to: [0.20, 0.0], label: outside}                # OUTSIDE_STABLE_DOMAIN
  - hold: {duration: 2}
  - step: {to: [.nan, 0.0], label: not finite}             # NOT_FINITE
  - step: {to: [0.05, 0.0], frame: world, label: wrong frame}   # WRONG_FRAME
  - step: {to: [0.05, 0.0], stale: true, label: stale stamp}    # STALE_STAMP
  - hold: {duration: 2}
  - step: {to: [0.0, 0.0], label: back to the centre}      # accepted
  - hold: {duration: 4}
