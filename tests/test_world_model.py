import pytest
import torch
from tensordict import TensorDict
from torchrl.trainers.algorithms.configs.modules import (
    _make_tdmpc2_policy_prior,
    _make_tdmpc2_q_ensemble,
    _make_tdmpc2_world_model,
)

from torchrl_tawm import TAWMWorldModel, log_time, make_policy_prior, make_q_ensemble

OBS, ACT, LATENT, MLP = 5, 2, 16, 32


def make_td(batch=4, dt=0.05, seed=0):
    g = torch.Generator().manual_seed(seed)
    return TensorDict(
        {
            "observation": torch.randn(batch, OBS, generator=g),
            "action": torch.rand(batch, ACT, generator=g) * 2 - 1,
            "dt": torch.full((batch, 1), dt),
        },
        batch_size=[batch],
    )


def test_baseline_is_torchrl_tdmpc2():
    torch.manual_seed(0)
    upstream_wm = _make_tdmpc2_world_model(
        observation_dim=OBS, action_dim=ACT, latent_dim=LATENT, encoder_dim=MLP, mlp_dim=MLP
    )
    upstream_q = _make_tdmpc2_q_ensemble(latent_dim=LATENT, action_dim=ACT, mlp_dim=MLP, num_q=3)
    upstream_pi = _make_tdmpc2_policy_prior(latent_dim=LATENT, action_dim=ACT, mlp_dim=MLP)
    # non-zero reward / Q output layers so the comparison is not trivially zero
    for module in (upstream_wm, upstream_pi):
        for p in module.parameters():
            p.data.normal_(0, 0.3)
    upstream_q.q_params.data.apply_(lambda x: x.normal_(0, 0.3))

    wm = TAWMWorldModel(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP, time_aware=False)
    q = make_q_ensemble(LATENT, ACT, mlp_dim=MLP, num_q=3, time_aware=False)
    pi = make_policy_prior(LATENT, ACT, mlp_dim=MLP, time_aware=False)
    wm.load_state_dict(upstream_wm.state_dict())
    q.load_state_dict(upstream_q.state_dict())
    pi.load_state_dict(upstream_pi.state_dict())
    assert "dt" not in wm.in_keys and "dt" not in q.in_keys and "dt" not in pi.in_keys

    ours, theirs = make_td(), make_td()
    del ours["dt"], theirs["dt"]
    wm(ours), upstream_wm(theirs)
    for key in ["latent", ("next", "latent"), ("next", "reward_logits")]:
        assert torch.equal(ours[key], theirs[key]), key
    assert ours["next", "reward_logits"].abs().sum() > 0
    q.eval(), upstream_q.eval()
    q(ours), upstream_q(theirs)
    assert torch.equal(ours["q_logits"], theirs["q_logits"])
    torch.manual_seed(1)
    pi(ours)
    torch.manual_seed(1)
    upstream_pi(theirs)
    for key in ["action", "mean", "log_std", "entropy", "scaled_entropy"]:
        assert torch.equal(ours[key], theirs[key]), key


@pytest.mark.parametrize("integrator", ["euler", "rk4", "rk4_classic"])
def test_dynamics_reads_dt(integrator):
    torch.manual_seed(0)
    wm = TAWMWorldModel(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP, integrator=integrator)
    assert wm.dynamics.in_keys == ["latent", "action", "dt"]
    assert wm.reward_head.in_keys == ["latent", "action", "dt"]
    a, b = wm(make_td(dt=0.01)), wm(make_td(dt=0.2))
    assert torch.equal(a["latent"], b["latent"])  # the encoder ignores dt
    assert not torch.allclose(a["next", "latent"], b["next", "latent"])
    assert a["next", "latent"].shape == (4, LATENT)


def test_time_aware_model_refuses_no_integration():
    # integrator="none" is plain TD-MPC2's next-state network: not a time-aware dynamics
    with pytest.raises(ValueError, match="integrator='none' is plain TD-MPC2.*time_aware=False"):
        TAWMWorldModel(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP, integrator="none")
    wm = TAWMWorldModel(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP, time_aware=False)
    assert wm.integrator == "none"


@pytest.mark.parametrize("integrator", ["euler", "rk4", "rk4_classic"])
def test_tiny_dt_is_identity(integrator):
    # log_time(1e-6) = 0: the integrated state is the input; with SimNorm on the state, the next
    # latent is SimNorm of it (a softmax, so not the input itself: see TAWMDynamics)
    from torchrl_tawm.layers import SimNorm

    kwargs = dict(encoder_dim=MLP, mlp_dim=MLP, integrator=integrator)
    td = TAWMWorldModel(OBS, ACT, LATENT, simnorm="increment", **kwargs)(make_td(dt=1e-6))
    assert torch.equal(td["next", "latent"], td["latent"])
    td = TAWMWorldModel(OBS, ACT, LATENT, simnorm="state", **kwargs)(make_td(dt=1e-6))
    assert torch.equal(td["next", "latent"], SimNorm(8)(td["latent"]))


def test_simnorm_modes():
    torch.manual_seed(0)
    dt = 0.05
    wm = TAWMWorldModel(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP, simnorm="increment")
    td = wm(make_td(dt=dt))
    increment_sums = (td["next", "latent"] - td["latent"]).reshape(4, -1, 8).sum(-1)
    torch.testing.assert_close(increment_sums, torch.full_like(increment_sums, log_time(dt).item()))
    wm = TAWMWorldModel(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP, simnorm="state")
    td = wm(make_td(dt=dt))
    state_sums = td["next", "latent"].reshape(4, -1, 8).sum(-1)
    torch.testing.assert_close(state_sums, torch.ones_like(state_sums))


@pytest.mark.parametrize("encoding", ["raw", "log10", "tau"])
def test_dt_encodings_reach_all_heads(encoding):
    torch.manual_seed(0)
    q = make_q_ensemble(LATENT, ACT, mlp_dim=MLP, num_q=2, dt_encoding=encoding)
    pi = make_policy_prior(LATENT, ACT, mlp_dim=MLP, dt_encoding=encoding)
    q.q_params.data.apply_(lambda x: x.normal_(0, 0.3))
    q.eval()
    outs = []
    for dt in (0.01, 0.2):
        td = TensorDict({"latent": torch.rand(3, LATENT), "action": torch.zeros(3, ACT)}, [3])
        td["dt"] = torch.full((3, 1), dt)
        torch.manual_seed(0)
        outs.append((q(td)["q_logits"], pi(td)["mean"]))
    assert not torch.allclose(outs[0][0], outs[1][0])
    assert not torch.allclose(outs[0][1], outs[1][1])


def test_bad_inputs():
    wm = TAWMWorldModel(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP)
    for bad in (0.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="dt must be finite and positive"):
            wm(make_td(dt=bad))
    td = make_td()
    td["dt"] = torch.full((4, 2), 0.05)
    with pytest.raises(ValueError, match="trailing singleton"):
        wm(td)
    with pytest.raises(ValueError, match="does not broadcast"):
        wm.dynamics.module(torch.rand(4, LATENT), torch.rand(4, ACT), torch.full((3, 1), 0.05))
    with pytest.raises(ValueError, match="expected one of"):
        TAWMWorldModel(OBS, ACT, LATENT, integrator="rk45")
    with pytest.raises(ValueError, match="expected one of"):
        TAWMWorldModel(OBS, ACT, LATENT, dt_encoding="sqrt")
    with pytest.raises(ValueError, match="expected one of"):
        TAWMWorldModel(OBS, ACT, LATENT, simnorm="both")
    with pytest.raises(ValueError, match="needs Δt"):
        TAWMWorldModel(OBS, ACT, LATENT, time_aware=False, integrator="euler")


def test_fast_q_path_matches_upstream_vmap():
    from torchrl.modules.models.tdmpc2 import TdMpc2QEnsemble

    torch.manual_seed(0)
    q = make_q_ensemble(LATENT, ACT, mlp_dim=MLP, num_q=3)
    q.q_params.data.apply_(lambda x: x.normal_(0, 0.3))
    q.target_q_params.data.apply_(lambda x: x.normal_(0, 0.3))
    q.eval()
    latent, action = torch.rand(2, 5, LATENT), torch.rand(2, 5, ACT + 1)
    for source in ("online", "detached", "target"):
        ours = q._q_logits(latent, action, source)
        theirs = TdMpc2QEnsemble._q_logits(q, latent, action, source)
        assert ours.shape == (3, 2, 5, 101)
        torch.testing.assert_close(ours, theirs, atol=1e-5, rtol=1e-5)
    ours = q._q_logits(latent, action, "online").sum()
    ours.backward()
    assert all(p.grad is not None for p in q.q_params.values(True, True))
    q.train()  # dropout on: independent masks per Q, unlike eval mode
    torch.manual_seed(0)
    assert not torch.allclose(
        q._q_logits(latent, action, "online"), q._q_logits(latent, action, "online")
    )


def test_mish_closed_form_matches_torch():
    from torchrl_tawm.layers import Mish, mish

    for dtype in (torch.float32, torch.float64):
        x = torch.cat(
            [
                torch.linspace(-120, 120, 24001, dtype=dtype),
                torch.tensor([0.0, -0.0, 1e-30], dtype=dtype),
            ]
        ).to(dtype)
        with torch.no_grad():
            ours = mish(x)
        torch.testing.assert_close(ours, torch.nn.functional.mish(x), rtol=1e-6, atol=1e-12)
    special = torch.tensor([float("inf"), float("nan")]).repeat(8192)
    with torch.no_grad():
        assert (mish(special)[0::2] == float("inf")).all() and mish(special)[1::2].isnan().all()
    # with autograd recording, it is torch's own kernel, gradient included
    x = torch.randn(64, requires_grad=True)
    y = Mish()(x)
    assert torch.equal(y, torch.nn.functional.mish(x))
    y.sum().backward()
    assert x.grad is not None and torch.isfinite(x.grad).all()


def test_mish_closed_form_over_chunks_matches_torch():
    from torchrl_tawm.layers import _MISH_CHUNK_NUMEL, mish

    torch.manual_seed(0)
    # more than two chunks, the last one partial, from a non-contiguous input
    base = torch.randn(2 * _MISH_CHUNK_NUMEL + 1001, 2, dtype=torch.float64) * 10
    x = base[:, 1].requires_grad_()
    assert not x.is_contiguous()
    y = mish(x)
    torch.testing.assert_close(y, torch.nn.functional.mish(x), rtol=1e-12, atol=1e-15)
    grad = torch.randn_like(y)
    (ours,) = torch.autograd.grad(y, x, grad)
    (theirs,) = torch.autograd.grad(torch.nn.functional.mish(x), x, grad)
    torch.testing.assert_close(ours, theirs, rtol=1e-10, atol=1e-12)
    with torch.no_grad():
        torch.testing.assert_close(mish(x), y.detach(), rtol=0, atol=0)


def test_mish_closed_form_runs_on_the_whole_stack_under_vmap():
    from torchrl_tawm.layers import mish

    torch.manual_seed(0)
    # K = 3 seeds' activations, each above the closed form's size (the stacked update's case)
    x = (torch.randn(3, 64, 256, dtype=torch.float64) * 10).requires_grad_()
    saved = []
    with torch.autograd.graph.saved_tensors_hooks(lambda t: saved.append(t) or t, lambda t: t):
        y = torch.vmap(mish)(x)
    torch.testing.assert_close(y, torch.nn.functional.mish(x), rtol=1e-12, atol=1e-15)
    # one closed-form call on the whole stack kept the derivative (torch's kernel keeps x)
    (slope,) = torch.autograd.grad(torch.nn.functional.mish(x).sum(), x)
    assert len(saved) == 1 and saved[0].shape == x.shape
    torch.testing.assert_close(saved[0], slope, rtol=1e-10, atol=1e-12)
    grad = torch.randn_like(y)
    (ours,) = torch.autograd.grad(y, x, grad)
    (theirs,) = torch.autograd.grad(torch.nn.functional.mish(x), x, grad)
    torch.testing.assert_close(ours, theirs, rtol=1e-10, atol=1e-12)
    with torch.no_grad():
        torch.testing.assert_close(torch.vmap(mish)(x), y.detach(), rtol=0, atol=0)


def test_simnorm_matches_upstream():
    from torchrl.modules.models.tdmpc2 import SimplicialNormalization

    from torchrl_tawm.layers import SimNorm

    torch.manual_seed(0)
    for shape in [(32,), (5, 32), (3, 7, 64)]:
        x = (torch.randn(*shape, dtype=torch.float64) * 20).requires_grad_()
        ours, theirs = SimNorm(8)(x), SimplicialNormalization(8)(x)
        torch.testing.assert_close(ours, theirs, rtol=1e-12, atol=1e-14)
        assert ours.shape == x.shape and ours.is_contiguous()
        torch.testing.assert_close(
            ours.view(*shape[:-1], -1, 8).sum(-1), torch.ones(*shape[:-1], shape[-1] // 8).double()
        )
        grad = torch.randn_like(ours)
        torch.testing.assert_close(
            torch.autograd.grad(ours, x, grad)[0], torch.autograd.grad(theirs, x, grad)[0]
        )
    with pytest.raises(ValueError, match="divisible by dim=8"):
        SimNorm(8)(torch.randn(4, 12))


def test_time_aware_networks_use_fast_mish_simnorm_and_baseline_keeps_upstreams():
    from torchrl.modules.models.tdmpc2 import SimplicialNormalization

    from torchrl_tawm.layers import Mish, SimNorm

    def activations(module):
        kinds = (torch.nn.Mish, SimplicialNormalization)
        return {type(m) for m in module.modules() if isinstance(m, kinds)}

    assert activations(TAWMWorldModel(OBS, ACT, LATENT, mlp_dim=MLP)) == {Mish, SimNorm}
    state = TAWMWorldModel(OBS, ACT, LATENT, mlp_dim=MLP, simnorm="state")
    assert activations(state) == {Mish, SimNorm}
    assert activations(make_q_ensemble(LATENT, ACT, mlp_dim=MLP, num_q=2)._q_template) == {Mish}
    assert activations(make_policy_prior(LATENT, ACT, mlp_dim=MLP)) == {Mish}
    baseline = TAWMWorldModel(OBS, ACT, LATENT, mlp_dim=MLP, time_aware=False)
    assert activations(baseline) == {torch.nn.Mish, SimplicialNormalization}
    upstream_q = make_q_ensemble(LATENT, ACT, mlp_dim=MLP, time_aware=False)
    assert activations(upstream_q._q_template) == {torch.nn.Mish}


@pytest.mark.parametrize("training", [False, True])
def test_q_reduce_equals_upstream_with_only_the_drawn_qs(training, monkeypatch):
    from torchrl.modules.models.tdmpc2 import TdMpc2QEnsemble

    torch.manual_seed(0)
    q = make_q_ensemble(LATENT, ACT, mlp_dim=MLP, num_q=5)
    q.q_params.data.apply_(lambda x: x.normal_(0, 0.3))
    q.target_q_params.data.apply_(lambda x: x.normal_(0, 0.3))
    q.train(training)
    td = make_td(batch=6).set("latent", torch.randn(6, LATENT))
    heads = []
    fast = q._q_logits
    monkeypatch.setattr(
        q, "_q_logits", lambda *a, **k: heads.append(fast(*a, **k).shape[0]) or fast(*a, **k)
    )
    for reduction in ("min", "avg"):
        for source in ("online", "detached", "target"):
            torch.manual_seed(3)
            ours = q.reduce(td.clone(), reduction=reduction, source=source)["q_value"]
            torch.manual_seed(3)
            theirs = TdMpc2QEnsemble.reduce(q, td.clone(), reduction=reduction, source=source)
            assert torch.equal(ours, theirs["q_value"])
    # with dropout on (online Qs in training mode) every head is evaluated, as upstream
    expected = [
        5 if training and source != "target" else 2 for source in ("online", "detached", "target")
    ]
    assert heads[0::2] == expected * 2
    with pytest.raises(ValueError, match="reduction must be"):
        q.reduce(td.clone(), reduction="max")


def test_call_module_on_tensors_equals_the_tensordict_call():
    from tensordict.nn import TensorDictModule, TensorDictSequential

    from torchrl_tawm._dispatch import call_module

    torch.manual_seed(0)
    wm = TAWMWorldModel(OBS, ACT, LATENT, mlp_dim=MLP)
    td = make_td().set("latent", torch.randn(4, LATENT))
    entries = [("latent", td["latent"]), ("action", td["action"]), ("dt", td["dt"])]
    expected = wm.step(td.clone())
    direct = call_module(wm.step_module, entries, [4])
    assert isinstance(direct, dict)  # called on the tensors, no TensorDict built
    for key in (("next", "latent"), ("next", "reward_logits")):
        assert torch.equal(direct.get(key), expected.get(key))
    # a hook, or a module that is not a plain TensorDictModule, gets a TensorDict
    calls = []
    handle = wm.dynamics.register_forward_hook(lambda *args: calls.append(1))
    hooked = call_module(wm.step_module, entries, [4])
    handle.remove()
    assert calls == [1] and torch.equal(hooked.get(("next", "latent")), expected["next", "latent"])

    class Doubling(TensorDictModule):
        def forward(self, tensordict, *args, **kwargs):
            return super().forward(tensordict, *args, **kwargs).apply(lambda x: 2 * x)

    seq = TensorDictSequential(
        Doubling(torch.nn.Identity(), in_keys=["x"], out_keys=["y"]),
    )
    out = call_module(seq, [("x", torch.ones(2, 1))], [2])
    assert not isinstance(out, dict) and torch.equal(out["y"], torch.full((2, 1), 2.0))


def test_mish_closed_form_makes_no_denormals():
    from torchrl_tawm.layers import mish

    # below about -87, exp(x) is a denormal float32, and CPU arithmetic on those is 15-30x slower
    x = torch.linspace(-200, -60, 20000, requires_grad=True)
    y = mish(x)
    y.sum().backward()
    tiny = torch.finfo(torch.float32).tiny
    for values in (y.detach(), x.grad):
        assert ((values == 0) | (values.abs() >= tiny)).all()
    torch.testing.assert_close(y.detach(), torch.nn.functional.mish(x.detach()), rtol=0, atol=1e-12)
