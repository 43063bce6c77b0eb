"""The thesis's planar reacher in the mirror (``mirrorlab/Reacher-v0``).

The body (links, actuator, camera: the :class:`AgentSpec`) is in :mod:`mirrorlab.envs.reacher_body`.
"""
from __future__ import annotations

import dataclasses

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs.mirror import OBS_KEYS, MirrorEnv
from mirrorlab.envs.reacher_body import REACHER


class ReacherEnv(MirrorEnv):
    """A planar two-link arm that learns to take the pose of its mirror image.

    The thesis's custom reacher (section 3.3): two 0.2 m links hinged about z
    in a horizontal plane (no gravity effect, no friction, no collisions,
    unlimited joints), driven by torques, photographed from above.

    ## Action space

    ``Box(-1, 1, (2,), float32)``; values outside are clipped.

    | index | action | unit |
    |---|---|---|
    | 0 | torque on the shoulder hinge, 2.5 * a | N m |
    | 1 | torque on the elbow hinge, 2.5 * a | N m |

    Each joint obeys A dq/dt = 2.5 a - 1.0 dq: a rotor of inertia A (the
    armature, 0.25 kg m^2 by default) with viscous damping 1 N m s/rad, so full
    torque settles at 2.5 rad/s with a time constant of A seconds. One frame is
    0.0165 s (4 physics steps of 0.0165 / 4 s), about 60 frames a second.

    ## Observation space

    ``Dict`` with the keys asked for in ``obs_keys`` (all by default):

    | key | shape | content | unit |
    |---|---|---|---|
    | state | (6,) float32 | elbow x, y; hand x, y; shoulder speed; elbow speed | m, rad/s |
    | target_state | (4,) float32 | the target's elbow x, y; hand x, y | m |
    | image | (3, 40, 40) uint8 | top-down RGB picture of the agent | |
    | target_image | (3, 40, 40) uint8 | the same camera's picture of the target | |

    The shoulder is at the origin; the key points lie within 0.4 m of it.

    ## Rewards

    From the potential D, the Euclidean distance (m) between the agent's key
    points and the target's (see ``mirrorlab.envs.rewards``):

    | reward | r_t |
    |---|---|
    | absolute | -D_t |
    | velocity (default) | D_{t-1} - D_t |
    | velocity-costs | D_{t-1} - D_t - 0.1 * abs(a_t) |

    ## Starting state

    Both joint angles uniform in [-0.01, 0.01] rad, at rest. The target is a
    pose the arm visited under random movement (``targets="visited"``, from
    the ``poses`` pool) or uniform joint angles in [-pi, pi]
    (``targets="uniform"``). It is set after the start pose and before the
    first reward.

    ## Episode end

    No termination: the arm can always keep trying. Truncation after
    ``episode_frames`` frames (300).

    ## Arguments

    | argument | default | meaning |
    |---|---|---|
    | reward | "velocity" | reward function name |
    | targets | "visited" | "visited", "balanced" or "uniform" target sampling |
    | poses | "train" | pose pool for visited targets: "train", "test" or a .npz file |
    | episode_frames | 300 | frames per episode |
    | image_size | 40 | side of the observation images, pixels |
    | obs_keys | all four | which observation keys to produce |
    | render_mode | None | "rgb_array": agent and target side by side |
    | render_size | 320 | pixels per side of each half of ``render()`` |
    | armature | 0.25 | joint rotor inertia A in kg m^2 (the thesis's model: 1.0) |

    ``gymnasium.make("mirrorlab/Reacher-v0", reward="absolute")`` passes them on.
    """

    def __init__(self, obs_keys: tuple[str, ...] = OBS_KEYS, armature: float | None = None, **kwargs):
        agent = REACHER
        if armature is not None and armature != REACHER.actuator.armature:
            if armature <= 0:
                raise MirrorlabError(f"armature {armature} must be a positive inertia in kg m^2 (the thesis used 1.0)")
            agent = dataclasses.replace(REACHER, actuator=dataclasses.replace(REACHER.actuator, armature=armature))
        super().__init__(agent, obs_keys=obs_keys, **kwargs)
