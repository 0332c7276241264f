"""Simulation core: fixed-step compiled integration with sampled-data (zero-order-hold) control."""

from .integrate import SimResult, control_substeps, simulate, simulate_ivp

__all__ = ["SimResult", "simulate", "simulate_ivp", "control_substeps"]
