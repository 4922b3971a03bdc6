# encounter 32 of seed 11, class dense; replay: swerve demo <this file>
version: 1
name: tiny-s11-000032
description: 'Encounter 32 of seed 11 drawn from encounter model ''tiny'' (version 1): class dense, 3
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
  yaw_deg: -171.93381977696401
- north_m: -692.788888749244
  east_m: -98.18128183823164
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 0.0
  start:
    north_m: -1192.542526543653
    east_m: -245.8371981062917
    alt_m: 127.69797271192526
  velocity:
    north_m_s: 31.41330905476955
    east_m_s: 9.837960248031019
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 0.0
  start:
    north_m: -315.40874913363086
    east_m: 295.433217927944
    alt_m: 120.26799345613257
  velocity:
    north_m_s: 3.4638543696689816
    east_m_s: -32.22682746462097
    up_m_s: 0.0
- icao: 14680066
  callsign: ENC03
  appear_s: 0.0
  start:
    north_m: -739.0372806040536
    east_m: -178.83956011208193
    alt_m: 113.51664936072594
  velocity:
    north_m_s: 34.04798398957191
    east_m_s: 10.934540770459433
    up_m_s: 0.0
sensing:
  range_m: 1072.5769473613973
  adsb_rate_hz: 3.3296284055470684
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 46.5
separation_band_m: 30.0
