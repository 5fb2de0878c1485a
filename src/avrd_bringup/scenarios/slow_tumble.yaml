# A gentle case: target tumbling about pitch at 100 deg/h, chase 50 m out on the docking axis.
name: slow_tumble
seed: 1
target:
  tumble_axis: pitch
  tumble_rate_deg_h: 100.0
chase:
  initial_position_m: [-50.0, 0.0, 0.0]
  initial_position_sigma_m: [1.0, 1.0, 1.0]
  initial_velocity_sigma_mps: [0.01, 0.01, 0.01]
run:
  time_limit_s: 400.0
