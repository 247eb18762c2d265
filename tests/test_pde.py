"""Tests of the batched PDE control environments (torchrl_tawm.envs.pde).

The parity tests need control-gym 1.0.0, installed without its (outdated) pins:
``pip install --no-deps controlgym==1.0.0`` (it imports numpy, scipy, gymnasium,
matplotlib and torch, all in the ``test`` extra). They are skipped without it, unless
``TAWM_REQUIRE_CONTROLGYM=1`` is set, in which case a missing control-gym fails them.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from torchrl_tawm import FixedDt, LogUniformDt, UniformDt, VariableDtTransform
from torchrl_tawm.envs import (
    PDE_EPISODE_MAX_STEPS,
    PDE_EPISODE_MIN_STEPS,
    PDE_EPISODE_TIME,
    AllenCahnEnv,
    BurgersEnv,
    WaveEnv,
    episode_steps,
    make_pde_env,
)

ENVS = {"burgers": BurgersEnv, "allen_cahn": AllenCahnEnv, "wave": WaveEnv}
# Burgers at control-gym's own integration step (1e-3) keeps the fast tests fast
FAST_KW = {"burgers": {"integration_time": 1e-3}, "allen_cahn": {}, "wave": {}}
# the paper's PDE episodes: 10 s, clipped to [100, 500] decisions
_PDE_LIMITS = {
    "max_time": PDE_EPISODE_TIME,
    "min_steps": PDE_EPISODE_MIN_STEPS,
    "max_steps": PDE_EPISODE_MAX_STEPS,
}


def _actions(n_steps: int, n: int = 1, seed: int = 1) -> np.ndarray:
    # float32-representable, so that both sides see exactly the same action
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n_steps, n, 8)).astype(np.float32).astype(np.float64)


def _run_ours(env, x0: np.ndarray, actions: np.ndarray) -> np.ndarray:
    n = env.batch_size[0]
    env.reset(
        TensorDict({"state": torch.as_tensor(x0).reshape(n, -1)}, [n]),
        set_state=True,
    )
    states = []
    for a in actions:
        env.step(TensorDict({"action": torch.as_tensor(a, dtype=torch.float32)}, [n]))
        states.append(env.state.numpy().copy())
    return np.stack(states)  # [T, n, n_state]


def _run_controlgym(cg, actions: np.ndarray) -> np.ndarray:
    states = []
    for a in actions:
        cg.step(a[0])
        states.append(cg.state.copy())
    return np.stack(states)[:, None]


def _rel_err(ours: np.ndarray, ref: np.ndarray) -> float:
    return float((np.linalg.norm(ours - ref, axis=-1) / np.linalg.norm(ref, axis=-1)).max())


class _ZeroNoise:
    """control-gym draws its zero-covariance noises with ``multivariate_normal``, an SVD per
    draw (most of its step time on Allen-Cahn); with the covariances at 0 they are zeros."""

    def __init__(self, rng):
        self._rng = rng

    def multivariate_normal(self, mean, cov):
        assert not np.any(cov)
        return np.zeros_like(mean)

    def __getattr__(self, name):
        return getattr(self._rng, name)


def _import_controlgym():
    if os.environ.get("TAWM_REQUIRE_CONTROLGYM", "0") not in ("", "0"):
        import controlgym  # must be there: fail loudly rather than skip

        return controlgym
    return pytest.importorskip("controlgym")


def _controlgym(task, **kw):
    controlgym = _import_controlgym()
    cg = controlgym.make(task, sensor_noise_cov=0.0, seed=0, **kw)
    cg.reset(seed=0)
    cg.rng = _ZeroNoise(cg.rng)
    return cg


def _parity(task, dt, n_steps=50, cg_dt=None, **kw):
    cg = _controlgym(task, sample_time=cg_dt or dt, **kw)
    x0 = cg.state.copy()
    actions = _actions(n_steps)
    ref = _run_controlgym(cg, actions)
    env = ENVS[task](batch_size=1, sample_time=dt, sensor_noise=False, seed=0, **kw)
    ours = _run_ours(env, x0, actions)
    return _rel_err(ours, ref)


# ---------------------------------------------------------------- parity
class TestParity:
    @pytest.mark.parametrize("dt", [0.1, 0.05, 0.2])
    def test_wave(self, dt):
        # at a non-default Δt, against a control-gym env *constructed* with that Δt
        assert _parity("wave", dt) < 1e-6

    def test_wave_controlgym_ignores_later_dt(self):
        """control-gym's bug: setting sample_time after construction keeps the old physics."""
        cg = _controlgym("wave")
        cg.sample_time = 0.05
        x0 = cg.state.copy()
        actions = _actions(10)
        ref = _run_controlgym(cg, actions)
        at_default = _run_ours(WaveEnv(sample_time=0.1, sensor_noise=False), x0, actions)
        at_new = _run_ours(WaveEnv(sample_time=0.05, sensor_noise=False), x0, actions)
        assert _rel_err(at_default, ref) < 1e-6  # control-gym still runs at Δt = 0.1
        assert _rel_err(at_new, ref) > 1e-2  # ours follows the Δt asked for

    @pytest.mark.parametrize("dt", [0.01, 0.02])
    def test_allen_cahn(self, dt):
        # control-gym's integration step, passed to both (ours defaults to 1e-2)
        assert _parity("allen_cahn", dt, integration_time=1e-3) < 1e-6

    @pytest.mark.slow
    def test_allen_cahn_slow(self):
        assert _parity("allen_cahn", 0.05, integration_time=1e-3) < 1e-6

    @pytest.mark.parametrize("dt", [0.05, 0.1, 0.2])
    def test_burgers_coarse_step(self, dt):
        # control-gym's default integration step, and ours
        assert _parity("burgers", dt, integration_time=1e-3) < 1e-6

    def test_burgers(self):
        # TAWM's integration step: 500 ETDRK4 steps per decision
        assert _parity("burgers", 0.05, integration_time=1e-4) < 1e-6

    @pytest.mark.slow
    @pytest.mark.parametrize("dt", [0.1, 0.2])
    def test_burgers_slow(self, dt):
        assert _parity("burgers", dt, integration_time=1e-4) < 1e-6

    def test_floor_division_fixed(self):
        """control-gym takes int(0.03 // 1e-3) = 29 steps; we take 30."""
        assert 0.03 // 1e-3 == 29
        # ours at 0.03 == control-gym at a sample time that floors to 30
        kw = {"integration_time": 1e-3}
        assert _parity("allen_cahn", 0.03, n_steps=10, cg_dt=0.03 + 1e-12, **kw) < 1e-6
        assert _parity("allen_cahn", 0.03, n_steps=10, **kw) > 1e-4

    def test_compat_observation_and_reward(self):
        """controlgym_compat=True returns control-gym's lagged observation and reward."""
        cg = _controlgym("wave")
        obs0, _ = cg.reset(seed=0)
        env = WaveEnv(sensor_noise=False, controlgym_compat=True)
        td = env.reset(TensorDict({"state": torch.as_tensor(cg.state)[None]}, [1]), set_state=True)
        np.testing.assert_allclose(td["observation"][0].numpy(), obs0, rtol=1e-6, atol=1e-6)
        for a in _actions(5):
            obs, rew, *_ = cg.step(a[0])
            out = env.step(TensorDict({"action": torch.as_tensor(a, dtype=torch.float32)}, [1]))
            nxt = out["next"]
            np.testing.assert_allclose(nxt["observation"][0].numpy(), obs, rtol=1e-5, atol=1e-5)
            assert nxt["reward"].item() == pytest.approx(rew, rel=1e-6)


# ------------------------------------------------- accuracy of the default step
#: the paper's evaluation grid of Δt (s)
EVAL_DTS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 0.75, 1.0)
#: the bound on the default integration step's error against h = 1e-4 (docs/pde.md): the
#: max over an episode of the relative L2 state error, and the return's relative error
EPISODE_RTOL = 1e-3
#: control-gym's own (TAWM's) integration step, the reference
REFERENCE_STEP = {"burgers": 1e-4, "allen_cahn": 1e-4}
# for whole episodes (5 to 100 s, at most 1M steps of 1e-4), a reference within 1e-8 of h = 1e-4
# over every episode of the grid (docs/pde.md's table: Burgers 2e-4 5.4e-9, Allen-Cahn 1e-3
# 2.2e-11), five times (Burgers) and ten times (Allen-Cahn) cheaper, against a bound of 1e-3
EPISODE_REFERENCE_STEP = {"burgers": 2e-4, "allen_cahn": 1e-3}


def _episodes(task: str, h: float, decisions: dict[float, int], n_states: int = 1):
    """States after each decision and returns at each Δt, integrated with step ``h``.

    Seeded initial states and uniform actions (the same for every ``h``), sensor noise off;
    the Δt of equal decision counts run as one batch, each element at its own Δt.
    """
    groups: dict[int, list[float]] = {}
    for dt, n_dec in decisions.items():
        groups.setdefault(n_dec, []).append(dt)
    out = {}
    for n_dec, dts in groups.items():
        n = len(dts) * n_states
        env = ENVS[task](batch_size=n, integration_time=h, sensor_noise=False, seed=0)
        env.reset()
        env.set_sample_time(torch.tensor(dts, dtype=torch.float64).repeat_interleave(n_states))
        gen = torch.Generator().manual_seed(1)
        states, returns = [], torch.zeros(n, dtype=torch.float64)
        for a in torch.rand(n_dec, n, 8, generator=gen) * 2 - 1:
            env.step(TensorDict({"action": a}, [n]))
            states.append(env.state)
            # the reward -(|x'|² + |a|²), in float64
            returns -= states[-1].square().sum(-1) + a.double().square().sum(-1)
        states = torch.stack(states)
        for i, dt in enumerate(dts):
            rows = slice(i * n_states, (i + 1) * n_states)
            out[dt] = (states[:, rows], returns[rows])
    return out


def _episode_errors(
    task: str, decisions: dict[float, int], reference: dict[str, float] = REFERENCE_STEP
) -> dict[float, tuple[float, float]]:
    """``{Δt: (max relative state error, return's relative error)}`` of the default step."""
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(1)  # small batches: multi-threaded FFTs stall on shared cores
        default = _episodes(task, ENVS[task]().integration_time, decisions)
        ref = _episodes(task, reference[task], decisions)
    finally:
        torch.set_num_threads(threads)
    errors = {}
    for dt, (x, r) in default.items():
        x_ref, r_ref = ref[dt]
        state_err = ((x - x_ref).norm(dim=-1) / x_ref.norm(dim=-1)).max().item()
        errors[dt] = (state_err, ((r - r_ref).abs() / r_ref.abs()).max().item())
    return errors


class TestDefaultStepAccuracy:
    """The default integration step against control-gym's h = 1e-4 at every Δt of the grid.

    The reference is ours at h = 1e-4 in float64, which TestParity checks against
    control-gym to 1e-6 per decision.
    """

    @pytest.mark.parametrize("task", ["burgers", "allen_cahn"])
    def test_first_second(self, task):
        # the first decisions of each Δt: 10 of the small Δt, 1 of the large (<= 1 s each)
        decisions = {dt: 10 if dt <= 0.1 else 1 for dt in EVAL_DTS}
        errors = _episode_errors(task, decisions)
        assert max(max(e) for e in errors.values()) < EPISODE_RTOL, errors

    @pytest.mark.slow
    @pytest.mark.parametrize("task", ["burgers", "allen_cahn"])
    def test_whole_episodes(self, task):
        # the paper's episodes: clip(ceil(10 s / Δt), 100, 500) decisions (5 to 100 s)
        decisions = {dt: episode_steps(dt) for dt in EVAL_DTS}
        errors = _episode_errors(task, decisions, EPISODE_REFERENCE_STEP)
        assert max(max(e) for e in errors.values()) < EPISODE_RTOL, errors


class TestBurgersStability:
    """Burgers' step is halved where its Courant number h max|u| / Δx would exceed 0.5."""

    def _pulses(self, amplitudes, **kw):
        env = BurgersEnv(batch_size=len(amplitudes), sensor_noise=False, seed=0, **kw)
        spread = torch.full((len(amplitudes),), 0.05, dtype=torch.float64)
        x0 = env.initial_state(torch.tensor(amplitudes, dtype=torch.float64), spread)
        env.reset(TensorDict({"state": x0}, [len(amplitudes)]), set_state=True)
        return env, x0

    def test_halving_is_the_finer_step(self):
        # Courant numbers 0.28, 0.77 and 1.5 at h = 1e-3: 0, 1 and 2 halvings
        env, x0 = self._pulses([1.1, 3.0, 6.0], sample_time=0.02)
        assert env._step_halvings(env.state).tolist() == [0, 1, 2]
        actions = _actions(2, 3)
        batched = _run_ours(env, x0.numpy(), actions)
        for i, h in enumerate([1e-3, 5e-4, 2.5e-4]):
            single = BurgersEnv(
                sample_time=0.02, integration_time=h, max_courant=None, sensor_noise=False
            )
            ours = _run_ours(single, x0[i : i + 1].numpy(), actions[:, i : i + 1])
            np.testing.assert_allclose(batched[:, i], ours[:, 0], rtol=1e-10, atol=1e-12)

    def test_steep_pulse_stays_finite(self):
        # an amplitude-6 pulse: the fixed step h = 1e-3 blows up in one decision
        fixed, _ = self._pulses([6.0], sample_time=0.2, max_courant=None)
        td = fixed.step(TensorDict({"action": torch.zeros(1, 8)}, [1]))["next"]
        assert td["blown_up"].all()
        guarded, _ = self._pulses([6.0], sample_time=0.2)
        td = guarded.step(TensorDict({"action": torch.zeros(1, 8)}, [1]))["next"]
        assert not td["blown_up"].any() and guarded.state.abs().max() < 6

    def test_bad_max_courant(self):
        for bad in (0.0, -1.0, math.nan):
            with pytest.raises(ValueError, match="max_courant must be positive or None"):
                BurgersEnv(max_courant=bad)


# --------------------------------------------------------------- numerics
class TestSubsteps:
    def test_partial_step(self):
        """A Δt that is not a multiple of h ends with a partial step, not a dropped one."""
        x0 = AllenCahnEnv().initial_state(torch.tensor([0.05])).numpy()
        actions = _actions(5)
        coarse = AllenCahnEnv(  # 12 steps + 0.5e-3
            sample_time=0.0125, integration_time=1e-3, sensor_noise=False
        )
        fine = AllenCahnEnv(sample_time=0.0125, integration_time=2.5e-4, sensor_noise=False)
        assert coarse._plan_dt is None
        a, b = _run_ours(coarse, x0, actions), _run_ours(fine, x0, actions)
        assert coarse._plan.partials[0].tolist() == [0]
        assert fine._plan.partials is None
        assert _rel_err(a, b) < 1e-6
        # dropping the partial step would lose 4% of the interval
        dropped_env = AllenCahnEnv(sample_time=0.012, integration_time=1e-3, sensor_noise=False)
        dropped = _run_ours(dropped_env, x0, actions)
        assert _rel_err(dropped, b) > 1e-3

    @pytest.mark.parametrize("task", ["burgers", "allen_cahn", "wave"])
    def test_per_element_dt(self, task):
        """A batch with one Δt per element equals the elements run one by one."""
        cls, kw = ENVS[task], FAST_KW[task]
        dts = [0.02, 0.05, 0.01, 0.0125, 0.0137]  # the last two end with a partial step
        env = cls(batch_size=len(dts), sensor_noise=False, seed=0, **kw)
        env.reset()
        x0 = env.state.numpy()
        env.set_sample_time(torch.tensor(dts, dtype=torch.float64))
        actions = _actions(4, len(dts))
        batched = _run_ours(env, x0, actions)
        for i, dt in enumerate(dts):
            single = cls(batch_size=1, sample_time=dt, sensor_noise=False, **kw)
            ours = _run_ours(single, x0[i : i + 1], actions[:, i : i + 1])
            np.testing.assert_allclose(batched[:, i], ours[:, 0], rtol=1e-10, atol=1e-12)

    def test_sample_time_read_at_every_step(self):
        env = WaveEnv(batch_size=2, sensor_noise=False, seed=0)
        env.reset()
        env.sample_time[1] = 0.5  # the attribute adapter writes in place
        env.rand_step()
        assert set(env._propagators) == {0.1, 0.5}
        env.sample_time[:] = 0.5
        env.rand_step()
        assert env._plan[0] == "shared"

    @pytest.mark.parametrize("task", ["burgers", "allen_cahn"])
    def test_matmul_path_matches_fft_path(self, task):
        """Small batches may evaluate the nonlinearity by matrix products instead of FFTs."""
        env = ENVS[task](batch_size=2, sensor_noise=False, seed=0, **FAST_KW[task])
        env.reset()
        x0 = env.state.numpy()
        actions = _actions(3, 2)
        threads = torch.get_num_threads()
        try:
            torch.set_num_threads(1)
            env.matmul_max_batch = 2
            by_matmul = _run_ours(env, x0, actions)
            env.matmul_max_batch = 0
            by_fft = _run_ours(env, x0, actions)
        finally:
            torch.set_num_threads(threads)
        assert _rel_err(by_matmul, by_fft) < 1e-12

    @pytest.mark.parametrize("task", ["burgers", "allen_cahn", "wave"])
    def test_float32_physics(self, task):
        cls, kw = ENVS[task], FAST_KW[task]
        ref = cls(batch_size=2, sensor_noise=False, seed=0, **kw)
        ref.reset()
        x0 = ref.state.numpy()
        actions = _actions(50, 2)
        fast = cls(batch_size=2, sensor_noise=False, physics_dtype=torch.float32, **kw)
        check_env_specs(fast, seed=0)
        assert _rel_err(_run_ours(fast, x0, actions), _run_ours(ref, x0, actions)) < 1e-4
        assert fast.state.dtype == torch.float32

    def test_caches_are_bounded(self):
        env = WaveEnv(batch_size=2)
        env._propagators.maxsize = 4
        env.reset()
        for dt in np.linspace(0.01, 1.0, 10):
            env.set_sample_time(float(dt))
            env.rand_step()
        assert len(env._propagators) == 4
        assert float(np.linspace(0.01, 1.0, 10)[-1]) in env._propagators

    def test_wave_propagator_semigroup(self):
        env = WaveEnv()
        a = env.propagator(0.3) @ env.propagator(0.2)
        torch.testing.assert_close(a, env.propagator(0.5), rtol=0, atol=1e-10)
        assert set(env._propagators) == {0.2, 0.3, 0.5}

    def test_substep_counts(self):
        env = BurgersEnv(batch_size=3, integration_time=1e-4)
        # float32 values (as a "dt" entry holds them) are multiples within rounding
        env.set_sample_time(torch.tensor([0.01, 0.02, 0.05], dtype=torch.float32))
        env.reset()
        env.rand_step()
        # control-gym's floor division would give 99, 199 (and 500)
        assert [s for _, s in env._plan.segments] == [100, 100, 300]
        assert env._plan.partials is None
        env.set_sample_time(torch.tensor([0.01, 0.02, 0.05], dtype=torch.float64))
        env.rand_step()
        assert [s for _, s in env._plan.segments] == [100, 100, 300]
        assert env._plan.partials is None


# ----------------------------------------------------- specs and interface
class TestInterface:
    @pytest.mark.parametrize("task", ["burgers", "allen_cahn", "wave"])
    @pytest.mark.parametrize("batch_size", [1, [4], [2, 3]])
    def test_specs(self, task, batch_size):
        env = ENVS[task](batch_size=batch_size, seed=0, **FAST_KW[task])
        check_env_specs(env, seed=0)

    @pytest.mark.parametrize("task", ["burgers", "allen_cahn", "wave"])
    def test_specs_options(self, task):
        env = ENVS[task](
            batch_size=2,
            seed=0,
            return_state=True,
            write_dt=True,
            action_limit=None,
            max_steps=3,
            controlgym_compat=True,
            **FAST_KW[task],
        )
        check_env_specs(env, seed=0)
        td = env.rollout(5, break_when_any_done=False)
        assert td["next", "truncated"][:, 2].all() and not td["next", "truncated"][:, 1].any()
        assert td["dt"].dtype == torch.float32

    def test_seed_determinism(self):
        def run():
            env = AllenCahnEnv(batch_size=3, seed=123)
            torch.manual_seed(0)
            return env.rollout(4)

        a, b = run(), run()
        torch.testing.assert_close(a["next", "observation"], b["next", "observation"])
        torch.testing.assert_close(a["observation"], b["observation"])

    def test_initial_state_distribution(self):
        env = BurgersEnv(batch_size=512, seed=0)
        env.reset()
        x = env.state
        amp = x.max(-1).values
        assert 0.9 <= amp.min() and amp.max() <= 1.1
        assert x.argmax(-1).eq(128).all()  # centred pulse
        wave = WaveEnv(batch_size=16, seed=0)
        wave.reset()
        assert wave.state[:, 100:].abs().max() == 0  # at rest
        ac = AllenCahnEnv(batch_size=512, seed=0)
        ac.reset()
        offset = ac.state[:, 128]  # x = 0 at the centre
        assert -0.1 <= offset.min() and offset.max() <= 0.1

    def test_sensor_noise(self):
        env = WaveEnv(batch_size=4096, seed=0)
        td = env.reset()
        noise = td["observation"].double() - env.state[:, env.sensor_index]
        assert noise.var().item() == pytest.approx(0.25, rel=0.05)
        quiet = WaveEnv(batch_size=2, seed=0, sensor_noise=False)
        td = quiet.reset()
        torch.testing.assert_close(
            td["observation"].double(), quiet.state[:, quiet.sensor_index], rtol=0, atol=1e-6
        )

    def test_reward_post_step(self):
        env = WaveEnv(batch_size=2, sensor_noise=False, seed=0)
        env.reset()
        td = env.rand_step()
        x = env.state
        a = td["action"].double()
        expected = -(x.square().sum(-1) + a.square().sum(-1))
        torch.testing.assert_close(
            td["next", "reward"].squeeze(-1).double(), expected, rtol=1e-6, atol=1e-4
        )
        torch.testing.assert_close(
            td["next", "observation"].double(), x[:, env.sensor_index], rtol=0, atol=1e-5
        )

    def test_partial_reset(self):
        env = AllenCahnEnv(batch_size=3, seed=0)
        td = env.reset()
        td = env.rand_step(td)
        before = env.state
        td = td["next"].clone()
        td["_reset"] = torch.tensor([[False], [True], [False]])
        env.reset(td)
        after = env.state
        torch.testing.assert_close(after[[0, 2]], before[[0, 2]])
        assert not torch.equal(after[1], before[1])
        assert env._step_count.tolist() == [1, 0, 1]

    def test_reset_dt_argument(self):
        env = BurgersEnv(batch_size=3, integration_time=1e-3)
        env.reset(TensorDict({"dt": torch.tensor([[0.01], [0.2], [0.5]])}, [3]))
        torch.testing.assert_close(
            env.sample_time, torch.tensor([0.01, 0.2, 0.5], dtype=torch.float64)
        )
        td = TensorDict(
            {"dt": torch.full((3, 1), 0.1), "_reset": torch.tensor([[True], [False], [False]])},
            [3],
        )
        td.update(env.reset())
        env.reset(td)
        assert env.sample_time.tolist() == pytest.approx([0.1, 0.2, 0.5])

    def test_set_sample_time_mask(self):
        env = WaveEnv(batch_size=3)
        env.set_sample_time(0.5, mask=torch.tensor([True, False, True]))
        assert env.sample_time.tolist() == pytest.approx([0.5, 0.1, 0.5])
        env.set_sample_time(torch.tensor([0.2, 0.3]), mask=torch.tensor([[False], [True], [True]]))
        assert env.sample_time.tolist() == pytest.approx([0.5, 0.2, 0.3])
        assert env.sample_time.dtype == torch.float64

    def test_make_pde_env_and_configs(self):
        yaml = pytest.importorskip("yaml")
        root = Path(__file__).resolve().parents[1] / "examples" / "config" / "env"
        for task in ["burgers", "allen-cahn", "wave"]:
            cfg = yaml.safe_load((root / f"pde-{task}.yaml").read_text())
            assert cfg["kind"] == "pde"
            assert cfg["dt_min"] == 0.01 and cfg["dt_max"] == 1.0
            assert cfg["default_dt"] in cfg["eval_dts"]
            # the recipe's episode fields are the library's constants
            assert cfg["episode_time"] == PDE_EPISODE_TIME
            assert cfg["episode_min_steps"] == PDE_EPISODE_MIN_STEPS
            assert cfg["episode_max_steps"] == PDE_EPISODE_MAX_STEPS
            # the recipe passes the environment's arguments only
            env = make_pde_env(cfg["task"], num_envs=2, default_dt=cfg["default_dt"])
            assert type(env) is ENVS[cfg["task"]]
            assert env.sample_time.tolist() == pytest.approx([cfg["default_dt"]] * 2)
            # and the transform takes the Δt range and the episode limit
            sampler = LogUniformDt(cfg["dt_min"], cfg["dt_max"], seed=0)
            env = TransformedEnv(env, VariableDtTransform(sampler, **_PDE_LIMITS))
            td = env.reset()
            assert env.transform.adapter.attribute == "sample_time"
            torch.testing.assert_close(
                env.base_env.sample_time, td["dt"].squeeze(-1).double(), rtol=0, atol=0
            )
        with pytest.raises(ValueError, match="Unknown PDE task"):
            make_pde_env("heat")

    def test_make_pde_env_refuses_recipe_fields(self):
        with pytest.raises(TypeError, match=r"'dt_max', 'episode_time'.*BurgersEnv does not take"):
            make_pde_env("burgers", dt_max=1.0, episode_time=10.0)
        with pytest.raises(TypeError, match="sample_tim"):
            make_pde_env("wave", sample_tim=0.1)

    def test_make_pde_env_contract(self):
        # positional (task, num_envs, device) still works
        env = make_pde_env("pde-allen-cahn", 3, "cpu", seed=5, default_dt=0.02)
        assert env.batch_size == (3,) and env.sample_time.tolist() == [0.02] * 3
        # the bare simulator: no "dt", no truncation
        assert "dt" not in env.observation_spec.keys()
        assert env.max_steps is None
        td = env.rollout(3)
        assert not td["next", "truncated"].any()
        # seed= seeds the environment as env.set_seed does
        seeded = make_pde_env("allen_cahn", num_envs=3, seed=5)
        other = make_pde_env("allen_cahn", num_envs=3)
        other.set_seed(5)
        torch.testing.assert_close(seeded.reset(), other.reset(), rtol=0, atol=0)

    @pytest.mark.parametrize(
        "sampler, value",
        [
            (UniformDt(1e-5, 2.0), "1e-05"),
            (LogUniformDt(0.01, 20.0), "20.0"),
            (FixedDt(50.0), "50.0"),
        ],
    )
    def test_transform_refuses_dt_outside_range(self, sampler, value):
        """The range check make_pde_env did on the recipe's dt_min/dt_max is the transform's."""
        env = TransformedEnv(make_pde_env("burgers", num_envs=2), VariableDtTransform(sampler))
        with pytest.raises(ValueError, match=rf"Δt={value}.* outside the range \[0\.0001, 10\.0\]"):
            env.reset()

    def test_transform_refuses_dt_outside_narrowed_range(self):
        env = make_pde_env("wave", num_envs=2, dt_range=(0.01, 1.0))
        env = TransformedEnv(env, VariableDtTransform(UniformDt(0.001, 2.0)))
        with pytest.raises(ValueError, match=r"outside the range \[0\.01, 1\.0\] s"):
            env.reset()

    def test_episode_steps(self):
        dts = (0.01, 0.02, 0.03, 0.05, 0.07, 0.1, 1.0)
        # ceil(10 / Δt) clipped to [100, 500]: 0.03 s and 0.07 s round up (int() gave 333, 142)
        assert [episode_steps(dt) for dt in dts] == [500, 500, 334, 200, 143, 100, 100]
        # a float32 Δt that divides 10 s within rounding is not cut short (int() gave 199)
        assert episode_steps(float(torch.tensor(0.05, dtype=torch.float32))) == 200
        assert episode_steps(0.03, 3.0, 10, 50) == 50
        with pytest.raises(ValueError, match="finite and positive"):
            episode_steps(0.0)

    @pytest.mark.parametrize("dt", [0.03, 0.05, 0.07, 0.25])
    def test_episode_steps_is_where_the_transform_truncates(self, dt):
        env = make_pde_env("wave", num_envs=1, seed=0)
        env = TransformedEnv(env, VariableDtTransform(FixedDt(dt), **_PDE_LIMITS))
        td = env.rollout(1000)
        assert td.shape == (1, episode_steps(dt))
        assert td["next", "truncated"][0, -1].item() and not td["next", "done"][0, :-1].any()

    def test_elements_end_episodes_apart_and_redraw_their_own_dt(self):
        # episodes of max_time at different Δt end at different steps: each reset is partial
        env = make_pde_env("wave", num_envs=3, seed=0)
        env = TransformedEnv(env, VariableDtTransform(LogUniformDt(0.05, 0.2), max_time=1.0))
        env.set_seed(0)
        td = env.rollout(30, break_when_any_done=False)
        ends = td["next", "truncated"].squeeze(-1)
        assert ends.any(1).all() and not (ends == ends[:1]).all()  # each ends, not together
        dts = td["dt"].squeeze(-1)
        sample_time = env.base_env.sample_time
        for i in range(3):
            last = int(ends[i].nonzero()[-1]) + 1  # the first step of the element's last episode
            assert torch.allclose(dts[i, last:].double(), sample_time[i].expand(30 - last))
            assert dts[i, last:].unique().numel() == 1
        assert sample_time.unique().numel() == 3  # every element drew its own


# -------------------------------------------------------------- bad input
class TestErrors:
    @pytest.mark.parametrize("task", ["burgers", "allen_cahn", "wave"])
    def test_bad_actions(self, task):
        env = ENVS[task](batch_size=2, **FAST_KW[task])
        env.reset()
        with pytest.raises(ValueError, match="shape"):
            env.step(TensorDict({"action": torch.zeros(2, 7)}, [2]))
        for bad in (math.nan, math.inf, -math.inf):
            a = torch.zeros(2, 8)
            a[1, 3] = bad
            with pytest.raises(ValueError, match="NaN or infinite"):
                env.step(TensorDict({"action": a}, [2]))

    @pytest.mark.parametrize("dt", [0.0, -0.1, math.nan, math.inf, 1e-7, 100.0])
    def test_bad_dt(self, dt):
        env = AllenCahnEnv(batch_size=2)
        with pytest.raises(ValueError, match="dt_range"):
            env.set_sample_time(dt)
        with pytest.raises(ValueError, match="dt_range"):
            env.set_sample_time(torch.tensor([0.01, dt]))
        with pytest.raises(ValueError, match="dt_range"):
            AllenCahnEnv(sample_time=dt)
        env.reset()
        env.sample_time[0] = dt  # written in place, bypassing set_sample_time
        with pytest.raises(ValueError, match="dt_range"):
            env.rand_step()
        with pytest.raises(ValueError, match="dt_range"):
            env.reset(TensorDict({"dt": torch.full((2, 1), dt)}, [2]))

    def test_set_state_needs_state(self):
        env = WaveEnv()
        with pytest.raises(KeyError, match="state"):
            env.reset(TensorDict({}, [1]), set_state=True)

    @pytest.mark.parametrize("task", ["burgers", "allen_cahn", "wave"])
    def test_blow_up_terminates(self, task):
        env = ENVS[task](batch_size=2, action_limit=None, seed=0, **FAST_KW[task])
        td = env.reset()
        state = env.state
        state[1] = 1e300  # overflows on the next step
        env.reset(TensorDict({"state": state}, [2]), set_state=True)
        td = env.step(TensorDict({"action": torch.zeros(2, 8)}, [2]))["next"]
        assert td["terminated"].tolist() == [[False], [True]]
        assert td["done"].tolist() == [[False], [True]]
        assert td["blown_up"].tolist() == [[False], [True]]
        assert torch.isfinite(td["observation"]).all()
        assert td["reward"][1].item() == env.blowup_reward
        assert torch.isfinite(td["reward"]).all()
