# encounter 26 of seed 11, class dense; replay: swerve demo <this file>
version: 1
name: tiny-s11-000026
description: 'Encounter 26 of seed 11 drawn from encounter model ''tiny'' (version 1): class dense, 3
  intruders, 1 legs.'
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
  yaw_deg: -112.3402176373437
- north_m: -237.86248000598673
  east_m: -578.8110659821689
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 4.394836122596093
  start:
    north_m: 232.41554346742842
    east_m: -157.01632957545348
    alt_m: 139.8505940024054
  velocity:
    north_m_s: -27.79535402780269
    east_m_s: -15.616244587134975
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 0.0
  start:
    north_m: -501.5127444648642
    east_m: -729.3346058917651
    alt_m: 132.00257174332205
  velocity:
    north_m_s: 28.45591012653982
    east_m_s: 30.33865593943921
    up_m_s: 0.0
- icao: 14680066
  callsign: ENC03
  appear_s: 0.0
  start:
    north_m: -15.781835619978523
    east_m: -512.2066153491969
    alt_m: 126.38099273913907
  velocity:
    north_m_s: -7.391450287978536
    east_m_s: 24.7151288572779
    up_m_s: 0.0
sensing:
  range_m: 1347.6327111809114
  adsb_rate_hz: 2.741016862457937
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 42.6
separation_band_m: 30.0
