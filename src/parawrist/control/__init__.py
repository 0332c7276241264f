"""Control (paper §9): sampled-data controllers with actuator limits and a compiled fuzzy engine."""

from .controllers import CONTROLLERS, PID, ComputedTorque, FuzzyPD, FuzzySMC, LegServo, tuned
from .fuzzy import FuzzySystem, fuzzy_pd_system, fuzzy_smc_system

__all__ = ["CONTROLLERS", "PID", "ComputedTorque", "FuzzyPD", "FuzzySMC", "LegServo", "tuned", "FuzzySystem",
           "fuzzy_pd_system", "fuzzy_smc_system"]
