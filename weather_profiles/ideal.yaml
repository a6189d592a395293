# Ideal weather of the reference study: no rain, no fog, Hs 0.5 m (WMO sea state 2, smooth).
name: ideal
description: No rain, no fog, smooth sea
rain_severity: 0      # -> 0 mm/h
fog_severity: 0       # -> 0 g/m^3, visibility 50 km
sea_severity: 0       # -> Hs 0.5 m
wind_from_deg: 225
temperature_c: 15
