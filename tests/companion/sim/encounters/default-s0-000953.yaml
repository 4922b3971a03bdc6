# encounter 953 of seed 0, class standard; replay: swerve demo <this file>
version: 1
name: default-s0-000953
description: 'Encounter 953 of seed 0 drawn from encounter model ''default'' (version 1): class standard,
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
  yaw_deg: 178.16099930850567
- north_m: -1541.1805425815742
  east_m: 49.4836753660792
  yaw_deg: null
- north_m: -3035.8851774823506
  east_m: -626.7877227698735
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 78.72465410376665
  start:
    north_m: -1887.319325041484
    east_m: 58.743064368529474
    alt_m: 125.50126171487175
  velocity:
    north_m_s: -16.806084203684303
    east_m_s: -14.651638912474027
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 0.0
  start:
    north_m: 81.54814455815563
    east_m: -2428.000908093543
    alt_m: 134.9814134957143
  velocity:
    north_m_s: -23.8986583156275
    east_m_s: 37.6073663398363
    up_m_s: 0.0
sensing:
  range_m: 1569.672817276522
  adsb_rate_hz: 3.224705477991539
wind:
  north_m_s: -1.1784827591986324
  east_m_s: -3.655940833923816
duration_s: 267.5
separation_band_m: 30.0
