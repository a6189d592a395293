# Nominal X-band set of the reference study: 10 kW, 26 dB, 20 MHz, 8 ms dwell.
name: nominal
description: Nominal X-band navigation radar (reference study)
frequency_hz: 9.41e9        # X-band, 9410 MHz
peak_power_w: 10000
antenna_gain_db: 26
bandwidth_hz: 20.0e6
dwell_s: 0.008
noise_figure_db: 5
system_losses_db: 0
beamwidth_deg: 1.2
max_range_m: 20372          # 11 NM (IMO MSC.192(79) detection range of a large ship)
min_range_m: 40             # IMO MSC.192(79) minimum range
scan_rate_rpm: 24           # 2.5 s per scan
tracking_window_s: 10
pfa: 1.0e-6
prf_hz: 1000
antenna_height_m: 15        # IMO MSC.192(79) reference height
polarization: H
detection_model: swerling1
detection_enabled: true
clutter_enabled: true
anti_clutter_db: 6          # sea-clutter control: CFAR threshold raised 6 dB (IMO MSC.192(79) anti-clutter)
