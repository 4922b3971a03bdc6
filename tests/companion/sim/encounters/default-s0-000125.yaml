# encounter 125 of seed 0, class standard; replay: swerve demo <this file>
version: 1
name: default-s0-000125
description: 'Encounter 125 of seed 0 drawn from encounter model ''default'' (version 1): class standard,
  1 intruders, 3 legs.'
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
  yaw_deg: 131.19248158741922
- north_m: -1143.6825250755512
  east_m: 1306.7639734698878
  yaw_deg: null
- north_m: -1930.8154066815582
  east_m: 2062.3636084763
  yaw_deg: null
- north_m: -919.5996676239113
  east_m: 2805.0470748094276
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 37.706681436393545
  start:
    north_m: -1685.3962027546916
    east_m: -286.80020675026435
    alt_m: 106.77850113262286
  velocity:
    north_m_s: 9.603690407477059
    east_m_s: 36.89740192652341
    up_m_s: 0.0
sensing:
  range_m: 1363.9609782026787
  adsb_rate_hz: 2.5523238591975104
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 322.1
separation_band_m: 30.0
