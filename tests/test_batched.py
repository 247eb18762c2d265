"""StackedTAWM: K seeds' TD-MPC2 updates in one vmapped pass, each seed exactly its own model."""

import warnings
from types import SimpleNamespace

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.trainers.algorithms import TdMpc2OptimizationStepper

from torchrl_tawm import StackedTAWM, make_tawm

SEEDS = [0, 1, 2]
B, H = 8, 3


def specs(time_aware: bool) -> SimpleNamespace:
    observations = {"observation": Unbounded(3)}
    if time_aware:
        observations["dt"] = Unbounded(1)
    return SimpleNamespace(
        observation_spec=Composite(**observations),
        full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(1,))),
    )


def sample(generator: torch.Generator) -> TensorDict:
    dt = torch.rand(B, H, 1, generator=generator) * 0.1 + 0.01
    return TensorDict(
        {
            "observation": torch.randn(B, H, 3, generator=generator),
            "action": torch.rand(B, H, 1, generator=generator) * 2 - 1,
            "dt": dt,
            "next": {
                "observation": torch.randn(B, H, 3, generator=generator),
                "reward": torch.randn(B, H, 1, generator=generator),
                "terminated": torch.zeros(B, H, 1, dtype=torch.bool),
                "dt": dt,
            },
        },
        [B, H],
    )


def batches(count: int, k: int = len(SEEDS), seed: int = 5) -> list[TensorDict]:
    generator = torch.Generator().manual_seed(seed)
    return [torch.stack([sample(generator) for _ in range(k)]) for _ in range(count)]


def solo_run(seed: int, time_aware: bool, samples: list[TensorDict]):
    """The recipe's update (TorchRL's stepper, grad_clip 20) of one seed's model alone."""
    torch.manual_seed(seed)
    parts = make_tawm(specs(time_aware), preset="tiny", time_aware=time_aware)
    stepper = TdMpc2OptimizationStepper(parts.loss, *parts.optimizers())
    trainer = SimpleNamespace(loss_module=parts.loss, clip_grad_norm=True, clip_norm=20.0)
    return parts, [stepper.step(trainer, batch) for batch in samples]


def stack(time_aware: bool = True, seeds=SEEDS) -> StackedTAWM:
    return StackedTAWM.from_seeds(specs(time_aware), seeds, preset="tiny", time_aware=time_aware)


def state(parts) -> dict:
    return dict([*parts.loss.named_parameters(), *parts.loss.named_buffers()])


@pytest.mark.parametrize("time_aware", [True, False])
def test_initial_weights_are_the_solo_ones(time_aware):
    stacked = stack(time_aware)
    for index, seed in enumerate(SEEDS):
        torch.manual_seed(seed)
        solo = make_tawm(specs(time_aware), preset="tiny", time_aware=time_aware)
        mine = stacked.state_of(index)
        for name, tensor in state(solo).items():
            assert torch.equal(mine[name], tensor), name


@pytest.mark.parametrize("time_aware", [True, False])
def test_twenty_updates_equal_solo_runs(time_aware):
    samples = batches(20)
    stacked = stack(time_aware)
    metrics = [stacked.update(batch) for batch in samples]
    for index, seed in enumerate(SEEDS):
        parts, solo = solo_run(seed, time_aware, [batch[index] for batch in samples])
        for step, (theirs, mine) in enumerate(zip(solo, metrics, strict=True)):
            for key in ("loss_consistency", "loss_reward", "loss_value", "model_grad_norm"):
                torch.testing.assert_close(
                    mine[key][index], theirs[key], rtol=1e-5, atol=0, msg=f"{key} @ {step}"
                )
            # the policy loss is a mean of terms of both signs, near 0: relative to its terms
            torch.testing.assert_close(
                mine["loss_actor"][index], theirs["loss_actor"], rtol=1e-5, atol=1e-8
            )
        mine = stacked.state_of(index)
        for name, tensor in state(parts).items():
            torch.testing.assert_close(mine[name], tensor, rtol=1e-5, atol=1e-6, msg=name)
    # write_back puts each seed's weights into its own parts
    for index, parts in enumerate(stacked.write_back()):
        for name, tensor in state(parts).items():
            assert torch.equal(tensor, stacked.state_of(index)[name])


def test_a_seed_is_independent_of_the_others():
    samples = batches(3)
    changed = [batch.clone() for batch in samples]
    for batch in changed:
        batch[1] = batches(1, k=1, seed=99)[0][0]
    first, second = stack(), stack()
    with torch.no_grad():  # seed 2's weights differ too
        for tensor in second.params.values():
            tensor[2].mul_(1.5)
    for a, b in zip(samples, changed, strict=True):
        first.update(a)
        second.update(b)
    for index in (0,):
        for name, tensor in first.state_of(index).items():
            assert torch.equal(tensor, second.state_of(index)[name]), name
    assert not torch.equal(
        first.params["world_model.encoder.module.0.weight"][1],
        second.params["world_model.encoder.module.0.weight"][1],
    )


def test_refuses_a_batch_without_the_seed_dimension():
    stacked = stack()
    with pytest.raises(ValueError, match=r"\[K, B, horizon\] with K = 3"):
        stacked.update(batches(1)[0][0])


def test_refuses_a_batch_of_another_k():
    stacked = stack()
    with pytest.raises(ValueError, match="got batch size \\[2, 8, 3\\]"):
        stacked.update(batches(1, k=2)[0])


def test_refuses_parts_of_different_settings():
    torch.manual_seed(0)
    a = make_tawm(specs(True), preset="tiny")
    b = make_tawm(specs(True), preset="tiny", mlp_dim=16)
    with pytest.raises(ValueError, match=r"parts\[1\] differs from parts\[0\] in \['mlp_dim'\]"):
        StackedTAWM([a, b])


def test_refuses_a_non_finite_sample():
    batch = batches(1)[0]
    batch["next", "reward"][1, 0, 0] = float("nan")
    with pytest.raises(ValueError, match="non-finite"):
        stack().update(batch)


def test_no_op_falls_back_to_a_loop_over_the_seeds():
    # vmap warns where an op has no batching rule and it runs one seed at a time (upstream's
    # in-place two-hot encoding and value-scale update did): the stack runs none such
    stacked = stack()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        stacked.update(batches(1)[0])
    fallbacks = [str(w.message) for w in caught if "performance drop" in str(w.message)]
    assert not fallbacks, fallbacks


def test_shared_weights_follow_the_updates_without_a_copy():
    stacked = stack()
    parts = stacked.share_weights()
    for batch in batches(3):
        stacked.update(batch)
    for index, part in enumerate(parts):
        mine = stacked.state_of(index)
        for name, tensor in state(part).items():
            assert torch.equal(tensor, mine[name]), name
            assert tensor.data_ptr() == mine[name].data_ptr(), name
