# encounter 20 of seed 11, class dense; replay: swerve demo <this file>
version: 1
name: tiny-s11-000020
description: 'Encounter 20 of seed 11 drawn from encounter model ''tiny'' (version 1): class dense, 3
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
  yaw_deg: 128.97096742582224
- north_m: -339.5493832780753
  east_m: 419.743272405101
  yaw_deg: null
no_fly_zones: []
traffic:
- icao: 14680064
  callsign: ENC01
  appear_s: 0.0
  start:
    north_m: 356.091502981262
    east_m: 450.86909405736725
    alt_m: 107.18915419418838
  velocity:
    north_m_s: -34.272137358093936
    east_m_s: -7.104699114739833
    up_m_s: 0.0
- icao: 14680065
  callsign: ENC02
  appear_s: 5.7438992429568625
  start:
    north_m: -362.4174757549705
    east_m: 735.0808228168879
    alt_m: 134.5595945597758
  velocity:
    north_m_s: 7.004563785761027
    east_m_s: -38.49696907326757
    up_m_s: 0.0
- icao: 14680066
  callsign: ENC03
  appear_s: 0.0
  start:
    north_m: -358.7583762147566
    east_m: -270.6739375786009
    alt_m: 114.02380180051948
  velocity:
    north_m_s: 19.246573609347347
    east_m_s: 39.03086782526571
    up_m_s: 0.0
sensing:
  range_m: 1292.667717826205
  adsb_rate_hz: 1.4675078551815663
wind:
  north_m_s: -2.246131742305954
  east_m_s: 0.6384970674710836
duration_s: 38.2
separation_band_m: 30.0
