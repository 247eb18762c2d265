"""StackedPlanner: K seeds' MPPI searches in one vmapped pass, each seed planned by its own model."""

import warnings

import pytest
import torch
from tensordict import TensorDict
from test_batched import specs  # the Pendulum-sized specs, with "dt" when time-aware
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_tawm import StackedPlanner, StackedTAWM, make_tawm

SEEDS = [0, 1, 2]
E = 4  # environments per seed
CALLS = 6
PREV_MEAN = "_tdmpc2_prev_mean"


def perturb(module: torch.nn.Module, seed: int, scale: float = 0.1) -> None:
    """Move every weight of ``module``: TD-MPC2 initialises the reward and Q heads' last layers to
    zero, so a fresh model values every plan alike and plans from the noise alone, whatever its
    other weights; a test of whose weights plan which seed needs models that tell plans apart."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for tensor in module.parameters():
            tensor.add_(scale * torch.randn(tensor.shape, generator=generator))


def build(time_aware: bool = True, seeds=SEEDS, scale: float = 0.1, **kwargs):
    """Seed s's parts as `torch.manual_seed(s); make_tawm(...)` (weights then moved by ``scale``),
    and its stream after building."""
    parts, generators = [], []
    with torch.random.fork_rng(devices=[]):
        for seed in seeds:
            torch.manual_seed(seed)
            parts.append(
                make_tawm(specs(time_aware), preset="tiny", time_aware=time_aware, **kwargs)
            )
            generators.append(torch.Generator().set_state(torch.get_rng_state()))
    for seed, part in zip(seeds, parts, strict=True):
        perturb(part.planner, 100 + seed, scale)
    return parts, generators


def observations(k: int, calls: int = CALLS, seed: int = 7) -> list[TensorDict]:
    """Per call, K seeds' environment inputs [K, E] (one episode start, then its steps)."""
    generator = torch.Generator().manual_seed(seed)
    tds = []
    for call in range(calls):
        is_init = torch.full((k, E), call == 0)
        is_init[:, 0] = call % 2 == 0  # one environment resets every other call
        tds.append(
            TensorDict(
                {
                    "observation": torch.randn(k, E, 3, generator=generator),
                    "dt": torch.rand(k, E, 1, generator=generator) * 0.09 + 0.01,
                    "is_init": is_init.unsqueeze(-1),
                },
                [k, E],
            )
        )
    return tds


def stacked_run(stacked: StackedPlanner, inputs: list[TensorDict]) -> list[TensorDict]:
    """Consecutive stacked calls, each warm-started from the previous fitted means."""
    outputs, prev_mean = [], None
    for td in inputs:
        td = td.clone()
        if prev_mean is not None:
            td[PREV_MEAN] = prev_mean
        out = stacked(td)
        prev_mean = out["next", PREV_MEAN]
        outputs.append(out)
    return outputs


def solo_run(planner, generator: torch.Generator, inputs: list[TensorDict], k: int):
    """Seed k's planner alone on its environments, the global generator in generator k's state."""
    outputs, prev_mean = [], None
    with torch.random.fork_rng(devices=[]):
        torch.set_rng_state(generator.get_state())
        for td in inputs:
            td = td[k].clone()
            if prev_mean is not None:
                td[PREV_MEAN] = prev_mean
            out = planner(td)
            prev_mean = out["next", PREV_MEAN]
            outputs.append(out)
        state = torch.get_rng_state()
    return outputs, state


def assert_close(mine: torch.Tensor, solo: torch.Tensor, what: str, tol: float = 1e-5) -> None:
    torch.testing.assert_close(mine, solo, rtol=tol, atol=tol, msg=lambda m: f"{what}: {m}")


# Not bitwise: the batched GEMMs round differently (1.8e-7 already in the encoder's output), and
# MPPI amplifies that through the elites' softmax weights, the std's square root and the warm
# start carried over calls. Weights moved by 0.1 (values about 0.6) keep it under 2.4e-7 over
# six calls; by 0.3 (values about 3.5, spread 1) it reached 1.8e-5 by the second call.
@pytest.mark.parametrize("time_aware", [True, False])
@pytest.mark.parametrize("mpc", [True, False])
@pytest.mark.parametrize("exploration", [ExplorationType.RANDOM, ExplorationType.DETERMINISTIC])
@pytest.mark.parametrize(("scale", "tol"), [(0.1, 1e-5), (0.3, 1e-4)])
def test_stacked_plans_equal_solo_plans(time_aware, mpc, exploration, scale, tol):
    parts, generators = build(time_aware, mpc=mpc, scale=scale)
    initial = [generator.get_state() for generator in generators]
    stacked = StackedPlanner([part.planner for part in parts], generators=generators)
    inputs = observations(len(SEEDS))
    with set_exploration_type(exploration):
        mine = stacked_run(stacked, inputs)
        for k, part in enumerate(parts):
            solo, solo_state = solo_run(
                part.planner, torch.Generator().set_state(initial[k]), inputs, k
            )
            for call, (out, ref) in enumerate(zip(mine, solo, strict=True)):
                for key in ("action", ("next", PREV_MEAN)):
                    assert_close(out[key][k], ref[key], f"seed {k}, call {call}, {key}", tol)
            # the same draws, bit for bit: each stream has moved on by what the solo one drew
            assert torch.equal(generators[k].get_state(), solo_state), k
    if mpc:  # the search moves the fitted means off zero
        assert mine[-1]["next", PREV_MEAN].abs().sum() > 0


def test_changing_one_seed_leaves_the_others_bitwise_unchanged():
    parts, generators = build()
    states = [generator.get_state() for generator in generators]
    inputs = observations(len(SEEDS), calls=2)
    reference = stacked_run(
        StackedPlanner([p.planner for p in parts], generators=generators), inputs
    )

    perturb(parts[1].planner, 999)
    generators = [torch.Generator().set_state(state) for state in states]
    changed = stacked_run(StackedPlanner([p.planner for p in parts], generators=generators), inputs)
    for out, ref in zip(changed, reference, strict=True):
        for key in ("action", ("next", PREV_MEAN)):
            for k in (0, 2):
                assert torch.equal(out[key][k], ref[key][k]), (k, key)
        assert not torch.equal(out["next", PREV_MEAN][1], ref["next", PREV_MEAN][1])


def test_refresh_restacks_the_planners_weights():
    parts, generators = build()
    stacked = StackedPlanner([p.planner for p in parts], generators=generators)
    name, tensor = next(iter(parts[2].planner.named_parameters()))
    with torch.no_grad():
        tensor.add_(1.0)
    assert not torch.equal(stacked.tensors[name][2], tensor)
    stacked.refresh()
    assert torch.equal(stacked.tensors[name][2], tensor)
    assert torch.equal(stacked.tensors[name][0], dict(parts[0].planner.named_parameters())[name])


def test_from_stack_plans_with_the_stacks_current_weights():
    stack = StackedTAWM.from_seeds(specs(True), SEEDS, preset="tiny")
    planner = StackedPlanner.from_stack(stack)
    assert all(
        mine is theirs for mine, theirs in zip(planner.generators, stack.generators, strict=True)
    )
    # the stack's updates move its weights in place; the planner sees them without a copy
    generator = torch.Generator().manual_seed(3)
    with torch.no_grad():
        for tensor in stack.params.values():
            tensor.add_(0.1 * torch.randn(tensor.shape, generator=generator))
    name = "_world_model.encoder.module.0.weight"
    assert (
        planner.tensors[name].data_ptr()
        == stack.params["world_model.encoder.module.0.weight"].data_ptr()
    )
    # and plans as each seed's planner with those weights would
    stack.write_back()
    states = [generator.get_state() for generator in stack.generators]
    inputs = observations(len(SEEDS), calls=2)
    mine = stacked_run(planner, inputs)
    for k, part in enumerate(stack.parts):
        solo, _ = solo_run(part.planner, torch.Generator().set_state(states[k]), inputs, k)
        for out, ref in zip(mine, solo, strict=True):
            assert_close(out["action"][k], ref["action"], f"seed {k}")


def test_load_from_refuses_another_number_of_seeds():
    stack = StackedTAWM.from_seeds(specs(True), [0, 1], preset="tiny")
    parts, generators = build()
    planner = StackedPlanner([p.planner for p in parts], generators=generators)
    with pytest.raises(
        ValueError, match="StackedPlanner of 3 seeds cannot load a StackedTAWM of 2"
    ):
        planner.load_from(stack)


def test_a_tensordict_without_the_seed_dimension_is_refused():
    parts, generators = build()
    planner = StackedPlanner([p.planner for p in parts], generators=generators)
    solo = observations(len(SEEDS))[0][0]  # one seed's [E] environments
    with pytest.raises(
        ValueError, match=r"\[K, \*batch\] with K = 3 seeds first.*got batch size \[4\]"
    ):
        planner(solo)
    other_k = observations(2)[0]
    with pytest.raises(ValueError, match=r"K = 3 seeds.*got batch size \[2, 4\]"):
        planner(other_k)


def test_planners_with_other_settings_are_refused():
    parts, _ = build()
    other, _ = build(seeds=[3], num_samples=16)
    with pytest.raises(
        ValueError, match=r"planners\[1\] differs from planners\[0\] in .*num_samples"
    ):
        StackedPlanner([parts[0].planner, other[0].planner])
    baseline, _ = build(time_aware=False, seeds=[3])
    with pytest.raises(ValueError, match=r"planners\[1\] differs"):
        StackedPlanner([parts[0].planner, baseline[0].planner])
    with pytest.raises(TypeError, match=r"planners\[1\] is a TAWMParts"):
        StackedPlanner([parts[0].planner, parts[1]])
    with pytest.raises(ValueError, match="got 2 generators for 3 planners"):
        StackedPlanner([p.planner for p in parts], generators=[torch.Generator()] * 2)
    with pytest.raises(ValueError, match="at least one"):
        StackedPlanner([])


def test_value_checks_run_on_the_stacked_inputs():
    parts, generators = build()
    planner = StackedPlanner([p.planner for p in parts], generators=generators)
    td = observations(len(SEEDS))[0]
    bad = td.clone()
    bad["observation"][2, 1, 0] = float("nan")
    with pytest.raises(ValueError, match=r"non-finite values .* for seeds \[2\]"):
        planner(bad)
    bad = td.clone()
    bad["dt"][1, 3] = -0.5
    with pytest.raises(ValueError, match="dt must be finite and positive.*-0.5"):
        planner(bad)
    with pytest.raises(KeyError, match="'dt'"):
        planner(td.exclude("dt"))
    with pytest.raises(KeyError, match="'observation'"):
        planner(td.exclude("observation"))

    planner.planner.train_dt_range = (0.02, 0.05)
    with pytest.warns(UserWarning, match="outside the model's training range"):
        planner(td.clone())
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # each Δt once
        planner(td.clone())
