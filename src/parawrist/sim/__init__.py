"""Simulation core: fixed-step compiled integration with sampled-data (zero-order-hold) control,
and the one time-response result type of every simulator."""

from .integrate import control_substeps, simulate, simulate_ivp
from .result import TimeResponse

__all__ = ["TimeResponse", "simulate", "simulate_ivp", "control_substeps"]
