# encounter 894 of seed 4, class standard; replay: swerve demo <this file>
version: 1
name: default-s4-000894
description: 'Encounter 894 of seed 4 drawn from encounter model ''default'' (version 1): class standard,
  4 intruders, 1 legs.'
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
  yaw_deg: -68.58018465062862
- north_m: 343.6020535118901
  east_m: -875.877317973896
  yaw_deg: null
no_fly_zones:
- polygon:
  - - 315.51919304252215
    - -399.8394773678704
  - - 458.05909338520473
    - -606.0431938934607
  - - 612.8203670495834
    - -499.06327667024453
  - - 470.2804667069007
    - -292.85956014465427
- polygon:
  - - -135.94995139540063
    - -346.5758676488027
  - - -73.81875769010026
    - -494.59202531474295
  - - 40.10352489129216
    - -446.7720608052656
  - - -22.027668814008216
    - -298.75590313932537
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 0.0
  start:
    north_m: -401.07865000896714
    east_m: -914.4322347544485
    alt_m: 104.03638378936947
  velocity:
    north_m_s: 19.46276037635055
    east_m_s: 4.604476277337031
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 0.0
  start:
    north_m: 579.4300832305684
    east_m: -242.16633996857178
    alt_m: 101.07575464772401
  velocity:
    north_m_s: -10.11229445334843
    east_m_s: -13.492200789611246
    up_m_s: 0.0
- icao: 14680066
  callsign: ENC03
  appear_s: 0.0
  start:
    north_m: -15.538275162226938
    east_m: -849.5901682971055
    alt_m: 110.34615125715165
  velocity:
    north_m_s: 7.276584493810321
    east_m_s: 20.284380038614444
    up_m_s: 0.0
- icao: 14680067
  callsign: ENC04
  appear_s: 0.0
  start:
    north_m: 1123.2154615619022
    east_m: 130.0851623248717
    alt_m: 126.71749464919371
  velocity:
    north_m_s: -36.878035660201355
    east_m_s: -25.059124796554975
    up_m_s: 0.0
sensing:
  range_m: 1274.9056234270597
  adsb_rate_hz: 1.7128585128225913
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 121.4
separation_band_m: 30.0
