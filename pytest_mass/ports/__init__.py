"""Ports and bathymetry: port packages, depth queries, occupancy grids, the GeoTIFF tile pipeline.

Public API (used by the runner, scenario loader, radar and recorder)::

    from pytest_mass.ports import OPEN_SEA, load_port, available_ports
    port = load_port("houston")            # cached per process
    port.depth_m(lat_deg, lon_deg)          # positive down, m; < 0 land; NaN outside
    chart = port.local(lat0_deg, lon0_deg)  # resampled once into the east-north frame
    chart.depth_m(east_m, north_m); chart.depth_at(e, n); chart.contains(e, n)
    chart.line_of_sight(p0_m, p1_m); chart.occupancy(draft_m, ukc_m); chart.depth_grid()

The pipeline stages (:mod:`pytest_mass.ports.pipeline`) and the S-57 ingestion
(:mod:`pytest_mass.ports.s57`) also run from ``python -m pytest_mass.ports --help``. The package
format is described in ``ports/README.md``.
"""

from __future__ import annotations

from .pipeline import (
    LAND_FLAG_DEPTH_M,
    LocalGrid,
    Raster,
    crop_raster,
    export_heightmap,
    fill_gaps,
    merge_tiles,
    occupancy_grid,
    read_heightmap,
    read_raster,
    reproject_to_local,
    smooth_seams,
    tile_raster,
    write_raster,
)
from .port import OPEN_SEA, LocalChart, Port, PortConfig, available_ports, load_port, parse_port_yaml

__all__ = [
    "LAND_FLAG_DEPTH_M", "OPEN_SEA", "LocalChart", "LocalGrid", "Port", "PortConfig", "Raster",
    "available_ports", "crop_raster", "export_heightmap", "fill_gaps", "load_port", "merge_tiles",
    "occupancy_grid", "parse_port_yaml", "read_heightmap", "read_raster", "reproject_to_local",
    "smooth_seams", "tile_raster", "write_raster",
]
