# A short run for tests and smoke checks: chase 25 m out on the docking axis, target still, oracle guidance.
name: short_oracle
seed: 3
guidance_mode: oracle
target:
  tumble_rate_deg_h: 0.0
chase:
  initial_position_m: [-25.0, 0.0, 0.0]
  initial_position_sigma_m: [0.5, 0.5, 0.5]
  initial_velocity_sigma_mps: [0.005, 0.005, 0.005]
run:
  time_limit_s: 200.0
