import pytest
import torch

from model.config import ABLATIONS, SAMLConfig
from model.saml import SAML, SAMLOutput
from model.saml.losses import saml_loss
from model.saml.tail_metrics import METRIC_NAMES
from model.scene import Batch
from tests.model.saml.test_encoder import synthetic_batch


@pytest.fixture(autouse=True)
def one_thread():
    """2 shared cores: one intra-op thread is several times faster than two under contention."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _model(seed=0, batch: Batch | None = None, **kw) -> SAML:
    torch.manual_seed(seed)
    model = SAML(SAMLConfig(**kw))
    setup = batch if batch is not None else synthetic_batch(16, 4, 5, seed=seed + 100)
    model.setup_from_data([setup])
    return model


@pytest.mark.parametrize("num_modes", [6, 3])
def test_output_shapes(num_modes):
    b = synthetic_batch(4, 5, 6)
    model = _model(num_modes=num_modes).eval()
    out = model(b)
    assert isinstance(out, SAMLOutput)
    K, Tf, C, D = num_modes, 25, 5, 64
    assert out.loc.shape == (4, K, Tf, 2) and out.scale.shape == (4, K, Tf, 2)
    assert out.logits.shape == (4, K) and out.prob.shape == (4, K)
    assert out.ti.shape == (4,) and out.ti_std is None
    assert out.metrics.shape == (4, len(METRIC_NAMES)) == (4, 14)
    assert out.category.shape == (4,) and out.category.dtype == torch.long
    assert ((out.category >= 0) & (out.category < C)).all()
    assert out.f_m.shape == (4, K, D) and out.pooled_feature.shape == (4, D)
    assert out.memory_bank.shape == (C, D) and out.memory.f_v.shape == (4, K, D)
    assert out.kl.shape == () and out.tau == 5.0
    assert (out.scale > 0).all() and (out.ti >= 0).all()
    assert torch.allclose(out.prob.sum(-1), torch.ones(4), atol=1e-6)
    assert torch.allclose(out.pooled_feature, out.f_m.mean(1))


def test_eval_is_deterministic_and_memory_frozen():
    b = synthetic_batch(3, 4, 4, seed=1)
    model = _model(1).eval()
    bank = model.memory.memory.clone()
    a, c = model(b), model(b)
    for name in ("loc", "scale", "prob", "ti", "metrics", "category"):
        assert torch.equal(getattr(a, name), getattr(c, name)), name
    assert torch.equal(model.memory.memory, bank)


def test_training_forward_updates_the_memory_bank_and_reports_the_old_one():
    b = synthetic_batch(8, 4, 4, seed=2)
    model = _model(2).train()
    bank = model.memory.memory.clone()
    out = model(b)
    assert torch.equal(out.memory_bank, bank)
    moved = (model.memory.memory - bank).norm(dim=-1)
    present = torch.unique(out.category)
    assert (moved[present] > 0).all()
    absent = [c for c in range(5) if c not in present.tolist()]
    assert torch.equal(model.memory.memory[absent], bank[absent])


def test_monte_carlo_tail_index_std():
    b = synthetic_batch(4, 4, 4, seed=3)
    model = _model(3).eval()
    noise = model.sample_mc_noise(8, torch.Generator().manual_seed(0))
    assert noise.shape == (8, model.num_noise)
    out = model(b, mc_noise=noise)
    assert out.ti_std is not None and out.ti_std.shape == (4,)
    assert (out.ti_std > 0).all()
    # The reported TI is the posterior-mean one, whatever the noise.
    assert torch.equal(out.ti, model(b).ti)
    zero = model(b, mc_noise=torch.zeros_like(noise))
    assert torch.equal(zero.ti_std, torch.zeros(4))


def test_no_neighbours_and_no_lanes_give_finite_outputs():
    b = synthetic_batch(3, 4, 4, seed=4)
    model = _model(4).eval()
    hist_mask = b.hist_mask.clone()
    hist_mask[:, 1:] = False  # every neighbour slot padded
    hist = b.hist * hist_mask[..., None]
    # No lane slots at all, lane slots that are all padded, and no neighbour slots at all.
    empty = Batch(**{**b.__dict__, "hist": hist, "hist_mask": hist_mask,
                     "lanes": b.lanes[:, :0], "lane_mask": b.lane_mask[:, :0]})
    masked = Batch(**{**b.__dict__, "hist": hist, "hist_mask": hist_mask,
                      "lane_mask": torch.zeros_like(b.lane_mask)})
    no_slots = Batch(**{**empty.__dict__, "hist": hist[:, :1], "hist_mask": hist_mask[:, :1],
                        "agent_type": b.agent_type[:, :1], "agent_size": b.agent_size[:, :1]})
    for batch in (empty, masked, no_slots):
        out = model(batch, mc_noise=model.sample_mc_noise(4))
        for name in ("loc", "scale", "prob", "ti", "ti_std", "metrics"):
            assert torch.isfinite(getattr(out, name)).all(), name
    assert torch.allclose(model(empty).loc, model(masked).loc, atol=1e-4)
    assert torch.allclose(model(no_slots).loc, model(masked).loc, atol=1e-4)


def test_lane_cache_equals_the_full_path():
    b = synthetic_batch(3, 4, 5, seed=5)
    model = _model(5).eval()
    cache = model.lane_shapes(b.lanes, b.lane_mask)
    assert cache.shape == (3, 5, 64)
    full, cached = model(b), model(b, lane_cache=cache)
    assert torch.equal(full.loc, cached.loc) and torch.equal(full.prob, cached.prob)


@pytest.mark.filterwarnings("ignore::torch.jit.TracerWarning")
def test_forward_tensors_matches_forward_and_traces():
    b = synthetic_batch(2, 4, 4, seed=6)
    model = _model(6).eval()
    noise = model.sample_mc_noise(4, torch.Generator().manual_seed(1))
    args = (b.hist, b.hist_mask, b.agent_type, b.agent_size, b.lanes, b.lane_mask, noise)
    loc, scale, prob, ti, ti_std, metrics, category = model.forward_tensors(*args)
    out = model(b, mc_noise=noise)
    assert torch.equal(loc, out.loc) and torch.equal(ti_std, out.ti_std)
    assert torch.equal(category, out.category) and torch.equal(metrics, out.metrics)
    no_mc = model.forward_tensors(*args[:-1])
    assert torch.equal(no_mc[4], torch.zeros(2))

    class Exported(torch.nn.Module):
        def __init__(self, m):
            super().__init__()
            self.m = m

        def forward(self, hist, hist_mask, agent_type, agent_size, lanes, lane_mask, mc_noise):
            return self.m.forward_tensors(hist, hist_mask, agent_type, agent_size, lanes,
                                          lane_mask, mc_noise)

    with torch.no_grad():
        traced = torch.jit.trace(Exported(model).eval(), args, check_trace=False)
        other = synthetic_batch(5, 4, 4, seed=7)  # another batch size: the trace is not fixed to B
        args5 = (other.hist, other.hist_mask, other.agent_type, other.agent_size, other.lanes,
                 other.lane_mask, noise)
        for x, y in zip(traced(*args5), model.forward_tensors(*args5)):
            assert x.shape == y.shape
            assert torch.allclose(x.float(), y.float(), atol=1e-5)


def test_setup_from_data_fits_normaliser_and_memory():
    torch.manual_seed(8)
    model = SAML(SAMLConfig())
    batches = [synthetic_batch(10, 4, 4, seed=s) for s in (20, 21)]
    n = model.setup_from_data(batches)
    assert n == 20 and model.training  # the training flag is restored
    assert bool(model.normalizer.fitted) and bool(model.memory.initialised)
    with torch.no_grad():
        model.eval()
        outs = [model(b) for b in batches]
    ti = torch.cat([o.ti for o in outs])
    expected = torch.quantile(ti, torch.tensor([0.2, 0.4, 0.6, 0.8]))
    assert torch.allclose(model.memory.percentiles, expected, atol=1e-5)
    # Categories split the setup data by TI quintiles: 4 samples in each of the 5 classes.
    counts = torch.bincount(torch.cat([o.category for o in outs]), minlength=5)
    assert counts.tolist() == [4, 4, 4, 4, 4]
    pooled = torch.cat([o.pooled_feature for o in outs])
    cats = torch.cat([o.category for o in outs])
    for c in range(5):
        assert torch.allclose(model.memory.memory[c], pooled[cats == c].mean(0), atol=1e-5)
    with pytest.raises(ValueError, match="no batches"):
        model.setup_from_data([])


def test_parameter_counts_of_the_default_model_and_ablations():
    counts = {a: SAML(SAMLConfig(ablation=a)).parameter_count() for a in ABLATIONS}
    assert counts["no_csm"] == counts["no_maml"] == counts["none"]  # same modules, other maths
    assert counts["no_btp"] < counts["none"]  # no posterior std parameters
    assert counts["no_iae"] < counts["none"]
    assert 100_000 < counts["none"] < 2_000_000


# Parameters that an ablation leaves unused (so they get no gradient by design).
UNUSED_BY_ABLATION = {
    "none": set(),
    "no_btp": set(),
    "no_iae": set(),
    "no_csm": {"memory.rho", "memory.b_tail_logits"},
    "no_maml": set(),
}


@pytest.mark.parametrize("ablation", ABLATIONS)
def test_each_ablation_trains_every_parameter_it_uses(ablation):
    b = synthetic_batch(6, 3, 3, seed=9)
    model = _model(9, batch=b, ablation=ablation).train()
    out = model(b)
    terms = saml_loss(out, b.fut, b.fut_mask, model.cfg, num_train=1000)
    assert torch.isfinite(terms.total)
    terms.total.backward()
    params = dict(model.named_parameters())
    no_grad = {n for n, p in params.items() if p.grad is None or p.grad.abs().sum() == 0}
    assert no_grad == UNUSED_BY_ABLATION[ablation]
    for name, p in params.items():
        if p.grad is not None:
            assert torch.isfinite(p.grad).all(), name
    if ablation == "no_btp":
        assert float(out.kl) == 0.0 and torch.equal(out.alpha, torch.tensor([0.5, 0.5]))
        model.eval()
        mc = model(b, mc_noise=torch.zeros(4, model.num_noise))
        assert model.num_noise == 0 and torch.equal(mc.ti_std, torch.zeros(6))
    if ablation == "no_csm":
        assert torch.equal(out.memory.g_adj, out.memory.g)
    if ablation == "no_maml":
        assert torch.equal(out.memory.memory_adapted, out.memory_bank)
        assert torch.equal(out.memory.loss_proto_adapted, out.memory.loss_proto)
    if ablation == "none":
        assert not torch.equal(out.memory.memory_adapted, out.memory_bank)


def test_full_model_overfits_one_small_batch():
    """B = 8 smooth synthetic trajectories, 300 Adam steps: the total loss falls by >= 90 % and
    the best-mode ADE by >= 80 %. The regression term is the paper's MSE so that the total stays
    non-negative and the relative fall means something (the Laplace NLL can go below 0). Small
    widths keep the test fast; everything else is the default configuration."""
    torch.manual_seed(0)
    cfg = SAMLConfig(d_model=32, btp_hidden=32, btp_latent=16, reg_loss="mse")
    b = synthetic_batch(8, 4, 4, seed=11)
    model = SAML(cfg)
    model.setup_from_data([b])
    model.train()
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    totals, ades = [], []
    for _ in range(300):
        terms = saml_loss(model(b), b.fut, b.fut_mask, cfg)
        opt.zero_grad()
        terms.total.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
        opt.step()
        totals.append(float(terms.total.detach()))
        ades.append(float(terms.ade.mean()))
    first, last = totals[0], sum(totals[-10:]) / 10
    assert first > 0 and all(t >= 0 for t in totals)
    assert last <= 0.1 * first, (first, last)
    assert sum(ades[-10:]) / 10 <= 0.2 * ades[0], (ades[0], ades[-10:])


def test_state_dict_carries_the_fitted_normaliser_and_memory():
    b = synthetic_batch(4, 3, 3, seed=12)
    model = _model(12).eval()
    torch.manual_seed(99)
    fresh = SAML(SAMLConfig()).eval()
    fresh.load_state_dict(model.state_dict())
    assert bool(fresh.normalizer.fitted) and bool(fresh.memory.initialised)
    a, c = model(b), fresh(b)
    assert torch.equal(a.loc, c.loc) and torch.equal(a.ti, c.ti)
    assert torch.equal(a.category, c.category)


def test_per_sample_maml_task_gives_each_window_the_forecast_it_gets_alone():
    """The service batches a frame's targets (and a micro-batch of requests) into one forward:
    with maml_task="sample" a forecast does not depend on what it was batched with; with the
    paper's batch task it does (one M' for the whole batch)."""
    b = synthetic_batch(6, 4, 5, seed=3)
    gaps = {}
    for maml_task in ("batch", "sample"):
        model = _model(3, inner_lr=0.5, maml_task=maml_task).eval()
        with torch.no_grad():
            batched = model(b).loc
            alone = torch.cat([model(b.index([i])).loc for i in range(6)])
        gaps[maml_task] = (batched - alone).abs().max().item()
    assert gaps["sample"] < 1e-4
    assert gaps["batch"] > 100 * max(gaps["sample"], 1e-6)


def test_new_options_are_checked_and_old_configs_read_as_the_paper_s():
    with pytest.raises(ValueError, match="maml_task must be one of"):
        SAMLConfig(maml_task="scene")
    with pytest.raises(ValueError, match="csm_rho must be one of"):
        SAMLConfig(csm_rho="fixed")
    old = SAMLConfig().to_dict()
    del old["maml_task"], old["csm_rho"]
    assert SAMLConfig.from_dict(old).maml_task == "batch"
    assert SAMLConfig.from_dict(old).csm_rho == "learned"


def test_training_forward_tracks_the_vigilance_threshold():
    b = synthetic_batch(6, 4, 5, seed=4)
    model = _model(4, csm_rho="tracked").train()
    start = model.memory.rho_center.item()
    out = model(b)
    median = out.memory.s.amax(-1).flatten().median().item()
    assert model.memory.rho_center.item() == pytest.approx(0.9 * start + 0.1 * median, rel=1e-5)
    model.eval()
    model(b)
    assert model.memory.rho_center.item() == pytest.approx(0.9 * start + 0.1 * median, rel=1e-5)
