# encounter 3237 of seed 4, class standard; replay: swerve demo <this file>
version: 1
name: default-s4-003237
description: 'Encounter 3237 of seed 4 drawn from encounter model ''default'' (version 1): class standard,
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
  yaw_deg: 87.42025469689128
- north_m: 52.198805563574254
  east_m: 1158.54458922277
  yaw_deg: null
- north_m: 510.60678748803
  east_m: 3087.146996725316
  yaw_deg: null
- north_m: 1550.6280547788203
  east_m: 2972.5202317290464
  yaw_deg: null
no_fly_zones:
- circle:
    north_m: 215.49204374065616
    east_m: 2891.54042985496
    radius_m: 68.77605551861554
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 23.60006359457578
  start:
    north_m: 1389.1608111968496
    east_m: 653.2861263485901
    alt_m: 139.64759410179548
  velocity:
    north_m_s: -36.980211245745835
    east_m_s: 20.266359529842177
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 123.17900829023512
  start:
    north_m: 2351.3318747048925
    east_m: 3514.5471058441494
    alt_m: 109.15660122633994
  velocity:
    north_m_s: -32.35177480216385
    east_m_s: -13.617340890561335
    up_m_s: 0.0
- icao: 14680066
  callsign: ENC03
  appear_s: 34.088426194073726
  start:
    north_m: 1084.6832197856952
    east_m: 1601.9430427321254
    alt_m: 113.49133434173174
  velocity:
    north_m_s: -40.896458399175266
    east_m_s: -11.847469300073135
    up_m_s: 0.0
sensing:
  range_m: 1480.536319229521
  adsb_rate_hz: 2.8499220400769514
  position_noise_m: 13.666428352639166
  velocity_noise_m_s: 0.9395056030646176
  latency_s: 0.49057003834845225
  dropout_prob: 0.07321689950594022
  seed: 419147392
wind:
  north_m_s: 0.0
  east_m_s: 0.0
duration_s: 331.1
separation_band_m: 30.0
