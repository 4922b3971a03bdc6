# encounter 35 of seed 11, class standard; replay: swerve demo <this file>
version: 1
name: tiny-s11-000035
description: 'Encounter 35 of seed 11 drawn from encounter model ''tiny'' (version 1): class standard,
  1 intruders, 1 legs.'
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
  yaw_deg: -84.846112818089
- north_m: 50.551652330638774
  east_m: -560.466308993198
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 0.0
  start:
    north_m: -170.97996603669543
    east_m: -24.889826851073792
    alt_m: 132.28936057143488
  velocity:
    north_m_s: 15.94032455537861
    east_m_s: -23.45575753988031
    up_m_s: 0.0
sensing:
  range_m: 1274.9645011598934
  adsb_rate_hz: 1.9252479860786162
wind:
  north_m_s: 0.10413621369166579
  east_m_s: 0.15764263527573646
duration_s: 39.4
separation_band_m: 30.0
