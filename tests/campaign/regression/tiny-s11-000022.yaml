# encounter 22 of seed 11, class standard; replay: swerve demo <this file>
version: 1
name: tiny-s11-000022
description: 'Encounter 22 of seed 11 drawn from encounter model ''tiny'' (version 1): class standard,
  1 intruders, 2 legs.'
origin:
  lat_deg: -19.87
  lon_deg: -43.96
  alt_amsl_m: 850.0
aircraft:
  model: J3Cub
  airspeed_m_s: 23.0
  min_turn_radius_m: 100.0
  safe_radius_m: 50.0
altitude_m: 120.0
mission:
- north_m: 0.0
  east_m: 0.0
  yaw_deg: -75.06998192226361
- north_m: 137.7446418784647
  east_m: -516.5930755146068
  yaw_deg: null
- north_m: -206.96863385930388
  east_m: -919.9057960728833
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 14.230232207385097
  start:
    north_m: 107.98023916697444
    east_m: -443.7001851009366
    alt_m: 103.72710043871234
  velocity:
    north_m_s: -4.9065427936897885
    east_m_s: -15.292052206117251
    up_m_s: 0.0
sensing:
  range_m: 1702.73659573257
  adsb_rate_hz: 4.18369131281513
wind:
  north_m_s: -2.038166977902708
  east_m_s: 2.406802601071477
duration_s: 65.1
separation_band_m: 30.0
