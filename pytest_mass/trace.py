"""The time series of one run (ground truth, sensor output and stack telemetry), as flat arrays.

The runner fills a :class:`Trace`; the PI engine scores it and the recorder streams it to Rerun.
N = number of steps (one row per step, after the step), K = number of targets, D = number of radar
detections over the run, M = number of track samples over the run. Frame and units as in
:mod:`pytest_mass.interfaces`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Trace:
    # per step (N,)
    t_s: np.ndarray
    own_position_m: np.ndarray  # (N, 2) true [east, north]
    own_heading_rad: np.ndarray  # true compass heading
    own_sog_mps: np.ndarray  # true speed over ground
    own_u_mps: np.ndarray  # true surge speed
    own_yaw_rate_rps: np.ndarray
    own_roll_rad: np.ndarray
    rudder_rad: np.ndarray  # actual rudder angle
    shaft_rpm: np.ndarray  # actual shaft speed
    rudder_cmd_rad: np.ndarray  # stack's command
    shaft_cmd_rpm: np.ndarray
    depth_m: np.ndarray  # water depth under the own ship (inf in open sea)
    ukc_m: np.ndarray  # depth - draft (inf in open sea)
    gnss_position_m: np.ndarray  # (N, 2) what the GNSS reported
    desired_heading_rad: np.ndarray
    desired_speed_mps: np.ndarray
    ca_active: np.ndarray  # bool
    stack_position_m: np.ndarray  # (N, 2) the stack's own-ship estimate
    # targets
    target_ids: list[str]
    target_position_m: np.ndarray  # (K, N, 2)
    target_heading_rad: np.ndarray  # (K, N)
    target_speed_mps: np.ndarray  # (K, N)
    target_length_m: np.ndarray  # (K,)
    target_beam_m: np.ndarray  # (K,)
    own_length_m: float
    own_beam_m: float
    own_draft_m: float
    # radar detections, concatenated over scans (D,)
    det_t_s: np.ndarray
    det_position_m: np.ndarray  # (D, 2) detection in the world frame (true own pose + measurement)
    det_range_m: np.ndarray
    det_bearing_rad: np.ndarray
    det_snr_db: np.ndarray
    det_truth_index: np.ndarray  # int, index into target_ids, -1 for clutter
    scan_t_s: np.ndarray  # (S,) time of every scan
    # stack tracks, sampled when the stack reports an update (M,)
    trk_t_s: np.ndarray
    trk_id: np.ndarray  # int
    trk_position_m: np.ndarray  # (M, 2)
    trk_velocity_mps: np.ndarray  # (M, 2)
    trk_covariance: np.ndarray  # (M, 4, 4)
    trk_confirmed: np.ndarray  # bool
    trk_tcpa_s: np.ndarray
    trk_dcpa_m: np.ndarray
    trk_encounter: np.ndarray  # str
    # plans: (time, waypoints) at every change
    global_paths: list[tuple[float, np.ndarray]] = field(default_factory=list)
    reroutes: list[tuple[float, np.ndarray]] = field(default_factory=list)

    @property
    def n_steps(self) -> int:
        return int(self.t_s.shape[0])
