# encounter 37 of seed 11, class standard; replay: swerve demo <this file>
version: 1
name: tiny-s11-000037
description: 'Encounter 37 of seed 11 drawn from encounter model ''tiny'' (version 1): class standard,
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
  yaw_deg: -144.62472958063015
- north_m: -505.5163490945814
  east_m: -358.9234896891324
  yaw_deg: null
- north_m: -394.4906075752958
  east_m: -974.0123749472236
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 16.74081547359458
  start:
    north_m: 263.4469502610287
    east_m: -578.8404959586902
    alt_m: 132.39742535086953
  velocity:
    north_m_s: -40.8038517820778
    east_m_s: 1.490114291532614
    up_m_s: 0.0
sensing:
  range_m: 1100.840589689909
  adsb_rate_hz: 2.2930435652050245
  position_noise_m: 3.2021057776336046
  velocity_noise_m_s: 0.6550797157106467
  latency_s: 0.3781334924306488
  dropout_prob: 0.023590589882482343
  seed: 1989633544
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 74.2
separation_band_m: 30.0
