"""The closed loop of one run, and nothing else.

Per step: truth -> sensors (own-ship navigation every step, radar at its scan rate) ->
``stack.step(observation)`` -> command -> ``ship.step``. Truth reaches only the sensors and the
:class:`~pytest_mass.trace.Trace` (for the judge and the recorder); the stack sees observations.
Target ships follow scripted motion, precomputed for the whole run in one vectorised call. The run
ends at ``duration_s`` or as soon as the own ship is within ``goal_radius_m`` of its goal.

Randomness: one ``numpy.random.SeedSequence(seed)`` spawns independent generators for the
environment, the radar and the own-ship sensors, so the same seed gives bit-identical runs.
"""

from __future__ import annotations

import math

import numpy as np

from .environment import Environment
from .interfaces import Observation, ScenarioContext, ShipParticulars, Stack
from .ports import load_port
from .radar import Radar, RadarProfile
from .scenario import Scenario
from .sensors import OwnSensorConfig, OwnShipSensors
from .trace import Trace
from .vessels import S175, S175_PARTICULARS, ScriptedTarget
from .weather import Weather


def _f(shape: tuple[int, ...] | int) -> np.ndarray:
    return np.zeros(shape, dtype=np.float64)


def simulate(scenario: Scenario, weather: Weather, radar_profile: RadarProfile, seed: int, stack: Stack) -> Trace:
    """Run one scenario in closed loop with ``stack`` and return its trace."""
    env_ss, radar_ss, sens_ss = np.random.SeedSequence(seed).spawn(3)
    dt = scenario.dt_s
    n_max = int(math.floor(scenario.duration_s / dt + 1e-9)) + 1
    own = scenario.own_ship
    draft = own.draft_m if own.draft_m is not None else S175_PARTICULARS.draft_m

    chart = load_port(scenario.port).local(*(scenario.origin or (0.0, 0.0)))
    occupancy = chart.occupancy(draft, own.min_ukc_m)
    ship = S175(name="own_ship", position_m=own.position_m, heading_rad=math.radians(own.heading_deg),
                speed_mps=own.speed_mps, draft_m=draft, dt_s=dt,
                environment=Environment(weather, np.random.default_rng(env_ss)))
    radar = Radar(radar_profile, weather, np.random.default_rng(radar_ss), line_of_sight=chart.line_of_sight)
    sensors = OwnShipSensors(OwnSensorConfig.from_mapping(dict(own.sensors)), np.random.default_rng(sens_ss))

    # scripted targets, whole run at once
    t_grid = np.arange(n_max) * dt
    k = len(scenario.targets)
    tgt_pos, tgt_hdg, tgt_spd = _f((k, n_max, 2)), _f((k, n_max)), _f((k, n_max))
    for j, ts in enumerate(scenario.targets):
        tgt = ScriptedTarget(ts.id, ts.position_m, math.radians(ts.heading_deg), ts.speed_mps,
                             waypoints_m=list(ts.waypoints_m) or None)
        tgt_pos[j], tgt_hdg[j], tgt_spd[j] = tgt.trajectory(t_grid)
    tgt_vel = np.stack([tgt_spd * np.sin(tgt_hdg), tgt_spd * np.cos(tgt_hdg)], axis=-1)
    tgt_len = np.full(k, 175.0)
    tgt_beam = np.full(k, 25.4)

    p = S175_PARTICULARS
    particulars = ShipParticulars(length_m=p.length_m, beam_m=p.beam_m, draft_m=draft,
                                  max_rudder_rad=p.max_rudder_rad, max_rudder_rate_rps=p.max_rudder_rate_rps,
                                  max_shaft_rpm=p.max_shaft_rpm, max_speed_mps=p.max_speed_mps)
    stack.reset(ScenarioContext(
        name=scenario.name, dt_s=dt, duration_s=scenario.duration_s, goal_m=np.array(own.goal_m, float),
        goal_radius_m=own.goal_radius_m, cruise_speed_mps=own.speed_mps, own_ship=particulars, min_ukc_m=own.min_ukc_m, occupancy=occupancy,
        radar_scan_period_s=radar_profile.scan_period_s, radar_max_range_m=radar_profile.max_range_m, seed=seed))

    # per-step buffers
    own_pos, gnss_pos, stack_pos = _f((n_max, 2)), _f((n_max, 2)), _f((n_max, 2))
    cols = {name: _f(n_max) for name in ("hdg", "sog", "u", "r", "roll", "rud", "rpm", "rud_cmd", "rpm_cmd",
                                         "depth", "des_hdg", "des_spd")}
    ca = np.zeros(n_max, bool)
    det_chunks: list[tuple[float, object]] = []
    scan_times: list[float] = []
    trk_rows: list[tuple] = []
    global_paths: list[tuple[float, np.ndarray]] = []
    reroutes: list[tuple[float, np.ndarray]] = []
    last_global = last_reroute = None
    goal = own.goal_m
    goal_r2 = own.goal_radius_m**2
    hdg, sog, u, r, roll = cols["hdg"], cols["sog"], cols["u"], cols["r"], cols["roll"]
    rud, rpm, rud_cmd, rpm_cmd, depth = cols["rud"], cols["rpm"], cols["rud_cmd"], cols["rpm_cmd"], cols["depth"]
    des_hdg, des_spd = cols["des_hdg"], cols["des_spd"]

    n = n_max
    for i in range(n_max):
        t = i * dt
        pos = ship.position_m
        e, nn = float(pos[0]), float(pos[1])
        own_pos[i] = pos
        hdg[i] = h = ship.heading_rad
        sog[i] = s = ship.sog_mps
        u[i] = ship.u_mps
        r[i] = ship.yaw_rate_rps
        roll[i] = ship.roll_rad
        rud[i] = ship.rudder_rad
        rpm[i] = ship.shaft_rpm
        depth[i] = d = chart.depth_at(e, nn)
        reading = sensors.read(t, pos, h, s, ship.cog_rad, r[i], u[i], rud[i], rpm[i])
        gnss_pos[i] = reading.position_m
        detections = None
        if radar.scan_due(t):
            scan = radar.scan(t, pos, h, np.array([s * math.sin(ship.cog_rad), s * math.cos(ship.cog_rad)]),
                              tgt_pos[:, i], tgt_hdg[:, i], tgt_vel[:, i], tgt_len, tgt_beam)
            detections = scan.detections
            det_chunks.append((t, scan))
            scan_times.append(t)
        cmd = stack.step(Observation(t, reading, detections))
        tel = stack.telemetry()
        rud_cmd[i] = cmd.rudder_rad
        rpm_cmd[i] = cmd.shaft_rpm
        des_hdg[i] = tel.desired_heading_rad
        des_spd[i] = tel.desired_speed_mps
        ca[i] = tel.ca_active
        stack_pos[i] = tel.own_position_m
        if tel.tracks_updated:
            for tr in tel.tracks:
                trk_rows.append((t, tr.track_id, tr.position_m, tr.velocity_mps, tr.covariance, tr.confirmed,
                                 tr.tcpa_s, tr.dcpa_m, tr.encounter))
        if tel.global_path_m is not last_global:
            last_global = tel.global_path_m
            global_paths.append((t, np.array(last_global, float).reshape(-1, 2)))
        if tel.reroute_m is not last_reroute:
            last_reroute = tel.reroute_m
            reroutes.append((t, np.array(last_reroute, float).reshape(-1, 2)))
        if (e - goal[0]) ** 2 + (nn - goal[1]) ** 2 <= goal_r2:
            n = i + 1
            break
        ship.step(cmd.rudder_rad, cmd.shaft_rpm, t, d)

    return _trace(n, t_grid, own_pos, gnss_pos, stack_pos, cols, ca, draft, scenario, tgt_pos, tgt_hdg, tgt_spd,
                  tgt_len, tgt_beam, det_chunks, scan_times, trk_rows, global_paths, reroutes)


def _trace(n, t_grid, own_pos, gnss_pos, stack_pos, c, ca, draft, scenario, tgt_pos, tgt_hdg, tgt_spd, tgt_len,
           tgt_beam, det_chunks, scan_times, trk_rows, global_paths, reroutes) -> Trace:
    """Assemble the trace from the buffers, cut to the ``n`` steps that ran."""
    def cat(attr: str, dtype=float, width: int | None = None) -> np.ndarray:
        parts = [getattr(s, attr) for _, s in det_chunks]
        if not parts:
            return np.zeros((0, width) if width else 0, dtype)
        return np.concatenate(parts).astype(dtype)

    det_t = np.concatenate([np.full(len(s.detections), t) for t, s in det_chunks]) if det_chunks else np.zeros(0)
    dets = [s.detections for _, s in det_chunks]

    def dcat(attr: str) -> np.ndarray:
        return np.concatenate([getattr(d, attr) for d in dets]) if dets else np.zeros(0)

    m = len(trk_rows)
    return Trace(
        t_s=t_grid[:n].copy(), own_position_m=own_pos[:n], own_heading_rad=c["hdg"][:n], own_sog_mps=c["sog"][:n],
        own_u_mps=c["u"][:n], own_yaw_rate_rps=c["r"][:n], own_roll_rad=c["roll"][:n], rudder_rad=c["rud"][:n],
        shaft_rpm=c["rpm"][:n], rudder_cmd_rad=c["rud_cmd"][:n], shaft_cmd_rpm=c["rpm_cmd"][:n],
        depth_m=c["depth"][:n], ukc_m=c["depth"][:n] - draft, gnss_position_m=gnss_pos[:n],
        desired_heading_rad=c["des_hdg"][:n], desired_speed_mps=c["des_spd"][:n], ca_active=ca[:n],
        stack_position_m=stack_pos[:n],
        target_ids=[t.id for t in scenario.targets], target_position_m=tgt_pos[:, :n],
        target_heading_rad=tgt_hdg[:, :n], target_speed_mps=tgt_spd[:, :n], target_length_m=tgt_len,
        target_beam_m=tgt_beam, own_length_m=float(S175_PARTICULARS.length_m),
        own_beam_m=float(S175_PARTICULARS.beam_m), own_draft_m=float(draft),
        det_t_s=det_t, det_position_m=cat("position_m", float, 2).reshape(-1, 2), det_range_m=dcat("range_m"),
        det_bearing_rad=dcat("bearing_rad"), det_snr_db=dcat("snr_db"), det_truth_index=cat("truth_index", np.int64),
        scan_t_s=np.array(scan_times, float),
        trk_t_s=np.array([row[0] for row in trk_rows], float),
        trk_id=np.array([row[1] for row in trk_rows], np.int64),
        trk_position_m=np.array([row[2] for row in trk_rows], float).reshape(m, 2),
        trk_velocity_mps=np.array([row[3] for row in trk_rows], float).reshape(m, 2),
        trk_covariance=np.array([row[4] for row in trk_rows], float).reshape(m, 4, 4),
        trk_confirmed=np.array([row[5] for row in trk_rows], bool),
        trk_tcpa_s=np.array([row[6] for row in trk_rows], float),
        trk_dcpa_m=np.array([row[7] for row in trk_rows], float),
        trk_encounter=np.array([row[8] for row in trk_rows], dtype=object).astype(str) if m else np.zeros(0, str),
        global_paths=global_paths, reroutes=reroutes,
    )
