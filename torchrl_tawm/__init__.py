"""torchrl_tawm: Time-Aware World Models for TorchRL.

TD-MPC2 whose dynamics, reward, value and policy prior take the time step Δt,
a transform that varies Δt per episode and records it under ``"dt"``, and the
planner and loss that use it.
"""

from torchrl_tawm.dt import (
    ChoiceDt,
    DtSampler,
    FixedDt,
    LogUniformDt,
    PiecewiseConstantSchedule,
    UniformDt,
    check_dt,
    tau,
)
from torchrl_tawm.transforms import VariableDtTransform

__version__ = "0.1.0"

__all__ = [
    "ChoiceDt",
    "DtSampler",
    "FixedDt",
    "LogUniformDt",
    "PiecewiseConstantSchedule",
    "UniformDt",
    "check_dt",
    "tau",
    "VariableDtTransform",
]
