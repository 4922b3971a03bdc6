# Swerve's default encounter model (format version 1; see mission/encounter_model.py).
#
# Every intruder of the standard and dense classes is aimed at the nominal path: flown without
# avoidance (fly-by corners at the minimum turn radius, at airspeed) it passes under R_safe
# horizontally, inside the separation band vertically. Closest approaches are spread along the
# whole path, so with several intruders the conflicts overlap at times.
version: 1
name: default
description: >-
  1-4 intruders on collision courses with the nominal path (any approach angle, overtaking
  included, 15-45 m/s, unmitigated miss under R_safe), one- to three-leg missions with turns up
  to 100 deg, no-fly zones beside the path in a quarter of the encounters, sensing noise,
  latency and dropouts in 30 %, wind in half; a dense class (5 %) of 10-20 intruders and a
  clear class (10 %) whose intruders all pass wide (for the nuisance rate).
origin: {lat_deg: -19.87, lon_deg: -43.96, alt_amsl_m: 850}
aircraft: {model: J3Cub, airspeed_m_s: 23, min_turn_radius_m: 100, safe_radius_m: 50}
altitude_m: 120
separation_band_m: 30
mission:
  legs: {min: 1, max: 3}
  leg_length_m: {min: 900, max: 2000}
  turn_deg: {min: 0, max: 100}        # magnitude; left or right at random
  duration_factor: 1.5                # duration_s = 1.5 x nominal flight time + 60 s
  duration_margin_s: 60
traffic:
  count: {min: 1, max: 4}
  dense: {probability: 0.05, count: {min: 10, max: 20}}
  clear: {probability: 0.10, miss_distance_m: {min: 150, max: 600}}
  speed_m_s: {min: 15, max: 45}
  approach_deg: {min: -180, max: 180} # intruder course - ownship course at the closest approach
  miss_distance_m: {min: 0, max: 45}  # R_safe is 50
  cpa_start_s: 20                     # no closest approach in the first 20 s
  cpa_end_margin_s: 5                 # ... nor in the last 5 s of the nominal flight
  vertical_offset_m: {min: -20, max: 20}
  lead_time_s: {min: 20, max: 90}     # appears 20-90 s before its closest approach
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
  radius_m: {min: 60, max: 200}
  polygon_probability: 0.5
  clearance_m: {min: 20, max: 200}    # zone edge to the nominal path
  waypoint_clearance_m: 200           # zone edge to every waypoint (2 x the turn radius)
