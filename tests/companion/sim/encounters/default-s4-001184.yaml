# encounter 1184 of seed 4, class standard; replay: swerve demo <this file>
version: 1
name: default-s4-001184
description: 'Encounter 1184 of seed 4 drawn from encounter model ''default'' (version 1): class standard,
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
  yaw_deg: 90.38139463138111
- north_m: -6.590438614873905
  east_m: 990.04734058598
  yaw_deg: null
- north_m: 874.8024591299754
  east_m: 2518.70693897586
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 23.427092677951375
  start:
    north_m: 829.695835404172
    east_m: 572.7059457115727
    alt_m: 115.06970852722557
  velocity:
    north_m_s: -32.024401535469686
    east_m_s: 20.765912563411018
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 31.85123691797874
  start:
    north_m: 65.38424762122258
    east_m: -184.82031375679549
    alt_m: 134.00703387626817
  velocity:
    north_m_s: 8.87531685997717
    east_m_s: 36.00893178609585
    up_m_s: 0.0
sensing:
  range_m: 1703.526695507522
  adsb_rate_hz: 4.6097910380976295
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 239.6
separation_band_m: 30.0
