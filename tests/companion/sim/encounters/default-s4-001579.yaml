# encounter 1579 of seed 4, class standard; replay: swerve demo <this file>
version: 1
name: default-s4-001579
description: 'Encounter 1579 of seed 4 drawn from encounter model ''default'' (version 1): class standard,
  3 intruders, 3 legs.'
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
  yaw_deg: 0.6186690213699598
- north_m: 1703.1316941934156
  east_m: 18.390809578828136
  yaw_deg: null
- north_m: 2891.2404383709604
  east_m: -304.29778161138495
  yaw_deg: null
- north_m: 4042.721140097252
  east_m: -1808.4748652257422
  yaw_deg: null
no_fly_zones:
- circle:
    north_m: 2575.8592239647955
    east_m: 20.23291799495027
    radius_m: 140.76803133460984
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 0.994321659092364
  start:
    north_m: 1211.3137436369475
    east_m: 1381.010928387431
    alt_m: 110.99396067082927
  velocity:
    north_m_s: 9.522367867076746
    east_m_s: -17.037693444965928
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 0.0
  start:
    north_m: 2090.8190360254916
    east_m: 2377.5866753471687
    alt_m: 109.09413531063066
  velocity:
    north_m_s: -2.658022874442548
    east_m_s: -29.0533228467399
    up_m_s: 0.0
- icao: 14680066
  callsign: ENC03
  appear_s: 80.00841279288845
  start:
    north_m: 2244.027379372108
    east_m: -3119.224826691747
    alt_m: 108.89847559051762
  velocity:
    north_m_s: 14.358274261834762
    east_m_s: 38.389299752335724
    up_m_s: 0.0
sensing:
  range_m: 1330.833623642337
  adsb_rate_hz: 1.8508814525283364
  position_noise_m: 10.779735132784733
  velocity_noise_m_s: 0.49859292803840444
  latency_s: 0.30240991001380746
  dropout_prob: 0.0023796777240640333
  seed: 309523636
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 374.7
separation_band_m: 30.0
