# High-power X-band set of the reference study: 25 kW, 30 dB, 28 MHz, 10 ms dwell.
name: high_power
description: High-power X-band navigation radar (reference study)
frequency_hz: 9.41e9        # X-band, 9410 MHz
peak_power_w: 25000
antenna_gain_db: 30
bandwidth_hz: 28.0e6
dwell_s: 0.010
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
