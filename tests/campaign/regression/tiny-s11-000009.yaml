# encounter 9 of seed 11, class standard; replay: swerve demo <this file>
version: 1
name: tiny-s11-000009
description: 'Encounter 9 of seed 11 drawn from encounter model ''tiny'' (version 1): class standard,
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
  yaw_deg: 61.255623813100435
- north_m: 245.7804881812595
  east_m: 448.10296761603877
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 0.0
  start:
    north_m: -284.24583722861973
    east_m: 425.2032947065396
    alt_m: 129.74842074292266
  velocity:
    north_m_s: 30.637775779407363
    east_m_s: -9.878479329508409
    up_m_s: 0.0
sensing:
  range_m: 1240.4657841992719
  adsb_rate_hz: 2.5286534902735003
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 36.7
separation_band_m: 30.0
