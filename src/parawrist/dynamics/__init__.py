"""Dynamics (paper §7-9): mass model, virtual-work inverse dynamics, Eq. 18, forward dynamics."""

from .bodies import MassModel, Tube, mass_model, tube
from .mjcf import mujoco_state, to_mjcf
from .model import (
    DynamicsTerms,
    LegWrenches,
    coriolis_matrix,
    euler_lagrange,
    forward_dynamics,
    forward_dynamics_simplified,
    gravity_vector,
    inverse_dynamics,
    inverse_dynamics_wrenches,
    kinetic_energy,
    mass_matrix,
    omega_dynamics,
    potential_energy,
)

__all__ = [
    "to_mjcf", "mujoco_state",
    "MassModel", "Tube", "mass_model", "tube", "DynamicsTerms", "LegWrenches", "coriolis_matrix",
    "euler_lagrange", "forward_dynamics", "forward_dynamics_simplified", "gravity_vector", "inverse_dynamics",
    "inverse_dynamics_wrenches", "kinetic_energy", "mass_matrix", "omega_dynamics", "potential_energy",
]
