# encounter 7 of seed 11, class standard; replay: swerve demo <this file>
version: 1
name: tiny-s11-000007
description: 'Encounter 7 of seed 11 drawn from encounter model ''tiny'' (version 1): class standard,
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
  yaw_deg: 18.553799711402732
- north_m: 533.7260243816546
  east_m: 179.13967092743053
  yaw_deg: null
- north_m: 1131.8028940702197
  east_m: 334.59228263152175
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 15.018957689224
  start:
    north_m: 970.3315480978904
    east_m: 115.65943459844532
    alt_m: 101.07700602527126
  velocity:
    north_m_s: -22.49675771047677
    east_m_s: 8.816417479044361
    up_m_s: 0.0
sensing:
  range_m: 1433.0249057871386
  adsb_rate_hz: 3.0069533290742396
  position_noise_m: 14.915248044150466
  velocity_noise_m_s: 0.8341721161782252
  latency_s: 0.099206559640999
  dropout_prob: 0.07720583727961726
  seed: 930042382
wind:
  north_m_s: 2.9464995628226553
  east_m_s: -3.8051990380201803
duration_s: 71.6
separation_band_m: 30.0
