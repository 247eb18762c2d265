"""MuJoCo's integration state: what a checkpoint keeps of a MuJoCo simulator to continue an episode.

Used by :class:`~torchrl_tawm.envs.dmc.FlatDMControlEnv` and by the recipe's resume for
Gymnasium's MuJoCo environments (Meta-World among them).
"""

from __future__ import annotations

from typing import Any

__all__ = ["mujoco_integration_state", "load_mujoco_integration_state"]


def mujoco_integration_state(model: Any, data: Any) -> Any:
    """MuJoCo's integration state of ``data`` (``mjSTATE_INTEGRATION``), as a numpy array.

    Everything the next ``mj_step`` depends on (time, positions, velocities, actuator
    activations, controls, warm start, ...): :func:`load_mujoco_integration_state` on a model
    of the same task continues bit for bit. ``model`` and ``data`` are ``mujoco.MjModel`` /
    ``mujoco.MjData`` or their pointers (dm_control's ``physics.model.ptr``).

    Examples:
        >>> import mujoco
        >>> from torchrl_tawm.mujoco_state import load_mujoco_integration_state, mujoco_integration_state
        >>> model = mujoco.MjModel.from_xml_string(
        ...     "<mujoco><worldbody><body><joint/><geom size='.1'/></body></worldbody></mujoco>"
        ... )
        >>> data = mujoco.MjData(model)
        >>> data.qvel[:] = 1.0
        >>> state = mujoco_integration_state(model, data)
        >>> mujoco.mj_step(model, data); after = data.qpos.copy()
        >>> load_mujoco_integration_state(model, data, state); mujoco.mj_step(model, data)
        >>> bool((data.qpos == after).all())
        True
    """
    import mujoco
    import numpy as np

    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    return state


def load_mujoco_integration_state(model: Any, data: Any, state: Any) -> None:
    """Set ``data`` to a :func:`mujoco_integration_state`; derived quantities follow at the next step."""
    import mujoco

    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
