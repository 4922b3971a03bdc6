# encounter 6 of seed 11, class standard; replay: swerve demo <this file>
version: 1
name: tiny-s11-000006
description: 'Encounter 6 of seed 11 drawn from encounter model ''tiny'' (version 1): class standard,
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
  yaw_deg: -88.02617792521626
- north_m: 21.137561241672728
  east_m: -613.3348719692796
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 0.0
  start:
    north_m: 427.78753607874535
    east_m: -233.66408376650588
    alt_m: 111.5763919748665
  velocity:
    north_m_s: -35.183070274781635
    east_m_s: -2.516232637023832
    up_m_s: 0.0
sensing:
  range_m: 1921.607095974433
  adsb_rate_hz: 1.3907952556854428
wind:
  north_m_s: -1.3092383415469668
  east_m_s: -2.7391632219946622
duration_s: 42.0
separation_band_m: 30.0
