# encounter 829 of seed 0, class standard; replay: swerve demo <this file>
version: 1
name: default-s0-000829
description: 'Encounter 829 of seed 0 drawn from encounter model ''default'' (version 1): class standard,
  3 intruders, 1 legs.'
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
  yaw_deg: -172.74991883620405
- north_m: -1087.9647481970724
  east_m: -138.40816351625458
  yaw_deg: null
no_fly_zones:
- polygon:
  - - -483.67163771232555
    - 209.591074967075
  - - -724.7089278044645
    - 237.82854723620315
  - - -742.2713335404989
    - 87.91446690471045
  - - -501.23404344835996
    - 59.676994635582304
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 0.0
  start:
    north_m: -779.6873208010836
    east_m: 675.3445333752429
    alt_m: 129.17062029489858
  velocity:
    north_m_s: -3.902737414922307
    east_m_s: -18.661214914157476
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 8.35845030187323
  start:
    north_m: 141.71232429017027
    east_m: -474.0921517058648
    alt_m: 102.30074954433935
  velocity:
    north_m_s: -36.390310185248836
    east_m_s: 18.303839093474096
    up_m_s: 0.0
- icao: 14680066
  callsign: ENC03
  appear_s: 0.6943504777230771
  start:
    north_m: 130.51875597469495
    east_m: -163.50769138752761
    alt_m: 126.2680264068675
  velocity:
    north_m_s: -27.35817587156099
    east_m_s: 1.677666575304795
    up_m_s: 0.0
sensing:
  range_m: 1815.8913618109523
  adsb_rate_hz: 1.0742725790741257
wind:
  north_m_s: 0.1941168979506554
  east_m_s: -0.1440350914520853
duration_s: 131.5
separation_band_m: 30.0
