# encounter 15 of seed 0, class standard; replay: swerve demo <this file>
version: 1
name: default-s0-000015
description: 'Encounter 15 of seed 0 drawn from encounter model ''default'' (version 1): class standard,
  2 intruders, 2 legs.'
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
  yaw_deg: 43.927234722945286
- north_m: 1263.1203664908132
  east_m: 1216.6848376730095
  yaw_deg: null
- north_m: 3052.145965887338
  east_m: 2068.3226071853
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 13.348145712522268
  start:
    north_m: 3334.149378251735
    east_m: 4334.522103828729
    alt_m: 132.57783620318355
  velocity:
    north_m_s: -21.977891764213517
    east_m_s: -37.26297370928679
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 69.25392173610572
  start:
    north_m: 905.2107588413559
    east_m: 1419.2679017841135
    alt_m: 107.17215347762192
  velocity:
    north_m_s: 27.70910407950023
    east_m_s: 0.41954059262885335
    up_m_s: 0.0
sensing:
  range_m: 1749.1061965702506
  adsb_rate_hz: 1.483548145577307
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 303.6
separation_band_m: 30.0
