# encounter 25 of seed 11, class standard; replay: swerve demo <this file>
version: 1
name: tiny-s11-000025
description: 'Encounter 25 of seed 11 drawn from encounter model ''tiny'' (version 1): class standard,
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
  yaw_deg: -122.92975941812963
- north_m: -278.58642786900214
  east_m: -430.13900924211447
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 0.0
  start:
    north_m: -592.3501140948476
    east_m: -380.4923172292383
    alt_m: 119.26239071621333
  velocity:
    north_m_s: 26.603408712696197
    east_m_s: 5.689285820208489
    up_m_s: 0.0
sensing:
  range_m: 1535.4881145317904
  adsb_rate_hz: 2.100734312899488
  position_noise_m: 11.761408163004164
  velocity_noise_m_s: 0.5080803073984048
  latency_s: 0.27008558938049404
  dropout_prob: 0.13211356505439295
  seed: 1026804499
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 36.7
separation_band_m: 30.0
