"""torchrl_tawm: Time-Aware World Models for TorchRL.

TD-MPC2 whose dynamics, reward, value and policy prior take the time step Δt,
a transform that varies Δt per episode and records it under ``"dt"``, and the
planner and loss that use it.
"""

from torchrl_tawm.builders import PRESETS, TAWMParts, make_tawm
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
from torchrl_tawm.integrators import INTEGRATORS, euler, get_integrator, rk4, rk4_classic
from torchrl_tawm.loss import TAWMLoss, tdmpc2_discount
from torchrl_tawm.planner import TimeAwarePlanner
from torchrl_tawm.transforms import VariableDtTransform
from torchrl_tawm.world_model import (
    TAWMQEnsemble,
    TAWMWorldModel,
    make_policy_prior,
    make_q_ensemble,
)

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
    "INTEGRATORS",
    "euler",
    "get_integrator",
    "rk4",
    "rk4_classic",
    "TAWMLoss",
    "TAWMQEnsemble",
    "TAWMParts",
    "PRESETS",
    "make_tawm",
    "TAWMWorldModel",
    "TimeAwarePlanner",
    "make_policy_prior",
    "make_q_ensemble",
    "tdmpc2_discount",
]
