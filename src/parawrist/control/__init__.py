"""Control (paper §9): sampled-data controllers with actuator limits and a compiled fuzzy engine."""

from .controllers import (
    CONTROLLERS,
    PID,
    ComputedTorque,
    Controller,
    FuzzyPD,
    FuzzySMC,
    LegServo,
    tuned,
)
from .fuzzy import (
    PD_LABELS,
    SMC_LABELS,
    TAB1,
    TAB3,
    FuzzySystem,
    FuzzyVariable,
    fis_eval1,
    fis_eval2,
    fuzzy_pd_system,
    fuzzy_smc_system,
    rule_table,
    uniform_sets,
)
from .loop import closed_loop

__all__ = [
    "closed_loop",
    "CONTROLLERS", "Controller", "PID", "ComputedTorque", "FuzzyPD", "FuzzySMC", "LegServo", "tuned",
    "FuzzySystem", "FuzzyVariable", "fis_eval1", "fis_eval2", "fuzzy_pd_system", "fuzzy_smc_system",
    "rule_table", "uniform_sets", "TAB1", "TAB3", "PD_LABELS", "SMC_LABELS",
]
