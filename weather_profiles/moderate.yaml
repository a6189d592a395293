# Moderate weather of the reference study: 50 mm/h rain, 0.25 g/m^3 fog, Hs 1.0 m (WMO sea state 3).
name: moderate
description: Heavy rain, fog, slight sea
rain_severity: 5      # -> 50 mm/h
fog_severity: 5       # -> 0.25 g/m^3 (visibility about 90 m)
sea_severity: 5       # -> Hs 1.0 m
wind_from_deg: 225
current_speed_mps: 0.25
current_to_deg: 90
temperature_c: 12
