"""Synthetic boresighting sessions with a known truth (see :mod:`boresight.simulate.session`)."""

from .session import (
    FAULTS,
    PRESETS,
    SimConfig,
    design_geometry,
    make_config,
    simulate_session,
)

__all__ = ["FAULTS", "PRESETS", "SimConfig", "design_geometry", "make_config", "simulate_session"]
