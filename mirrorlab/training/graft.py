"""Starting a run from other runs' weights (``init_policy``, ``init_pixels``): fine-tunes and grafts.

:func:`start_from` puts ``init_policy``'s weights into a new run's policy: a checkpoint of the same
env and approach (a fine-tune), or a modular one grafted into a pixel or tracking network, as below.
:func:`init_pixels` starts a pixel network's convolutions from a pretrained pixel reader.

Semi-modular (:func:`graft_coordination`). The semi-modular network (Figure 15)
reads everything the modular one (Figure 14) reads, the state and the target
state, and the two pictures besides. Its first layer is
``Linear(pixel_dim + state_dim + target_dim, hidden)`` on ``cat(pixel features,
state, target state)``; the modular network's is ``Linear(state_dim + target_dim,
hidden)`` on ``cat(state, target state)``. Copy the modular layer into the state
and target-state columns, set the pixel columns to zero, copy every later layer,
the action spread and the observation statistics, and the semi-modular network
computes exactly the modular one's function, whatever its convolutions compute: a
function-preserving growth of the network (Net2Net, Chen et al. 2016). Training
then starts from the modular policy's skill, and PPO decides how much the
pictures add; the gradient reaches the pixel columns at once (it is the hidden
layer's error times the pixel features, not zero), and the convolutions as soon
as those columns are.

Combined (:func:`graft_readout`). The combined network (Figure 16) is not told
the target state: it must see it. A pixel reader (``understand --network
target-pixels``: the same convolutions, then a linear read-out
``target_state ~ R @ features + r``) is loaded into its convolutions first
(``init_pixels``). The modular first layer's target-state columns act on the
normalised target ``(t - mu) / sigma``; put the reader's guess in its place and
the product is again linear in the pixel features:

    W_t (R f + r - mu) / sigma = (W_t / sigma) R f + (W_t / sigma)(r - mu),

so the pixel columns become ``(W_t / sigma) @ R`` and the bias takes the
constant. The combined network then computes the modular policy acting on the
reader's guess, the modular row's "understanding" set-up inside one network of
Table 5's combined shape, and PPO trains it end to end from there. (Exact up to
the running normalisation's clip at 10 standard deviations, far outside any
target the modular policy was trained on.)

Tracking (:func:`graft_tracking`). The tracking network reads the modular one's inputs
and the target's velocity after them: the same growth as the semi-modular one, the
velocity columns zero, so it starts as the modular policy on a moving target. The residual tracking
network (:func:`graft_residual`) holds the modular actor as its frozen still-target part.

No parameter is added or removed: the networks are Table 5's (the tracking network's
count is its own, :class:`mirrorlab.learning.networks.TrackingNet`).
"""
from __future__ import annotations

from pathlib import Path

import torch

from mirrorlab.learning.auxiliary import HEAD
from mirrorlab.core.checkpoint import load_checkpoint
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.learning.loaders import load_pixel_reader
from mirrorlab.learning.networks import TRACKING_APPROACHES
from mirrorlab.learning.policies import load_weights, refuse_evaluation_only


def _check_keys(ours: dict, theirs: dict, path, ours_only=("net.pixels.", "aux_head."), theirs_only=()) -> None:
    """One-line error when the modular run was trained with other network settings."""
    missing = sorted(k for k in set(ours) - set(theirs) if not k.startswith(ours_only))
    extra = sorted(k for k in set(theirs) - set(ours) if not (theirs_only and k.startswith(theirs_only)))
    if missing or extra:
        names = ", ".join((missing + extra)[:3])
        raise MirrorlabError(f"init_policy {path} is a modular policy with other network settings ({names}): "
                             f"start from one trained with this run's hidden, separate_critic, learned_std and "
                             f"obs_norm")


def _shape_error(path, key, theirs, ours) -> MirrorlabError:
    return MirrorlabError(f"init_policy {path}: its {key} is {tuple(theirs.shape)}, this network's "
                          f"{tuple(ours.shape)}: start from a modular run of the same agent and hidden")


def _is_first_layer(key: str) -> bool:
    return key.endswith("trunk.0.weight") or key.endswith("trunk.0.bias")


def graft_coordination(policy, ckpt: dict, path) -> None:
    """Make ``policy`` (a semi-modular :class:`mirrorlab.learning.ppo.Policy`) act as the modular
    checkpoint ``ckpt`` (loaded from ``path``); see the module docstring.

    Shapes: the modular first layers are (hidden, state_dim + target_dim); the
    semi-modular ones (hidden, pixel_dim + state_dim + target_dim), the pixel
    columns first. A modular run trained with other network settings (hidden
    width, a separate critic, learned spread, observation statistics) does not
    fit: a one-line error names the setting.
    """
    theirs = ckpt["policy"]
    ours = policy.state_dict()
    pixel_dim = policy.net.pixel_dim
    _check_keys(ours, theirs, path)
    grown = {}
    for key, value in theirs.items():
        target = ours[key]
        if key.endswith(".0.weight") and target.shape != value.shape:  # a trunk's first layer
            if target.shape != (value.shape[0], pixel_dim + value.shape[1]):
                raise _shape_error(path, key, value, target)
            value = torch.cat([torch.zeros(value.shape[0], pixel_dim, dtype=value.dtype), value], dim=1)
        elif target.shape != value.shape:
            raise _shape_error(path, key, value, target)
        grown[key] = value
    policy.load_state_dict({**ours, **grown})


def compose_readout(w_target: torch.Tensor, mu: torch.Tensor, sigma: torch.Tensor, read_w: torch.Tensor,
                    read_b: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The first layer's pixel columns and bias shift that read the target through a linear read-out.

    ``w_target`` (hidden, target_dim): the modular layer's target-state columns, which act
    on the normalised target ``(t - mu) / sigma`` (``mu``, ``sigma``: (target_dim,), metres);
    ``read_w`` (target_dim, pixel_dim), ``read_b`` (target_dim,): the read-out
    ``t ~ read_w @ f + read_b`` of pixel features ``f``. Returns (pixel columns
    (hidden, pixel_dim), bias shift (hidden,)), so that
    ``w_target @ ((read_w @ f + read_b - mu) / sigma) == columns @ f + shift``.
    """
    scaled = w_target / sigma  # (hidden, target_dim): the columns on the unnormalised target
    return scaled @ read_w, scaled @ (read_b - mu)


def graft_readout(policy, ckpt: dict, path) -> None:
    """Make ``policy`` (a combined :class:`mirrorlab.learning.ppo.Policy` whose convolutions and
    ``aux_head`` hold a pixel reader) act as the modular checkpoint ``ckpt`` would on
    the reader's guess of the target state; see the module docstring.

    Shapes: the modular first layers are (hidden, state_dim + target_dim) on
    cat(state, target state); the combined ones (hidden, pixel_dim + state_dim) on
    cat(pixel features, state); the read-out ``aux_head`` is (target_dim, pixel_dim).
    """
    theirs = ckpt["policy"]
    ours = policy.state_dict()
    read_w = policy.aux_head.weight.detach()  # (target_dim, pixel_dim)
    read_b = policy.aux_head.bias.detach()  # (target_dim,)
    pixel_dim, target_dim = policy.net.pixel_dim, read_w.shape[0]
    _check_keys(ours, theirs, path, theirs_only=("norms.target_state.",))
    if "norms.target_state.mean" in theirs:
        mu = theirs["norms.target_state.mean"]
        sigma = torch.sqrt(theirs["norms.target_state.var"] + 1e-8)  # as RunningNorm divides
    else:
        mu, sigma = torch.zeros(target_dim), torch.ones(target_dim)
    grown = {}
    for key, value in theirs.items():
        if key.startswith("norms.target_state."):
            continue  # the combined network observes no target state
        target = ours[key]
        if _is_first_layer(key):
            layer = key.rsplit(".", 1)[0]
            weight, bias = theirs[layer + ".weight"], theirs[layer + ".bias"]
            state_dim = weight.shape[1] - target_dim
            if ours[layer + ".weight"].shape != (weight.shape[0], pixel_dim + state_dim):
                raise _shape_error(path, layer + ".weight", weight, ours[layer + ".weight"])
            columns, shift = compose_readout(weight[:, state_dim:], mu, sigma, read_w, read_b)
            value = torch.cat([columns, weight[:, :state_dim]], dim=1) if key.endswith(".weight") else bias + shift
        elif target.shape != value.shape:
            raise _shape_error(path, key, value, target)
        grown[key] = value.to(target.dtype)
    policy.load_state_dict({**ours, **grown})


def graft_tracking(policy, ckpt: dict, path) -> None:
    """Make ``policy`` (a tracking :class:`mirrorlab.learning.ppo.Policy`, :class:`mirrorlab.learning.networks.TrackingNet`)
    act exactly as the modular checkpoint ``ckpt`` (loaded from ``path``): the same growth as
    :func:`graft_coordination`, the new columns last.

    Shapes: the modular first layers are (hidden, state_dim + target_dim) on cat(state, target
    state); the tracking ones (hidden, state_dim + 2 target_dim) on cat(state, target state,
    target velocity). The velocity columns start at zero, so the grown network computes the
    modular policy whatever the velocity is (and whatever its observation statistics, which
    start fresh), and PPO learns what the velocity adds; their gradient is not zero.
    """
    theirs = ckpt["policy"]
    ours = policy.state_dict()
    _check_keys(ours, theirs, path, ours_only=("norms.target_velocity.", "norms.target_history."))
    grown = {}
    for key, value in theirs.items():
        target = ours[key]
        if key.endswith("trunk.0.weight") and target.shape != value.shape:
            extra = target.shape[1] - value.shape[1]
            if target.shape[0] != value.shape[0] or extra <= 0:
                raise _shape_error(path, key, value, target)
            value = torch.cat([value, torch.zeros(value.shape[0], extra, dtype=value.dtype)], dim=1)
        elif target.shape != value.shape:
            raise _shape_error(path, key, value, target)
        grown[key] = value
    policy.load_state_dict({**ours, **grown})


def graft_residual(policy, ckpt: dict, path) -> None:
    """Put the modular checkpoint ``ckpt`` (loaded from ``path``) into a residual tracking policy
    (:class:`mirrorlab.learning.networks.ResidualTrackingNet`) as its frozen still-target part: the modular actor's
    trunk and mean head into ``net.base``, its critic grown as :func:`graft_tracking` grows it (velocity
    columns zero), its action spread and observation statistics as they are. The correction keeps its
    random trunk and zero head, so the policy starts as the modular one, and stays it on a still target.

    Shapes: the modular actor's first layer is (hidden, state_dim + target_dim), its critic's too; the
    residual critic's (hidden, state_dim + 2 target_dim)."""
    theirs = ckpt["policy"]
    ours = policy.state_dict()
    if "net.critic_trunk.0.weight" not in theirs:
        raise MirrorlabError(f"init_policy {path} has no separate critic: a tracking-residual run grows from a "
                             f"modular run trained with separate_critic=true")
    moved = {}
    for key, value in theirs.items():
        if key.startswith(("net.trunk.", "net.mean.")):
            key = "net.base." + key[len("net."):]
        elif key == "net.critic_trunk.0.weight":
            extra = ours[key].shape[1] - value.shape[1]
            value = torch.cat([value, torch.zeros(value.shape[0], extra, dtype=value.dtype)], dim=1)
        if key not in ours:
            raise MirrorlabError(f"init_policy {path} is a modular policy with other network settings ({key}): "
                                 f"start from one trained with this run's learned_std and obs_norm")
        if ours[key].shape != value.shape:
            raise _shape_error(path, key, value, ours[key])
        moved[key] = value
    missing = [k for k in ours if k not in moved and not k.startswith(("net.trunk.", "net.mean.", "norms.target_velocity."))]
    if missing:
        raise MirrorlabError(f"init_policy {path} is a modular policy with other network settings ({missing[0]}): "
                             f"start from one trained with this run's learned_std and obs_norm")
    policy.load_state_dict({**ours, **moved})


def init_pixels(policy, path: str | Path, env: str, image_size: int) -> None:
    """Start a pixel policy's convolutions (and the combined network's auxiliary read-out)
    from a pretrained :class:`mirrorlab.learning.understanding.PixelReader` (``understand --network pixels``)."""
    net = policy.net
    maps = tuple(m.out_channels for m in net.pixels if isinstance(m, torch.nn.Conv2d))
    reader, _ = load_pixel_reader(path, env, image_size, maps)
    net.pixels.load_state_dict(reader.pixels.state_dict())
    head = getattr(policy, HEAD, None)
    if head is not None:  # the reader's last feature_dim outputs read the target pose
        f = head.out_features
        with torch.no_grad():
            head.weight.copy_(reader.readout.weight[-f:])
            head.bias.copy_(reader.readout.bias[-f:])


def start_from(policy, path: str | Path, env: str, approach: str, init_pixels: str = "") -> None:
    """Put ``init_policy``'s weights into a new run's ``policy``: a checkpoint of the same
    env and approach (a fine-tune), or a modular one grafted in: a semi-modular or tracking run
    starts as the modular policy; a combined run, which is not told the target state, starts as the
    modular policy acting on what its pixel reader (``init_pixels``, already loaded into
    ``policy``) reads from the target image."""
    start = load_checkpoint(path, {"env": env})
    refuse_evaluation_only(start, path)
    if start["approach"] == approach:
        load_weights(policy, start, path)
    elif start["approach"] == "modular" and approach == "semi-modular":
        graft_coordination(policy, start, path)
    elif start["approach"] == "modular" and approach == "tracking-residual":
        graft_residual(policy, start, path)
    elif start["approach"] == "modular" and approach in TRACKING_APPROACHES:
        graft_tracking(policy, start, path)
    elif start["approach"] == "modular" and approach == "combined":
        if not init_pixels or getattr(policy, HEAD, None) is None:
            raise MirrorlabError(f"init_policy {path} is a modular run: a combined run starts from one only through "
                                 f"a pixel reader that sees the target (add --set init_pixels=READER/best.pt, made "
                                 f"by `understand --network target-pixels`, and keep aux_target_coef above 0)")
        graft_readout(policy, start, path)
    else:
        raise MirrorlabError(f"init_policy {path} is a {start['approach']} run: a {approach} run starts from one "
                             f"of its own approach (or, semi-modular, combined and tracking, from a modular one)")


@torch.no_grad()
def scale_action_mean(policy, gain: float) -> None:
    """Multiply ``policy``'s action mean by ``gain``: its last actor layer (``net.mean``, (A, hidden) and
    (A,)) scaled. The mean is linear in that layer, so the policy's mean is exactly ``gain`` times what it
    was, and with :mod:`mirrorlab.learning.zero_at_target` still zero at the target."""
    head = getattr(policy.net, "mean", None)
    if not isinstance(head, torch.nn.Linear):
        raise MirrorlabError(f"init_action_gain needs a network whose action mean is one linear layer (net.mean); "
                             f"{type(policy.net).__name__} has none")
    head.weight.mul_(gain)
    head.bias.mul_(gain)

