"""torchrl_tawm: Time-Aware World Models for TorchRL.

TD-MPC2 whose dynamics, reward, value and policy prior take the time step Δt,
a transform that varies Δt per episode and records it under ``"dt"``, and the
planner and loss that use it.

The integrators (chosen by name: ``make_tawm(..., integrator="rk4")``) live in
:mod:`torchrl_tawm.integrators`, the layers in :mod:`torchrl_tawm.layers`, the
environments in :mod:`torchrl_tawm.envs`.
"""

# the core's simulator families (Gymnasium's, the PDEs') register themselves on import, so that
# adapter="auto" and the recipe find them in the registry of torchrl_tawm.simulators
import torchrl_tawm.envs  # noqa: F401
from torchrl_tawm.adapters import (
    AttributeAdapter,
    DtAdapter,
    MuJoCoSubstepAdapter,
    MuJoCoTimestepAdapter,
)
from torchrl_tawm.batched import StackedTAWM
from torchrl_tawm.builders import (
    PRESETS,
    TAWMConfig,
    TAWMParts,
    make_policy_prior,
    make_q_ensemble,
    make_tawm,
)
from torchrl_tawm.claims import Claim, Verdict, verdict
from torchrl_tawm.dt import check_dt, log_time
from torchrl_tawm.durations import DurationSearch
from torchrl_tawm.episodes import run_episodes
from torchrl_tawm.evaluation import (
    SweepAgent,
    dt_sweep,
    fixed_dt_agents,
    time_aware_agent,
)
from torchrl_tawm.loss import TAWMLoss, tdmpc2_discount
from torchrl_tawm.planner import TAWMPlanner
from torchrl_tawm.records import read_csv, write_csv
from torchrl_tawm.report import paired_difference, plot_sweep, write_report
from torchrl_tawm.samplers import (
    ChoiceDt,
    DtSampler,
    FixedDt,
    LogUniformDt,
    PiecewiseConstantSchedule,
    TransitionBalancedDt,
    UniformDt,
)
from torchrl_tawm.simulators import SimulatorFamily, register_family, unregister_family
from torchrl_tawm.stacked_planner import StackedPlanner
from torchrl_tawm.timing import Latency
from torchrl_tawm.transforms import VariableDtTransform
from torchrl_tawm.world_model import (
    TAWMDynamics,
    TAWMPolicyPrior,
    TAWMQEnsemble,
    TAWMWorldModel,
)

__version__ = "0.1.0"

__all__ = [
    # Δt: samplers, the log-time map, checks
    "DtSampler",
    "LogUniformDt",
    "UniformDt",
    "FixedDt",
    "ChoiceDt",
    "TransitionBalancedDt",
    "PiecewiseConstantSchedule",
    "log_time",
    "check_dt",
    # environments: the transform and the adapters a user subclasses or picks
    "VariableDtTransform",
    "Latency",
    "DtAdapter",
    "AttributeAdapter",
    "MuJoCoSubstepAdapter",
    "MuJoCoTimestepAdapter",
    "SimulatorFamily",
    "register_family",
    "unregister_family",
    # the model
    "TAWMWorldModel",
    "TAWMDynamics",
    "TAWMQEnsemble",
    "TAWMPolicyPrior",
    # planning and training
    "TAWMPlanner",
    "DurationSearch",
    "TAWMLoss",
    "tdmpc2_discount",
    # building
    "make_tawm",
    "TAWMParts",
    "TAWMConfig",
    "StackedTAWM",
    "StackedPlanner",
    "PRESETS",
    "make_q_ensemble",
    "make_policy_prior",
    # evaluation: the paper's protocol and the sweep
    "SweepAgent",
    "time_aware_agent",
    "fixed_dt_agents",
    "run_episodes",
    "dt_sweep",
    # reporting: records, the paired verdict, the plot
    "write_csv",
    "read_csv",
    "paired_difference",
    "verdict",
    "Verdict",
    "Claim",
    "plot_sweep",
    "write_report",
]
