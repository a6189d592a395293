# Severe weather of the reference study: 100 mm/h rain, 0.5 g/m^3 fog, Hs 1.5 m (WMO sea state 4).
name: severe
description: Violent rain, dense fog, moderate sea
rain_severity: 10     # -> 100 mm/h
fog_severity: 10      # -> 0.5 g/m^3 (visibility about 50 m)
sea_severity: 10      # -> Hs 1.5 m
wind_from_deg: 225
current_speed_mps: 0.5
current_to_deg: 90
temperature_c: 10
