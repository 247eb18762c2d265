from types import SimpleNamespace

import pytest
import torch
from helpers import dynamics_calls
from tensordict import TensorDict
from torchrl.objectives import TdMpc2Loss
from torchrl.trainers.algorithms import TdMpc2OptimizationStepper

from torchrl_tawm import (
    TAWMLoss,
    TAWMWorldModel,
    make_policy_prior,
    make_q_ensemble,
    tdmpc2_discount,
)

OBS, ACT, LATENT, MLP, B, H = 5, 2, 16, 32, 8, 3


def parts(time_aware=True, seed=0):
    torch.manual_seed(seed)
    wm = TAWMWorldModel(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP, time_aware=time_aware)
    q = make_q_ensemble(LATENT, ACT, mlp_dim=MLP, num_q=3, time_aware=time_aware)
    pi = make_policy_prior(LATENT, ACT, mlp_dim=MLP, time_aware=time_aware)
    return wm, pi, q


def sample(dt=0.05, seed=1, batch=B):
    g = torch.Generator().manual_seed(seed)
    dts = torch.full((batch, H, 1), dt) if isinstance(dt, float) else dt
    return TensorDict(
        {
            "observation": torch.randn(batch, H, OBS, generator=g),
            "action": torch.rand(batch, H, ACT, generator=g) * 2 - 1,
            "dt": dts,
            "next": {
                "observation": torch.randn(batch, H, OBS, generator=g),
                "reward": torch.randn(batch, H, 1, generator=g),
                "terminated": torch.zeros(batch, H, 1, dtype=torch.bool),
                "dt": dts,
            },
        },
        batch_size=[batch, H],
    )


def test_discount_heuristic():
    assert tdmpc2_discount(100) == pytest.approx(0.95)
    assert tdmpc2_discount(200) == pytest.approx(0.975)
    assert tdmpc2_discount(10_000) == pytest.approx(0.995)
    wm, pi, q = parts()
    assert TAWMLoss(wm, pi, q, episode_length=200).discount.item() == pytest.approx(0.975)


def test_baseline_equals_torchrl_loss():
    wm, pi, q = parts(time_aware=False)
    q.q_params.data.apply_(lambda x: x.normal_(0, 0.2))
    q.target_q_params.data.apply_(lambda x: x.normal_(0, 0.2))
    ours, upstream = TAWMLoss(wm, pi, q, discount=0.97), TdMpc2Loss(wm, pi, q, discount=0.97)
    assert not ours.reads_dt and "dt" not in ours.in_keys
    data = sample()
    del data["dt"], data["next", "dt"]
    torch.manual_seed(5)
    a, meta_a = ours.model_loss(data.clone())
    pa, _ = ours.actor_loss_from_latents(meta_a["actor_latents"])
    torch.manual_seed(5)
    b, meta_b = upstream.model_loss(data.clone())
    pb, _ = upstream.actor_loss_from_latents(meta_b["actor_latents"])
    assert torch.equal(a, b) and torch.equal(pa, pb)
    for key in ("loss_consistency", "loss_reward", "loss_value"):
        assert torch.equal(meta_a[key], meta_b[key]), key


def test_dt_reaches_every_call_and_changes_the_loss():
    wm, pi, q = parts()
    loss = TAWMLoss(wm, pi, q)
    seen = {}
    for name, module in (("dyn", wm.dynamics), ("rew", wm.reward_head), ("pi", pi), ("q", q)):
        module.register_forward_pre_hook(
            lambda mod, args, kw, name=name: seen.setdefault(name, []).append(args[0]["dt"]),
            with_kwargs=True,
        )
    dts = torch.tensor([0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0]).reshape(B, 1, 1).expand(B, H, 1)
    total, meta = loss.model_loss(sample(dt=dts.clone()))
    loss.actor_loss_from_latents(meta["actor_latents"])
    assert set(seen) == {"dyn", "rew", "pi", "q"}
    for calls in seen.values():
        for dt in calls:
            torch.testing.assert_close(dt.reshape(B, -1), dts[:, :1, 0].expand(B, dt[0].numel()))
    torch.manual_seed(0)
    a = loss(sample(dt=0.01))
    torch.manual_seed(0)
    b = loss(sample(dt=0.2))
    assert set(a.keys()) == {"loss_consistency", "loss_reward", "loss_value", "loss_pi"}
    assert a["loss_consistency"] != b["loss_consistency"]


def test_discount_as_rate_in_time():
    wm, pi, q = parts()
    # non-uniform online logits (zero-initialized ones make the loss blind to its target)
    q.q_params.data.apply_(lambda x: x.normal_(0, 0.3))
    q.target_q_params.data.apply_(lambda x: x.normal_(0, 0.3))
    values = []
    for ref in (None, 0.05, 0.025):
        loss = TAWMLoss(wm, pi, q, discount=0.9, discount_dt_ref=ref)
        torch.manual_seed(0)
        values.append(loss(sample(dt=0.05))["loss_value"])
    assert torch.equal(values[0], values[1])  # dt == dt_ref: gamma ** 1
    assert values[0] != values[2]


def test_update_reduces_loss_and_gradients_reach_the_right_parameters():
    wm, pi, q = parts()
    loss = TAWMLoss(wm, pi, q)
    data = sample(batch=16)
    # TorchRL's stepper drives the loss unchanged, and the loss drops on a fixed batch
    model_params = list(wm.parameters()) + list(q.q_params.values(True, True))
    stepper = TdMpc2OptimizationStepper(
        loss, torch.optim.Adam(model_params, lr=3e-3), torch.optim.Adam(pi.parameters(), lr=3e-3)
    )
    trainer = SimpleNamespace(loss_module=loss, clip_grad_norm=True, clip_norm=20.0)
    torch.manual_seed(0)
    target_before = q.target_q_params.clone()
    first = stepper.step(trainer, data)["loss_model"]
    for _ in range(30):
        last = stepper.step(trainer, data)["loss_model"]
    assert last < 0.7 * first
    assert (q.target_q_params != target_before).any()  # Polyak-updated, not by gradients

    # (after those updates the zero-initialized output layers pass gradients on)
    # model phase: world model and online Qs learn; target Qs and the prior do not
    model_loss, meta = loss.model_loss(data)
    model_loss.backward()
    for name, p in list(wm.named_parameters()) + list(q.q_params.items(True, True)):
        assert p.grad is not None and p.grad.abs().sum() > 0, name
    for p in q.target_q_params.values(True, True):
        assert p.grad is None
    assert all(p.grad is None for p in pi.parameters())
    wm.zero_grad(set_to_none=True), q.zero_grad(set_to_none=True)
    # actor phase: only the prior learns
    actor_loss, _ = loss.actor_loss_from_latents(meta["actor_latents"])
    actor_loss.backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in pi.parameters())
    assert all(p.grad is None for p in wm.parameters())
    assert all(p.grad is None for p in q.q_params.values(True, True))


def test_set_keys_and_bad_inputs():
    wm, pi, q = parts()
    loss = TAWMLoss(wm, pi, q)
    data = sample()
    data.rename_key_("dt", "time_step")
    data.rename_key_(("next", "dt"), ("next", "time_step"))
    with pytest.raises(KeyError, match="VariableDtTransform"):
        loss(data)
    loss.set_keys(dt="time_step")
    assert "time_step" in loss.in_keys
    loss(data)
    loss = TAWMLoss(wm, pi, q)
    for bad in (0.0, -0.05, float("nan")):
        with pytest.raises(ValueError, match="finite and positive"):
            loss(sample(dt=bad))
    data = sample()
    data["dt"] = torch.full((B, H), 0.05)
    with pytest.raises(ValueError, match="trailing singleton"):
        loss(data)
    with pytest.raises(ValueError, match="either discount or episode_length"):
        TAWMLoss(wm, pi, q, discount=0.9, episode_length=100)


def pendulum_slices(**transform_kwargs):
    """A batch of H-step slices, as the recipe's replay buffer samples them, from 64 Pendulum steps."""
    from torchrl.collectors import Collector
    from torchrl.data import LazyTensorStorage, SliceSampler, TensorDictReplayBuffer
    from torchrl.envs import GymEnv, TransformedEnv

    from torchrl_tawm import LogUniformDt, VariableDtTransform

    env = TransformedEnv(
        GymEnv("Pendulum-v1"),
        VariableDtTransform(LogUniformDt(0.01, 0.2, seed=0), **transform_kwargs),
    )
    env.set_seed(0)
    torch.manual_seed(0)
    collector = Collector(env, None, frames_per_batch=64, total_frames=64)
    data = next(iter(collector)).reshape(-1)
    collector.shutdown()
    buffer = TensorDictReplayBuffer(
        storage=LazyTensorStorage(64),
        sampler=SliceSampler(
            slice_len=H,
            traj_key=("collector", "traj_ids"),
            strict_length=True,
            output_layout="batch_time",
        ),
        batch_size=B * H,
    )
    buffer.extend(data)
    torch.manual_seed(1)
    return buffer.sample()


def test_slices_that_cross_a_dt_change_train_each_step_with_its_own_dt():
    # Δt redrawn every 2 decisions: a replay buffer's slices of H steps cross changes
    batch = pendulum_slices(segment_steps=2)
    dt, next_dt = batch["dt"], batch["next", "dt"]
    assert batch.shape == (B, H)
    # a slice's next Δt is the following transition's Δt, and slices hold several Δt
    torch.testing.assert_close(next_dt[:, :-1], dt[:, 1:], rtol=0, atol=0)
    assert (dt[:, 1:] != dt[:, :-1]).any(1).sum() >= B // 2

    torch.manual_seed(0)
    wm = TAWMWorldModel(3, 1, LATENT, encoder_dim=MLP, mlp_dim=MLP)
    q = make_q_ensemble(LATENT, 1, mlp_dim=MLP, num_q=3)
    pi = make_policy_prior(LATENT, 1, mlp_dim=MLP)
    loss = TAWMLoss(wm, pi, q, discount=0.9, discount_dt_ref=0.05)
    seen = {"dyn": [], "q": [], "discount": []}
    wm.dynamics.register_forward_pre_hook(
        lambda mod, args, kw: seen["dyn"].append(args[0]["dt"].clone()), with_kwargs=True
    )

    def spy(name, method):
        def call(*args, **kwargs):
            seen[name].append((kwargs.get("source"), kwargs.get("dt", args[-1])))
            return method(*args, **kwargs)

        return call

    loss._q_value = spy("q", loss._q_value)
    loss._q_logits = spy("q", loss._q_logits)
    loss._transition_discount = spy("discount", loss._transition_discount)
    loss.model_loss(batch.select("observation", "action", "dt", "next"))
    # the consistency rollout: model step h runs the slice's Δt at h
    assert len(seen["dyn"]) == H
    for h, step_dt in enumerate(seen["dyn"]):
        torch.testing.assert_close(step_dt, dt[:, h], rtol=0, atol=0)
    # the TD targets: the next state's value at its own Δt, each transition discounted by its own
    targets = [d for source, d in seen["q"] if source == "target"]
    assert targets and all(torch.equal(d, next_dt) for d in targets)
    assert len(seen["discount"]) == 1
    torch.testing.assert_close(seen["discount"][0][1], dt, rtol=0, atol=0)
    online = [d for source, d in seen["q"] if source == "online"]
    assert online and torch.equal(online[0], dt)


# -- latency: the action in force for ℓ, then the action for Δt - ℓ ----------------------------
def latency_sample(latency=0.02, dt=0.05):
    data = sample(dt)
    g = torch.Generator().manual_seed(7)
    data.set("latency", torch.full((B, H, 1), latency))
    data.set("prev_action", torch.rand(B, H, ACT, generator=g) * 2 - 1)
    return data


def test_latency_steps_the_model_twice_per_transition():
    wm, pi, q = parts()
    loss = TAWMLoss(wm, pi, q, latency=True)
    assert {"latency", "prev_action"} <= set(loss.in_keys)
    calls = dynamics_calls(wm)
    data = latency_sample()
    loss.model_loss(data)
    assert len(calls) == 2 * H
    for h in range(H):
        (first_action, first_dt), (action, rest) = calls[2 * h], calls[2 * h + 1]
        torch.testing.assert_close(first_action, data["prev_action"][:, h])
        torch.testing.assert_close(first_dt, data["latency"][:, h])
        torch.testing.assert_close(action, data["action"][:, h])
        torch.testing.assert_close(rest, data["dt"][:, h] - data["latency"][:, h])
    plain = TAWMLoss(*parts(), latency=False)(data)
    ours = TAWMLoss(*parts(), latency=True)(data)
    assert not torch.allclose(ours["loss_consistency"], plain["loss_consistency"])
    torch.testing.assert_close(ours["loss_value"], plain["loss_value"])  # Q at the start, full Δt


def test_latency_bad_inputs():
    with pytest.raises(ValueError, match="needs dynamics that read Δt"):
        TAWMLoss(*parts(time_aware=False), latency=True)
    loss = TAWMLoss(*parts(), latency=True)
    with pytest.raises(KeyError, match="needs 'prev_action' in the sample"):
        loss(latency_sample().exclude("prev_action"))
    with pytest.raises(ValueError, match=r"must lie in \(0, Δt\)"):
        loss(latency_sample(latency=0.05))
    with pytest.raises(ValueError, match="must have the shape of 'dt'"):
        loss(latency_sample().set("latency", torch.full((B, H), 0.02)))


def test_latency_trains_on_what_the_transform_collects():
    from torchrl_tawm import Latency, UniformDt

    batch = pendulum_slices(latency=Latency(UniformDt(0.1, 0.6), relative=True, per_step=True))
    # within a slice, the action in force is the previous step's action
    torch.testing.assert_close(batch["prev_action"][:, 1:], batch["action"][:, :-1])
    torch.manual_seed(0)
    wm = TAWMWorldModel(3, 1, LATENT, encoder_dim=MLP, mlp_dim=MLP)
    loss = TAWMLoss(
        wm,
        make_policy_prior(LATENT, 1, mlp_dim=MLP),
        make_q_ensemble(LATENT, 1, mlp_dim=MLP),
        latency=True,
    )
    total, _ = loss.model_loss(batch)
    assert torch.isfinite(total)
