# encounter 655 of seed 4, class standard; replay: swerve demo <this file>
version: 1
name: default-s4-000655
description: 'Encounter 655 of seed 4 drawn from encounter model ''default'' (version 1): class standard,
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
  yaw_deg: 14.911714652676281
- north_m: 927.1945326563526
  east_m: 246.91039571072767
  yaw_deg: null
no_fly_zones:
- circle:
    north_m: 417.3689479413704
    east_m: -174.5729432175758
    radius_m: 167.60730277488315
- circle:
    north_m: 674.1973699623154
    east_m: 13.638604808719663
    radius_m: 134.7222398072755
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 0.0
  start:
    north_m: 225.10629201935149
    east_m: 1458.7080121258837
    alt_m: 124.08334292392149
  velocity:
    north_m_s: 16.444705750856542
    east_m_s: -34.69035108680177
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 0.0
  start:
    north_m: 805.5832052373007
    east_m: 269.39721968534434
    alt_m: 109.26926427708115
  velocity:
    north_m_s: -15.20228610138107
    east_m_s: -5.093757304546353
    up_m_s: 0.0
- icao: 14680066
  callsign: ENC03
  appear_s: 0.0
  start:
    north_m: -240.70268394607183
    east_m: 630.0184351650461
    alt_m: 114.16616333717238
  velocity:
    north_m_s: 31.552748003360524
    east_m_s: -23.5041259253049
    up_m_s: 0.0
sensing:
  range_m: 1561.4625918562037
  adsb_rate_hz: 3.956968742537176
wind:
  north_m_s: -3.3025211266839865
  east_m_s: 4.4726945767703095
duration_s: 122.6
separation_band_m: 30.0
