"""Profiles (sampling rate, horizons) and the SAML model configuration.

Every hyper-parameter of the paper is a field here with the paper's value as its default
(embedding 64; temporal Transformer 2 layers x 4 heads; Bayesian MLPs 2 x 128 hidden; Adam lr
5e-4; MAML inner lr 1e-3; lambda1 = lambda2 = 1).

History length convention: ``history_steps`` *includes* the current frame. The highway profile's
15 frames at 5 Hz therefore span t_now - 2.8 s ... t_now (the paper's "3 s, 15 frames").
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

ABLATIONS = ("none", "no_btp", "no_iae", "no_csm", "no_maml")
REG_LOSSES = ("laplace_nll", "mse", "mse_laplace")
KINEMATIC_PRIORS = ("cv", "acceleration")
MAML_TASKS = ("batch", "sample")
CSM_RHOS = ("learned", "tracked")


@dataclass(frozen=True)
class Profile:
    """Sampling and scene-extent settings that a checkpoint is trained for.

    Attributes:
        name: profile name.
        dt: model step in seconds.
        history_steps: observed frames, current frame included.
        future_steps: predicted frames after the current one.
        num_modes: default K.
        max_agents: neighbours kept per target (nearest first), target excluded.
        max_lanes: lane segments kept per target (nearest first).
        lane_points: points per lane segment.
        lane_spacing: metres between resampled lane points.
        radius: metres around the target within which neighbours and lanes are kept.
        batch_size: the paper's training batch size for this kind of data.
    """

    name: str
    dt: float
    history_steps: int
    future_steps: int
    num_modes: int
    max_agents: int
    max_lanes: int
    lane_points: int
    lane_spacing: float
    radius: float
    batch_size: int

    @property
    def history_seconds(self) -> float:
        return (self.history_steps - 1) * self.dt

    @property
    def future_seconds(self) -> float:
        return self.future_steps * self.dt

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


PROFILES: dict[str, Profile] = {
    # NGSIM / highD: 5 Hz, 3 s history (15 frames), 5 s future (25 frames).
    "highway": Profile("highway", 0.2, 15, 25, 6, 32, 64, 20, 2.5, 80.0, 256),
    # nuScenes: 2 Hz, 2 s history (5 frames incl. current), 6 s future (12 frames).
    "urban": Profile("urban", 0.5, 5, 12, 10, 32, 64, 20, 1.0, 50.0, 32),
    # ETH/UCY: 2.5 Hz, 3.2 s of observation (8 frames), 4.8 s future (12 frames), K = 20.
    "pedestrian": Profile("pedestrian", 0.4, 8, 12, 20, 32, 16, 20, 0.5, 15.0, 64),
}


def get_profile(name: str) -> Profile:
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"unknown profile {name!r}; choose one of {sorted(PROFILES)}") from None


@dataclass
class RSSConfig:
    """Constants of the Responsibility-Sensitive Safety distances and the risk function.

    Defaults follow Shalev-Shwartz et al. (2017) and common RSS parameterisations:
    reaction time 0.5 s, max acceleration 3.5 m/s^2 during it, min comfortable braking 4 m/s^2,
    max braking 8 m/s^2; lateral: 0.2 m/s^2 lateral acceleration, 0.8 m/s^2 lateral braking,
    0.3 m margin; pedestrians react in 1.0 s. The risk function
    ``1 - (1 + [d_safe - d]_+ / (beta d_safe))^-alpha`` uses alpha = 2, beta = 0.5.
    """

    reaction_time: float = 0.5
    reaction_time_ped: float = 1.0
    a_max: float = 3.5
    b_min: float = 4.0
    b_max: float = 8.0
    a_lat_max: float = 0.2
    b_lat_min: float = 0.8
    lat_margin: float = 0.3
    alpha: float = 2.0
    beta: float = 0.5
    alpha_lat: float = 2.0
    beta_lat: float = 0.5


@dataclass
class SAMLConfig:
    """Hyper-parameters of SAML. Defaults are the paper's (appendix E.3) or documented choices.

    Attributes that the paper leaves open are documented where they are used.
    """

    profile: str = "highway"
    num_modes: int = 6
    input_dim: int = 6  # per-step features: x, y, vx, vy, cos(heading), sin(heading)
    num_agent_types: int = 4
    d_model: int = 64
    temporal_layers: int = 2
    temporal_heads: int = 4
    attn_heads: int = 4
    dropout: float = 0.0
    # Bayesian Tail Perceiver
    btp_hidden: int = 128
    btp_latent: int = 64
    btp_prior_sigma: float = 1.0
    btp_init_rho: float = -5.0  # softplus(-5) ~ 0.0067 initial posterior std
    btp_kl_temperature: float = 1e-3  # lambda in alpha_m = softmax(lambda * KL_m)
    btp_mc_samples: int = 16
    # Meta-Memory Adaptation
    num_categories: int = 5
    memory_momentum: float = 0.9
    csm_tau: float = 5.0
    csm_gamma: float = 10.0
    # rho is compared with max(s), and s is the cosine scaled by tau (paper eq. s = cos * tau),
    # so it lives on [-tau, tau]. 0.9 tau keeps the gate lambda = sigmoid(gamma (max s - rho))
    # in its active range after memory initialisation (measured max s ~ 4.4 at tau = 5); an
    # initial rho far below max s saturates lambda at 1 and silences the cognitive set.
    csm_rho_init: float = 4.5
    # "learned": rho is the paper's learnable threshold, initialised at csm_rho_init. As the
    # features train, max s can fall far below it (python -m model.training.memory_probe), and
    # lambda then saturates at 0 (g' = b_tail for every window) and its gradient to rho vanishes.
    # "tracked": rho = a running median of max s over training batches (momentum
    # memory_momentum) plus a learnable offset initialised at 0, so the gate stays in range.
    csm_rho: str = "learned"
    inner_lr: float = 1e-3
    inner_steps: int = 1
    # What one MAML task is: "batch" (the paper's L_proto, a mean over the batch, so one M'
    # shared by the whole batch and a window's forecast depends on the windows batched with it)
    # or "sample" (each window adapts M on its own K mode tokens: M'_b, batch-independent).
    maml_task: str = "batch"
    # Tail metrics
    neighbor_radius: float = 30.0  # R of the agent density R_ad, metres
    rss: RSSConfig = field(default_factory=RSSConfig)
    # Losses and optimisation
    # Regression of the best mode: "mse" (the paper's wording; the scales are not trained),
    # "laplace_nll" (locations and scales by the Laplace likelihood) or "mse_laplace" (locations
    # by squared error, scales by the Laplace likelihood at the detached locations).
    reg_loss: str = "mse_laplace"
    # The decoder's physical prior: "acceleration" (constant velocity plus the recent acceleration
    # with learned per-step gains; model/saml/decoder.py) or "cv" (constant velocity alone, the
    # prior of checkpoints written before the option existed).
    kinematic_prior: str = "acceleration"
    lambda_cls: float = 1.0
    # Mode-classification target: "hard" = one-hot on the best mode (the paper's WTA); "soft" =
    # softmax(-ADE_k / cls_temperature) over modes (detached), which also tells the classifier
    # how close the runner-up modes were.
    cls_target: str = "hard"
    cls_temperature: float = 1.0  # metres of ADE
    # Weight of the expected ADE under the predicted mode probabilities, sum_k p_k ADE_k (ADEs
    # detached), added to the classification loss (and to the mode-head refit's); 0: the paper's
    # cross-entropy alone. Cross-entropy learns which mode is most often the best; the most likely
    # mode's error (minADE_1, RMSE) is lowest for the mode with the lowest expected error, which on
    # small data sets is often a different one.
    cls_expected_ade: float = 0.0
    # Weight of a squared-error term on mode 0 for every window, winner or not, added to the
    # regression loss; 0: winner-takes-all alone (the paper's). The winner-takes-all modes
    # specialise, so none of them is the conditional mean that minimises the most likely mode's
    # RMSE; this term makes mode 0 that mean.
    mean_mode_weight: float = 0.0
    # Windows the ELBO's KL weight 1 / N counts; 0: the training split's own size. A fine-tuning
    # on a few hundred windows from a checkpoint pretrained on tens of thousands would weigh the
    # Tail Perceiver's KL far more than the pretraining did and pull the pretrained posterior back
    # towards the prior; the ELBO over both data sets counts N_pretrain + N_finetune
    # (``saml train --kl-windows pooled`` sets it).
    kl_num_train: int = 0
    lambda1: float = 1.0  # Tail-Index rank loss
    lambda2: float = 1.0  # meta loss
    w_sep: float = 1.0
    w_maml: float = 1.0
    sep_margin: float = 0.5
    lr: float = 5e-4
    weight_decay: float = 0.0
    grad_clip: float = 5.0
    ablation: str = "none"

    def __post_init__(self) -> None:
        if self.ablation not in ABLATIONS:
            raise ValueError(f"ablation must be one of {ABLATIONS}, got {self.ablation!r}")
        if self.reg_loss not in REG_LOSSES:
            raise ValueError(f"reg_loss must be one of {REG_LOSSES}, got {self.reg_loss!r}")
        if self.kinematic_prior not in KINEMATIC_PRIORS:
            raise ValueError(f"kinematic_prior must be one of {KINEMATIC_PRIORS}, got {self.kinematic_prior!r}")
        if self.csm_rho not in CSM_RHOS:
            raise ValueError(f"csm_rho must be one of {CSM_RHOS}, got {self.csm_rho!r}")
        if self.maml_task not in MAML_TASKS:
            raise ValueError(f"maml_task must be one of {MAML_TASKS}, got {self.maml_task!r}")
        if self.cls_target not in ("hard", "soft"):
            raise ValueError(f"cls_target must be 'hard' or 'soft', got {self.cls_target!r}")
        if self.cls_temperature <= 0:
            raise ValueError(f"cls_temperature must be > 0, got {self.cls_temperature}")
        if self.cls_expected_ade < 0:
            raise ValueError(f"cls_expected_ade must be >= 0, got {self.cls_expected_ade}")
        if self.mean_mode_weight < 0:
            raise ValueError(f"mean_mode_weight must be >= 0, got {self.mean_mode_weight}")
        if self.kl_num_train < 0:
            raise ValueError(f"kl_num_train must be >= 0, got {self.kl_num_train}")
        if isinstance(self.rss, dict):
            self.rss = RSSConfig(**self.rss)

    @property
    def profile_obj(self) -> Profile:
        return get_profile(self.profile)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "SAMLConfig":
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown SAMLConfig fields: {sorted(unknown)}")
        # configs written before these options existed: constant velocity, one MAML task per batch
        return cls(**{"kinematic_prior": "cv", "maml_task": "batch", "csm_rho": "learned", **d})

    def replace(self, **kw: Any) -> "SAMLConfig":
        return replace(self, **kw)

    @classmethod
    def for_profile(cls, profile: str, **kw: Any) -> "SAMLConfig":
        p = get_profile(profile)
        kw.setdefault("num_modes", p.num_modes)
        return cls(profile=profile, **kw)
