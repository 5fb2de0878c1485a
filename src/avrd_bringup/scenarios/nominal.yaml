# The default docking: Phase 3 ("new" system), chase about 300 m out at a random position (INIPAR's
# ESTATE and P), target tumbling about pitch at 1000 deg/h. Every key is optional; see README "Scenario".
name: nominal
seed: 1
profile: phase3
guidance_mode: paper
target:
  initial_ypr_deg: [180.0, 0.0, 0.0]   # docking face toward the chase
  tumble_axis: pitch
  tumble_rate_deg_h: 1000.0
chase:
  initial_position_m: [-300.0, 0.0, 0.0]
  initial_position_sigma_m: [20.0, 19.05, 19.05]
run:
  time_limit_s: 600.0
