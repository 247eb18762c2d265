import pytest
import torch
from helpers import dynamics_calls
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import TdMpc2Planner

from torchrl_tawm import TAWMPlanner, TAWMWorldModel, make_policy_prior, make_q_ensemble

OBS, ACT, LATENT, MLP = 5, 2, 16, 32
SEARCH = dict(num_samples=48, num_elites=6, num_pi_trajs=6, iterations=3, horizon=3)


def parts(time_aware=True, seed=0, deterministic_prior=False):
    torch.manual_seed(seed)
    wm = TAWMWorldModel(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP, time_aware=time_aware)
    q = make_q_ensemble(LATENT, ACT, mlp_dim=MLP, num_q=2, time_aware=time_aware)
    pi = make_policy_prior(LATENT, ACT, mlp_dim=MLP, time_aware=time_aware)
    # give reward and Q heads some signal (they are zero-initialized)
    for p in wm.reward_head.parameters():
        p.data.normal_(0, 0.3)
    q.q_params.data.apply_(lambda x: x.normal_(0, 0.3))
    if deterministic_prior:
        # a test double: the prior's mean as its action, so the prior draws no noise
        inner = pi.module

        def forward(latent, dt):
            mean = inner(latent, dt)[1]
            return mean, mean, mean, mean[..., :1], mean[..., :1]

        pi = TensorDictModule(forward, in_keys=pi.in_keys, out_keys=pi.out_keys)
        pi.module.network = inner.network  # so the planner infers action_dim
    return wm, pi, q


def obs_td(num_envs, dts, seed=1):
    g = torch.Generator().manual_seed(seed)
    return TensorDict(
        {
            "observation": torch.randn(num_envs, OBS, generator=g),
            "dt": torch.tensor(dts, dtype=torch.float32).reshape(num_envs, 1),
            "is_init": torch.tensor([i % 2 == 0 for i in range(num_envs)]).reshape(num_envs, 1),
            "_tdmpc2_prev_mean": torch.rand(num_envs, 3, ACT, generator=g) * 2 - 1,
        },
        batch_size=[num_envs],
    )


def test_single_env_matches_torchrl_planner():
    wm, pi, q = parts(time_aware=False)
    ours = TAWMPlanner(wm, pi, q, **SEARCH)
    upstream = TdMpc2Planner(wm, pi, q, **SEARCH)
    assert not ours.reads_dt
    for explore in (ExplorationType.DETERMINISTIC, ExplorationType.RANDOM):
        td = obs_td(1, [0.05])
        td["is_init"][:] = False
        with set_exploration_type(explore):
            torch.manual_seed(3)
            a = ours(td.clone())
            torch.manual_seed(3)
            b = upstream(td.clone())
        torch.testing.assert_close(a["action"], b["action"], atol=1e-6, rtol=0)
        torch.testing.assert_close(
            a["next", "_tdmpc2_prev_mean"], b["next", "_tdmpc2_prev_mean"], atol=1e-6, rtol=0
        )


class ReplayPlanner(TAWMPlanner):
    """Records the planner's random draws, or replays the slice of one environment."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.draws, self.replay = [], None

    def _draw(self, method, shape, like):
        if self.replay is None:
            x = method(shape, like)
            self.draws.append(x)
            return x
        return next(self.replay)

    def _randn(self, shape, like):
        return self._draw(super()._randn, shape, like)

    def _gumbel(self, shape, like):
        return self._draw(super()._gumbel, shape, like)


@pytest.mark.parametrize("k", [1, 2])
def test_batched_plan_equals_single_plans(k):
    wm, pi, q = parts(deterministic_prior=True)
    planner = ReplayPlanner(wm, pi, q, model_steps_per_action=k, **SEARCH)
    dts = [0.01, 0.05, 0.2, 0.5]
    batch = obs_td(4, dts)
    with set_exploration_type(ExplorationType.RANDOM):
        out = planner(batch.clone())
        draws = planner.draws
        assert len(draws) == SEARCH["iterations"] + 2
        for e in range(4):
            planner.replay = iter([d[e : e + 1] for d in draws])
            single = planner(batch[e : e + 1].clone())
            torch.testing.assert_close(single["action"][0], out["action"][e], atol=1e-5, rtol=0)
            torch.testing.assert_close(
                single["next", "_tdmpc2_prev_mean"][0],
                out["next", "_tdmpc2_prev_mean"][e],
                atol=1e-5,
                rtol=0,
            )
    # the plans differ across environments (each has its own dt and observation)
    assert not torch.allclose(out["action"][0], out["action"][1])


def test_each_env_dt_reaches_every_call():
    wm, pi, q = parts()
    planner = TAWMPlanner(wm, pi, q, **SEARCH)
    seen = []
    for module in (wm.dynamics, wm.reward_head, pi, q):
        module.register_forward_pre_hook(
            lambda mod, args, kwargs: seen.append(args[0]["dt"].clone()), with_kwargs=True
        )
    dts = torch.tensor([0.01, 0.05, 0.2])
    planner(obs_td(3, dts.tolist()))
    assert len(seen) > 4 * SEARCH["iterations"]
    for dt in seen:
        assert dt.shape[0] == 3 and dt.shape[-1] == 1
        torch.testing.assert_close(dt.reshape(3, -1), dts[:, None].expand(3, dt[0].numel()))


def test_dt_changes_the_plan_of_its_env_only():
    wm, pi, q = parts(deterministic_prior=True)
    planner = ReplayPlanner(wm, pi, q, **SEARCH)
    planner(obs_td(2, [0.01, 0.05]))
    draws = planner.draws
    planner.replay = iter(draws)
    a = planner(obs_td(2, [0.01, 0.05]))
    planner.replay = iter(draws)
    b = planner(obs_td(2, [0.01, 0.5]))
    torch.testing.assert_close(a["action"][0], b["action"][0])
    assert not torch.allclose(a["next", "_tdmpc2_prev_mean"][1], b["next", "_tdmpc2_prev_mean"][1])


def test_model_steps_per_action_and_prior_only():
    wm, pi, q = parts(time_aware=False)
    calls = []
    wm.dynamics.register_forward_pre_hook(lambda *_: calls.append(1))
    for k in (1, 3):
        calls.clear()
        TAWMPlanner(wm, pi, q, model_steps_per_action=k, **SEARCH)(obs_td(2, [0.05, 0.05]))
        n = len(calls)
        if k == 1:
            n1 = n
    assert n == 3 * n1
    planner = TAWMPlanner(wm, pi, q, mpc=False, **SEARCH)
    td = obs_td(2, [0.05, 0.05])
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        a = planner(td.clone())["action"]
        b = planner(td.clone())["action"]
    torch.testing.assert_close(a, b)
    latent = wm.encode(td.clone())["latent"]
    torch.testing.assert_close(a, pi(TensorDict({"latent": latent}, [2]))["mean"])
    with set_exploration_type(ExplorationType.RANDOM):
        c = planner(td.clone())["action"]
    assert not torch.allclose(a, c)


def test_primer_and_bad_inputs():
    wm, pi, q = parts()
    planner = TAWMPlanner(wm, pi, q, **SEARCH)
    assert planner.in_keys[:2] == ["observation", "dt"]
    primer = planner.make_tensordict_primer()
    assert "_tdmpc2_prev_mean" in primer.primers.keys()
    td = obs_td(2, [0.05, 0.05])
    del td["dt"]
    with pytest.raises(KeyError, match="VariableDtTransform"):
        planner(td)
    for bad in (0.0, float("nan"), -1.0):
        with pytest.raises(ValueError, match="finite and positive"):
            planner(obs_td(2, [0.05, bad]))
    td = obs_td(2, [0.05, 0.05])
    td["dt"] = torch.full((2, 3), 0.05)
    with pytest.raises(ValueError, match=r"shape \[\*batch, 1\]"):
        planner(td)
    with pytest.raises(ValueError, match="model_steps_per_action"):
        TAWMPlanner(wm, pi, q, model_steps_per_action=0)


def test_planning_runs_in_eval_mode_and_restores_modes():
    wm, pi, q = parts()
    planner = TAWMPlanner(wm, pi, q, **SEARCH)
    for module in (wm, pi, q):
        module.train()
    modes = []
    wm.dynamics.register_forward_pre_hook(
        lambda *_: modes.append((wm.training, q._q_template.training, q._q_template[1].training))
    )
    planner(obs_td(2, [0.05, 0.05]))
    assert modes and all(mode == (False, False, False) for mode in modes)
    assert wm.training and q._q_template.training and q._q_template[1].training
    assert not q._target_q_template.training


def test_world_model_with_its_own_step_and_encode_is_called():
    from torchrl_tawm import TAWMLoss

    class Counting(TAWMWorldModel):
        calls = {"step": 0, "encode": 0}

        def step(self, tensordict):
            self.calls["step"] += 1
            return super().step(tensordict)

        def encode(self, tensordict):
            self.calls["encode"] += 1
            return super().encode(tensordict)

    wm, pi, q = parts()
    counting = Counting(OBS, ACT, LATENT, encoder_dim=MLP, mlp_dim=MLP)
    counting.load_state_dict(wm.state_dict())
    td = obs_td(3, [0.01, 0.05, 0.2])
    actions = []
    for model in (wm, counting):
        torch.manual_seed(3)
        with set_exploration_type(ExplorationType.RANDOM):
            actions.append(TAWMPlanner(model, pi, q, **SEARCH)(td.clone())["action"])
    torch.testing.assert_close(actions[0], actions[1], rtol=0, atol=0)
    assert Counting.calls == {"step": 3 * 3, "encode": 1}  # iterations x horizon, one encoding

    Counting.calls.update(step=0, encode=0)
    batch = TensorDict(
        {
            "observation": torch.randn(4, 3, OBS),
            "action": torch.rand(4, 3, ACT) * 2 - 1,
            "dt": torch.full((4, 3, 1), 0.05),
            "next": {
                "observation": torch.randn(4, 3, OBS),
                "reward": torch.randn(4, 3, 1),
                "terminated": torch.zeros(4, 3, 1, dtype=torch.bool),
                "dt": torch.full((4, 3, 1), 0.05),
            },
        },
        batch_size=[4, 3],
    )
    losses = []
    for model in (wm, counting):
        torch.manual_seed(5)  # the Q ensemble's dropout and draw of two Qs
        losses.append(TAWMLoss(model, pi, q, horizon=3)(batch.clone()))
    for key in ("loss_consistency", "loss_reward", "loss_value"):
        torch.testing.assert_close(losses[0][key], losses[1][key])
    assert Counting.calls["step"] == 3 and Counting.calls["encode"] >= 1


# -- plan_dt: model steps of max(Δt, plan_dt) ------------------------------------------------
def _plan(planner, td, seed=3):
    torch.manual_seed(seed)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        return planner(td.clone())


def test_plan_dt_plans_a_fast_control_step_at_plan_dt():
    wm, pi, q = parts()
    coarse = TAWMPlanner(wm, pi, q, plan_dt=0.05, **SEARCH)
    plain = TAWMPlanner(wm, pi, q, **SEARCH)
    td_fast, td_coarse = obs_td(4, [0.01] * 4), obs_td(4, [0.05] * 4)
    td_fast["is_init"][:] = True  # no warm start: the searches then draw alike
    td_coarse["is_init"][:] = True
    planned = _plan(coarse, td_fast)
    # the same search as a plain planner told Δt = 0.05, not the one told 0.01
    torch.testing.assert_close(planned["action"], _plan(plain, td_coarse)["action"], rtol=0, atol=0)
    assert not torch.equal(planned["action"], _plan(plain, td_fast)["action"])


def test_plan_dt_leaves_slower_control_steps_alone():
    wm, pi, q = parts()
    coarse = TAWMPlanner(wm, pi, q, plan_dt=0.05, **SEARCH)
    plain = TAWMPlanner(wm, pi, q, **SEARCH)
    td = obs_td(4, [0.05, 0.1, 0.2, 0.07])  # warm starts included (odd envs keep their mean)
    a, b = _plan(coarse, td), _plan(plain, td)
    torch.testing.assert_close(a["action"], b["action"], rtol=0, atol=0)
    torch.testing.assert_close(
        a["next", "_tdmpc2_prev_mean"], b["next", "_tdmpc2_prev_mean"], rtol=0, atol=0
    )


def test_plan_dt_warm_start_moves_on_by_the_fraction_of_a_plan_step():
    wm, pi, q = parts()
    planner = TAWMPlanner(wm, pi, q, plan_dt=0.05, **SEARCH)
    previous = torch.arange(2 * 3 * ACT, dtype=torch.float32).reshape(2, 3, ACT)
    latent = torch.zeros(2, LATENT)
    is_init = torch.tensor([False, True])
    shifted = planner._warm_start(latent, previous, is_init)
    torch.testing.assert_close(shifted[0, :2], previous[0, 1:])
    assert (shifted[0, 2] == 0).all() and (shifted[1] == 0).all()
    # a whole step of advance is the usual shift
    whole = planner._warm_start(latent, previous, is_init, torch.ones(2, 1, 1))
    torch.testing.assert_close(whole, shifted)
    # a fifth of a step (Δt = 0.01 under plan_dt = 0.05)
    fifth = planner._warm_start(latent, previous, is_init, torch.full((2, 1, 1), 0.2))
    following = torch.cat([previous[0, 1:], torch.zeros(1, ACT)])
    torch.testing.assert_close(fifth[0], 0.8 * previous[0] + 0.2 * following)
    assert (fifth[1] == 0).all()


def test_plan_dt_errors():
    wm, pi, q = parts()
    for bad in (0.0, -0.05, float("nan")):
        with pytest.raises(ValueError, match="plan_dt"):
            TAWMPlanner(wm, pi, q, plan_dt=bad, **SEARCH)
    wm, pi, q = parts(time_aware=False)
    with pytest.raises(ValueError, match="plan_dt=0.05 .* needs a model that reads Δt"):
        TAWMPlanner(wm, pi, q, plan_dt=0.05, **SEARCH)


def test_plan_dt_can_be_set_after_construction_with_the_same_checks():
    wm, pi, q = parts()
    planner = TAWMPlanner(wm, pi, q, **SEARCH)
    planner.plan_dt = 0.05
    assert planner.plan_dt == 0.05
    with pytest.raises(ValueError, match="plan_dt must be finite"):
        planner.plan_dt = float("inf")
    planner.plan_dt = None
    assert planner.plan_dt is None


def test_control_dt_key_plans_with_the_nominal_dt_not_the_interval_about_to_run():
    wm, pi, q = parts()
    nominal = TAWMPlanner(wm, pi, q, control_dt_key="dt_nominal", **SEARCH)
    plain = TAWMPlanner(wm, pi, q, **SEARCH)
    assert "dt_nominal" in nominal.in_keys and "dt" not in nominal.in_keys
    # a jittered loop: the nominal 0.05 s, the realized interval 0.2 s (which the planner
    # must not read)
    td = obs_td(3, [0.2, 0.2, 0.2]).set("dt_nominal", torch.full((3, 1), 0.05))
    at_nominal = _plan(plain, obs_td(3, [0.05, 0.05, 0.05]))
    at_realized = _plan(plain, td)
    ours = _plan(nominal, td)
    torch.testing.assert_close(ours["action"], at_nominal["action"])
    assert not torch.allclose(ours["action"], at_realized["action"])
    with pytest.raises(KeyError, match="under the key 'dt_nominal'"):
        _plan(nominal, obs_td(3, [0.05, 0.05, 0.05]))


# -- latency: the search starts after ℓ under the action in force -----------------------------
def latency_td(latency=(0.02, 0.01, 0.1), dts=(0.05, 0.05, 0.2), seed=4):
    g = torch.Generator().manual_seed(seed)
    td = obs_td(3, list(dts))
    td.set("latency", torch.tensor(latency).reshape(3, 1))
    return td.set("prev_action", torch.rand(3, ACT, generator=g) * 2 - 1)


def test_latency_starts_from_the_state_after_the_action_in_force():
    wm, pi, q = parts()
    planner = TAWMPlanner(wm, pi, q, latency=True, **SEARCH)
    assert {"latency", "prev_action"} <= set(planner.in_keys)
    calls = dynamics_calls(wm)
    td = latency_td()
    _plan(planner, td)
    first_action, first_dt = calls[0]  # the latency phase, once per environment
    torch.testing.assert_close(first_action, td["prev_action"])
    torch.testing.assert_close(first_dt, td["latency"])
    # every search's first step spans Δt - ℓ, the later ones Δt
    rest = td["dt"] - td["latency"]
    spans = {tuple(dt.reshape(3, -1)[:, 0].tolist()) for _, dt in calls[1:]}
    assert spans == {tuple(rest.flatten().tolist()), tuple(td["dt"].flatten().tolist())}
    # the plan depends on the action in force, as it does not without latency
    other = latency_td(seed=5)
    plain = TAWMPlanner(wm, pi, q, **SEARCH)
    assert not torch.allclose(_plan(planner, td)["action"], _plan(planner, other)["action"])
    torch.testing.assert_close(_plan(plain, td)["action"], _plan(plain, other)["action"])


def test_latency_planner_errors():
    with pytest.raises(ValueError, match="needs dynamics that read Δt"):
        TAWMPlanner(*parts(time_aware=False), latency=True, **SEARCH)
    with pytest.raises(ValueError, match="model_steps_per_action=2"):
        TAWMPlanner(*parts(), latency=True, model_steps_per_action=2, **SEARCH)
    planner = TAWMPlanner(*parts(), latency=True, **SEARCH)
    with pytest.raises(KeyError, match="reads 'prev_action'"):
        _plan(planner, latency_td().exclude("prev_action"))
    with pytest.raises(ValueError, match="latency must be finite and positive"):
        _plan(planner, latency_td(latency=(0.0, 0.01, 0.1)))
    with pytest.raises(ValueError, match="one ℓ per environment"):
        _plan(planner, latency_td().set("latency", torch.full((3, 2), 0.01)))


def test_a_latency_beyond_the_nominal_dt_leaves_the_first_step_no_time():
    # under jitter the planner's Δt is the nominal one, and ℓ (a share of the longer interval
    # that runs) can exceed it
    wm, pi, q = parts()
    planner = TAWMPlanner(wm, pi, q, latency=True, **SEARCH)
    spans = []
    wm.dynamics.register_forward_pre_hook(
        lambda mod, args, kw: spans.append(args[0]["dt"].reshape(3, -1)[:, 0].clone()),
        with_kwargs=True,
    )
    _plan(planner, latency_td(latency=(0.06, 0.01, 0.1)))  # the first beyond its 0.05 s
    later = torch.tensor([0.05, 0.05, 0.2])
    first = [span for span in spans[1:] if not torch.allclose(span, later)]
    assert first, "the searches' first steps"
    for span in first:
        torch.testing.assert_close(span, torch.tensor([1e-5, 0.04, 0.1]), rtol=1e-5, atol=1e-8)


def test_control_dt_key_and_latency_can_be_set_at_deployment():
    wm, pi, q = parts()
    planner = TAWMPlanner(wm, pi, q, **SEARCH)
    planner.control_dt_key = "dt_nominal"
    planner.latency = True
    assert planner.in_keys == [
        "observation",
        "dt_nominal",
        "is_init",
        "_tdmpc2_prev_mean",
        "latency",
        "prev_action",
    ]
    built = TAWMPlanner(wm, pi, q, control_dt_key="dt_nominal", latency=True, **SEARCH)
    assert built.in_keys == planner.in_keys
    td = latency_td().set("dt_nominal", latency_td()["dt"])
    torch.testing.assert_close(_plan(planner, td)["action"], _plan(built, td)["action"])
    planner.latency = False
    assert "latency" not in planner.in_keys
    fixed = TAWMPlanner(*parts(time_aware=False), **SEARCH)
    with pytest.raises(ValueError, match="needs dynamics that read Δt"):
        fixed.latency = True


# -- keys: set_keys, as a TorchRL loss's ------------------------------------------------------
RENAMED = {
    "observation": "state",
    "dt": "tau",
    "is_init": "first",
    "prev_mean": ("planner", "_mean"),
    "latency": "ell",
    "prev_action": "in_force",
}


def renamed(td):
    """``td`` with its entries under the RENAMED keys."""
    out = td.empty()
    for name, new in RENAMED.items():
        old = "_tdmpc2_prev_mean" if name == "prev_mean" else name
        out.set(new, td.get(old))
    return out


@pytest.mark.parametrize("how", ["set_keys", "constructor"])
def test_a_re_keyed_planner_reads_and_writes_its_keys(how):
    wm, pi, q = parts()
    plain = TAWMPlanner(wm, pi, q, latency=True, **SEARCH)
    if how == "set_keys":
        planner = TAWMPlanner(wm, pi, q, latency=True, **SEARCH)
        planner.set_keys(action="command", **RENAMED)
    else:  # upstream's keyword arguments, and ours
        keys = dict(observation_key="state", action_key="command", is_init_key="first")
        keys.update(prev_mean_key=("planner", "_mean"), latency_key="ell")
        planner = TAWMPlanner(wm, pi, q, latency=True, prev_action_key="in_force", **keys, **SEARCH)
        planner.set_keys(dt="tau")
    assert planner.in_keys == ["state", "tau", "first", ("planner", "_mean"), "ell", "in_force"]
    assert planner.out_keys == ["command", ("next", "planner", "_mean")]
    assert planner.control_dt_key == "tau" and planner.action_key == "command"
    out = _plan(planner, renamed(latency_td()))
    expected = _plan(plain, latency_td())
    assert "action" not in out.keys() and ("next", "_tdmpc2_prev_mean") not in out.keys(True)
    torch.testing.assert_close(out["command"], expected["action"], rtol=0, atol=0)
    torch.testing.assert_close(
        out["next", "planner", "_mean"], expected["next", "_tdmpc2_prev_mean"], rtol=0, atol=0
    )
    # the old names are no longer read (the modules keep reading Δt under their own key)
    with pytest.raises(KeyError, match=r"observation under 'state'.*set_keys\(observation="):
        _plan(planner, latency_td())
    with pytest.raises(KeyError, match="under the key 'tau'"):
        _plan(planner, renamed(latency_td()).exclude("tau").set("dt", latency_td()["dt"]))


def test_control_dt_follows_dt_unless_set_and_none_restores_the_defaults():
    planner = TAWMPlanner(*parts(), **SEARCH)
    planner.set_keys(dt="tau")
    assert planner.control_dt_key == "tau" and planner.in_keys[1] == "tau"
    planner.set_keys(control_dt="dt_nominal")
    planner.set_keys(dt="dt")
    assert planner.control_dt_key == "dt_nominal"
    planner.set_keys(control_dt=None, action="command")
    assert planner.control_dt_key == "dt" and planner.in_keys[1] == "dt"
    planner.set_keys(action=None)
    assert planner.out_keys == ["action", ("next", "_tdmpc2_prev_mean")]


def test_set_keys_refuses_unknown_names_and_bad_keys():
    planner = TAWMPlanner(*parts(), **SEARCH)
    accepted = r"keys are \['observation', 'action', 'dt', 'control_dt', 'is_init', 'prev_mean'"
    with pytest.raises(
        ValueError, match=r"got \['obs'\], which the planner does not .*" + accepted
    ):
        planner.set_keys(obs="state")
    with pytest.raises(TypeError, match="planner's action key must be a TensorDict key.*got 3"):
        planner.set_keys(action=3)
    with pytest.raises(ValueError, match="prev_mean must be private.*got 'mean'"):
        planner.set_keys(prev_mean="mean")
    with pytest.raises(AttributeError, match="set prev_mean_key"):
        planner.next_prev_mean_key = ("next", "other")
    assert planner.in_keys == ["observation", "dt", "is_init", "_tdmpc2_prev_mean"]
