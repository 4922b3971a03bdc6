# encounter 369 of seed 3, class standard; replay: swerve demo <this file>
version: 1
name: default-s3-000369
description: 'Encounter 369 of seed 3 drawn from encounter model ''default'' (version 1): class standard,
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
  yaw_deg: 12.195572071356969
- north_m: 1384.6755552332706
  east_m: 299.26544107336446
  yaw_deg: null
- north_m: 2985.2856731786696
  east_m: 534.2946440301346
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 9.527139159067218
  start:
    north_m: 2921.4498332676267
    east_m: -1346.6686295199593
    alt_m: 122.13388606899622
  velocity:
    north_m_s: -28.00068297013281
    east_m_s: 30.086186730541762
    up_m_s: 0.0
sensing:
  range_m: 1508.1722063034504
  adsb_rate_hz: 4.492774014367786
  position_noise_m: 13.458353352349697
  velocity_noise_m_s: 0.537131774214954
  latency_s: 0.17934365477370262
  dropout_prob: 0.05605967898550585
  seed: 1805428545
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 257.9
separation_band_m: 30.0
