# encounter 440 of seed 4, class standard; replay: swerve demo <this file>
version: 1
name: default-s4-000440
description: 'Encounter 440 of seed 4 drawn from encounter model ''default'' (version 1): class standard,
  3 intruders, 3 legs.'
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
  yaw_deg: 105.3141660889827
- north_m: -324.18005581446135
  east_m: 1183.8526156868165
  yaw_deg: null
- north_m: -1919.2920605730633
  east_m: 1470.1057659383252
  yaw_deg: null
- north_m: -2932.0861182735293
  east_m: 2252.454395778898
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 87.34868357330744
  start:
    north_m: -464.4773386914917
    east_m: 2247.1158330926614
    alt_m: 139.99570360194772
  velocity:
    north_m_s: -30.274456044513226
    east_m_s: -5.1003407723299246
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 51.64639332856366
  start:
    north_m: -4028.010082986175
    east_m: 3308.142517653364
    alt_m: 133.44854533371347
  velocity:
    north_m_s: 25.33068046250139
    east_m_s: -22.24817493018038
    up_m_s: 0.0
- icao: 14680066
  callsign: ENC03
  appear_s: 65.45063543475393
  start:
    north_m: -4929.650072847996
    east_m: 2402.873844542366
    alt_m: 117.90637826481722
  velocity:
    north_m_s: 34.07139283377474
    east_m_s: -8.271629477954665
    up_m_s: 0.0
sensing:
  range_m: 1300.4173929777983
  adsb_rate_hz: 2.2952093612837614
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 328.3
separation_band_m: 30.0
