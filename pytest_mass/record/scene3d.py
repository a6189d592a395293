"""The ``/scene`` entities: one 3-D scene of seabed, water surface and ships (x east, y north, z up).

* ``/scene/seabed``: a :class:`rerun.Mesh3D` of the port's depth raster (decimated to at most
  ``SEABED_MAX_VERTICES_PER_SIDE`` per side), ``z = -depth * k``, coloured by the chart's depth bands;
  land and no-data cells are raised to ``LAND_HEIGHT_M``.
* ``/scene/water``: the sea surface ``z = 0``, a translucent quad over the seabed (or the tracks).
* ``/scene/ships/<id>``: a static hull mesh (deck at the freeboard, keel at the draft, pointed bow)
  moved by a ``Transform3D`` once per ``HULL_PERIOD_S``; ``/scene/tracks/<id>`` the true track at
  the sea surface (not under the ship, whose transform would move it).

Every vertical length (depths, drafts, freeboards) is multiplied by one vertical exaggeration ``k``
(:func:`vertical_exaggeration`), so under-keel clearance keeps its proportion; ``k`` is stated in the
3-D view's name. Target drafts are not simulated: they scale with
length from the own ship's (geometric similarity); freeboard is ``FREEBOARD_RATIO`` x draft.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from pytest_mass.record.arrow import columns, log_static
from pytest_mass.record.columns import entity_part, log_style, send
from pytest_mass.record.maps import MAP_CACHE, DepthBand, chart_rgba
from pytest_mass.record.style import OWN_COLOR, TARGET_COLORS, WATER_SURFACE_COLOR, dim
from pytest_mass.record.world import hull_rows
from pytest_mass.trace import Trace

SCENE = "/scene"
SEABED_MAX_VERTICES_PER_SIDE = 200
LAND_HEIGHT_M = 3.0
FREEBOARD_RATIO = 0.6
"""Freeboard / draft of the drawn hulls (the S175: depth 15.4 m at 9.5 m draft, about 0.6)."""
EXAGGERATION_STEPS = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0)
RELIEF_FRACTION = 0.06
"""The exaggeration is the largest step that keeps the deepest point within this fraction of the
scene's horizontal span."""


def vertical_exaggeration(max_depth_m: float, span_m: float) -> float:
    """A round factor so that relief of ``max_depth_m`` shows at about ``RELIEF_FRACTION`` of ``span_m``."""
    if not np.isfinite(max_depth_m) or max_depth_m <= 0:
        return 1.0
    want = RELIEF_FRACTION * float(span_m) / float(max_depth_m)
    ok = [s for s in EXAGGERATION_STEPS if s <= want]
    return ok[-1] if ok else EXAGGERATION_STEPS[0]


def grid_mesh(depth_m: np.ndarray, east0_m: float, north0_m: float, cell_m: float,
              k: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(vertices (V, 3), normals (V, 3), triangles (F, 3) uint32, decimated depth (ny, nx)) of a depth grid."""
    step = max(1, int(np.ceil(max(np.shape(depth_m)) / SEABED_MAX_VERTICES_PER_SIDE)))
    d = np.asarray(np.asarray(depth_m)[::step, ::step], np.float64)  # decimated first: a port grid is ~20 M cells
    ny, nx = d.shape
    ee, nn = np.meshgrid(east0_m + cell_m * step * np.arange(nx), north0_m + cell_m * step * np.arange(ny))
    z = np.where(np.isfinite(d) & (d > 0.0), -d, LAND_HEIGHT_M) * k
    verts = np.stack([ee.ravel(), nn.ravel(), z.ravel()], axis=-1)
    h = cell_m * step
    dz_dy, dz_dx = np.gradient(z, h, h) if min(ny, nx) > 1 else (np.zeros_like(z), np.zeros_like(z))
    normals = np.stack([-dz_dx.ravel(), -dz_dy.ravel(), np.ones(z.size)], axis=-1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    idx = np.arange(ny * nx, dtype=np.uint32).reshape(ny, nx)
    a, b, c, e = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    tris = np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, e], -1)])
    return verts, normals, tris, d


def hull_mesh(length_m: float, beam_m: float, draft_m: float, freeboard_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed hull (x forward, y port, z up): deck pentagon at ``freeboard_m``, narrower keel at ``-draft_m``."""
    hl, hb = 0.5 * length_m, 0.5 * beam_m
    deck = np.array([[hl, 0.0], [0.45 * hl, hb], [-hl, hb], [-hl, -hb], [0.45 * hl, -hb]])
    keel = deck * np.array([0.92, 0.75])
    verts = np.concatenate([np.c_[deck, np.full(5, freeboard_m)], np.c_[keel, np.full(5, -draft_m)]])
    tris = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [5, 7, 6], [5, 8, 7], [5, 9, 8]]  # deck up, keel down
    for i in range(5):
        j = (i + 1) % 5
        tris += [[i, i + 5, j], [j, i + 5, j + 5]]  # sides
    return verts, np.asarray(tris, np.uint32)


def seabed(bathymetry: tuple[np.ndarray, float, float, float], k: float,
           bands: list[DepthBand]) -> tuple[rr.Mesh3D, tuple[float, float, float, float]]:
    """The ``/scene/seabed`` mesh (coloured by ``bands``) and its east-north extent."""
    depth, east0, north0, cell = bathymetry
    verts, normals, tris, d = grid_mesh(depth, east0, north0, cell, k)
    colors = chart_rgba(d, bands).reshape(-1, 4) if bands else None
    if colors is not None:
        colors[colors[:, 3] == 0] = (90, 80, 60, 255)  # no data: dull earth
    mesh = rr.Mesh3D(vertex_positions=verts, vertex_normals=normals, triangle_indices=tris, vertex_colors=colors)
    extent = (float(verts[:, 0].min()), float(verts[:, 0].max()), float(verts[:, 1].min()), float(verts[:, 1].max()))
    return mesh, extent


def log_scene(rec: rr.RecordingStream, trace: Trace, t: np.ndarray, k: float,
              bathymetry: tuple[np.ndarray, float, float, float] | None, bands: list[DepthBand],
              extent_m: tuple[float, float, float, float]) -> None:
    """Every ``/scene`` entity; ``extent_m`` (east-north box) sizes the water surface in open sea."""
    log_static(rec, SCENE, rr.ViewCoordinates.RIGHT_HAND_Z_UP)
    e0, e1, n0, n1 = extent_m
    if bathymetry is not None:
        depth = bathymetry[0]
        key = (*(float(v) for v in bathymetry[1:]), float(k), tuple(bands))
        mesh, (e0, e1, n0, n1) = MAP_CACHE.get("seabed", depth, key, lambda: seabed(bathymetry, k, bands))
        log_static(rec, f"{SCENE}/seabed", mesh)
    quad = np.array([[e0, n0, 0.0], [e1, n0, 0.0], [e1, n1, 0.0], [e0, n1, 0.0]])
    log_static(rec, f"{SCENE}/water", rr.Mesh3D(vertex_positions=quad, triangle_indices=[[0, 1, 2], [0, 2, 3]],
                                                albedo_factor=WATER_SURFACE_COLOR))
    own_draft = float(trace.own_draft_m)
    ships = [("own_ship", np.asarray(trace.own_position_m, np.float64), np.asarray(trace.own_heading_rad, np.float64),
              float(trace.own_length_m), float(trace.own_beam_m), own_draft, OWN_COLOR)]
    for i, tid in enumerate(trace.target_ids):
        length = float(trace.target_length_m[i])
        ships.append((entity_part(tid), np.asarray(trace.target_position_m[i], np.float64),
                      np.asarray(trace.target_heading_rad[i], np.float64), length, float(trace.target_beam_m[i]),
                      own_draft * length / max(float(trace.own_length_m), 1e-9), TARGET_COLORS[i % len(TARGET_COLORS)]))
    h = hull_rows(t)
    for name, pos, heading, length, beam, draft, color in ships:
        ent = f"{SCENE}/ships/{name}"
        verts, tris = hull_mesh(length, beam, draft * k, FREEBOARD_RATIO * draft * k)
        log_style(rec, ent, rr.Mesh3D, vertex_positions=verts, triangle_indices=tris, albedo_factor=color)
        label = "own ship" if name == "own_ship" else str(name)
        log_style(rec, f"{ent}/label", rr.Points3D, positions=[[0.0, 0.0, 2.0 * FREEBOARD_RATIO * draft * k]],
                  colors=[color], radii=[-3.0], labels=[label], show_labels=True)
        yaw = 0.5 * np.pi - heading[h]  # compass heading -> angle of the bow from east, counter-clockwise
        quat = np.stack([np.zeros_like(yaw), np.zeros_like(yaw), np.sin(0.5 * yaw), np.cos(0.5 * yaw)], axis=-1)
        send(rec, ent, t[h], columns(rr.Transform3D, translation=np.c_[pos[h], np.zeros(len(h))], quaternion=quat))
        if len(pos) >= 2:
            log_static(rec, f"{SCENE}/tracks/{name}", rr.LineStrips3D([np.c_[pos[h], np.zeros(len(h))]],
                                                                      colors=[dim(color, 160)], radii=[-1.0]))
