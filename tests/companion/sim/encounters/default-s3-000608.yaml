# encounter 608 of seed 3, class standard; replay: swerve demo <this file>
version: 1
name: default-s3-000608
description: 'Encounter 608 of seed 3 drawn from encounter model ''default'' (version 1): class standard,
  3 intruders, 2 legs.'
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
  yaw_deg: -176.45608728593496
- north_m: -1129.9582935864755
  east_m: -69.98051476433041
  yaw_deg: null
- north_m: -2602.375926588725
  east_m: -130.2574667889707
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 61.13863409121904
  start:
    north_m: -2137.0362556346536
    east_m: 1421.337823956223
    alt_m: 117.14768437833264
  velocity:
    north_m_s: -1.5805745497337425
    east_m_s: -44.79015244174008
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 27.072915747053504
  start:
    north_m: -1875.664426419173
    east_m: -78.1554581531982
    alt_m: 106.7746709843195
  velocity:
    north_m_s: 27.19659030993579
    east_m_s: 0.1740597391340821
    up_m_s: 0.0
- icao: 14680066
  callsign: ENC03
  appear_s: 0.0
  start:
    north_m: -158.86210569516072
    east_m: -406.50381763473416
    alt_m: 127.13365385154268
  velocity:
    north_m_s: -17.013250342476585
    east_m_s: 17.645242291292433
    up_m_s: 0.0
sensing:
  range_m: 1875.1367234623392
  adsb_rate_hz: 4.422104534406638
wind:
  north_m_s: 3.028408482692558
  east_m_s: 2.929531329258218
duration_s: 229.9
separation_band_m: 30.0
