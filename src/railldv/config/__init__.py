"""Parameter models (pydantic) and configuration loading.

A configuration is a :class:`RailLdvConfig`: one section per physical
sub-system, every field in SI units with the paper's symbol in its description.
Presets are TOML files embedded in the package (``railldv/presets``);
``vtrack`` is Table A1 and Table B1 of Zeng, Núñez & Li (2024) exactly.

A user TOML file names ``preset = "..."`` and overrides only the keys it lists::

    preset = "vtrack"
    [track]
    support_scatter = 0.0

The sections live in :mod:`railldv.config.track` (vehicle, rail, track, irregularity) and
:mod:`railldv.config.measurement` (LDV, simulation, speckle, separation); the whole
configuration and its loading in :mod:`railldv.config.loading`.
"""

from railldv.config.base import GRAVITY_M_S2
from railldv.config.loading import (
    LAB_PRESET,
    PRESETS,
    PROCESS_PRESET,
    SIMULATION_PRESET,
    RailLdvConfig,
    load_config,
    parse_override,
    preset_names,
)
from railldv.config.measurement import LdvParams, SeparationParams, SimulationParams, SpeckleParams
from railldv.config.track import (
    DEFECT_DEFAULT_FACTORS,
    DEFECT_KINDS,
    IrregularityParams,
    RailParams,
    TrackDefect,
    TrackParams,
    VehicleParams,
)

__all__ = [
    "DEFECT_DEFAULT_FACTORS", "DEFECT_KINDS", "GRAVITY_M_S2", "LAB_PRESET", "PRESETS",
    "PROCESS_PRESET", "SIMULATION_PRESET", "IrregularityParams", "LdvParams", "RailLdvConfig",
    "RailParams", "SeparationParams", "SimulationParams", "SpeckleParams", "TrackDefect",
    "TrackParams", "VehicleParams", "load_config", "parse_override", "preset_names",
]
