# A tiny encounter model for the campaign tests: short one- or two-leg missions, one intruder
# (two or three in its dense class), so a kinematic encounter takes a fraction of a second.
version: 1
name: tiny
description: >-
  Test model: short one- or two-leg missions, one intruder (two or three in the dense
  class), so an encounter takes a fraction of a second in the kinematic loop.
origin: {lat_deg: -19.87, lon_deg: -43.96, alt_amsl_m: 850}
aircraft: {model: J3Cub, airspeed_m_s: 23, min_turn_radius_m: 100, safe_radius_m: 50}
altitude_m: 120
separation_band_m: 30
mission:
  legs: {min: 1, max: 2}
  leg_length_m: {min: 500, max: 700}
  turn_deg: {min: 0, max: 100}        # magnitude; left or right at random
  duration_factor: 1.2
  duration_margin_s: 10
traffic:
  count: {min: 1, max: 1}
  dense: {probability: 0.1, count: {min: 2, max: 3}}
  clear: {probability: 0.2, miss_distance_m: {min: 150, max: 600}}
  speed_m_s: {min: 15, max: 45}
  approach_deg: {min: -180, max: 180} # intruder course - ownship course at the closest approach
  miss_distance_m: {min: 0, max: 45}  # R_safe is 50
  cpa_start_s: 10
  cpa_end_margin_s: 5                 # ... nor in the last 5 s of the nominal flight
  vertical_offset_m: {min: -20, max: 20}
  lead_time_s: {min: 10, max: 30}
  min_relative_speed_m_s: 5           # no formation flight: slower closure is redrawn
sensing:
  range_m: {min: 1000, max: 2000}
  adsb_rate_hz: {min: 1, max: 5}
  imperfect_probability: 0.3
  position_noise_m: {min: 2, max: 15}
  velocity_noise_m_s: {min: 0.2, max: 1.5}
  latency_s: {min: 0, max: 0.5}
  dropout_prob: {min: 0, max: 0.15}
wind:
  probability: 0.5
  speed_m_s: {min: 0, max: 6}
zones:
  probability: 0.25
  count: {min: 1, max: 2}
  radius_m: {min: 40, max: 80}
  polygon_probability: 0.5
  clearance_m: {min: 20, max: 200}    # zone edge to the nominal path
  waypoint_clearance_m: 200           # zone edge to every waypoint (2 x the turn radius)
