"""The thesis's humanoid upper torso in the mirror (``mirrorlab/Humanoid-v0``).

The body (joints, ranges, actuator, camera: the :class:`AgentSpec`) is in :mod:`mirrorlab.envs.humanoid_body`.
"""
from __future__ import annotations

import numpy as np

from mirrorlab.envs.humanoid_body import ELBOW, HUMANOID, SHOULDER_PITCH, SHOULDER_ROLL, humanoid_body  # noqa: F401  (read from here too)
from mirrorlab.envs.mirror import OBS_KEYS, MirrorEnv


class HumanoidEnv(MirrorEnv):
    """An upper torso with two arms that learns to take the pose of its mirror image.

    The thesis's custom humanoid (section 3.3): a torso fixed in space with two
    arms of 6 revolute joints in all (2 per shoulder, 1 per elbow), under
    gravity, with joint limits and collisions between the limbs and the torso,
    driven by torques, photographed from the front.

    The body (``assets/humanoid.urdf``): the torso's centre between the
    shoulders is the origin, x points forward (to the camera), y to the
    body's left, z up. Shoulders at y = -0.17 (right) and +0.17 (left); upper
    arm 0.28 m (1.5 kg), forearm 0.25 m (1.0 kg), hand a ball of radius 0.045 m (0.4 kg);
    a rotor of 0.1 kg m^2 on each shoulder pitch joint (an armature, which
    keeps the explicit damping stable; see the URDF). All joint angles zero:
    both arms hang straight down. Self-collision is on: arms, hands and torso
    cannot pass through each other (the torso stops a hanging arm's roll
    near 0, before its stop).

    ## Action space

    ``Box(-1, 1, (6,), float32)``; values outside are clipped.

    | index | action | unit |
    |---|---|---|
    | 0 | torque on the right shoulder pitch (flexion: + raises the arm forward), 16 * a | N m |
    | 1 | torque on the right shoulder roll (abduction: + raises the arm sideways), 16 * a | N m |
    | 2 | torque on the right elbow (flexion: + bends the forearm forward), 16 * a | N m |
    | 3-5 | the same for the left arm (mirror-image axes: the same signs mean the mirrored motion) | N m |

    Each joint gets torque 16 a - 4 dq (viscous damping 4 N m s/rad): full
    torque moves a free joint at about 4 rad/s and lifts a stretched arm
    against gravity with a factor 2 to spare. One frame is 0.0165 s (4
    physics steps of 0.0165 / 4 s), about 60 frames a second.

    Joint ranges (radians), the same for both arms:

    | joint | range | degrees |
    |---|---|---|
    | shoulder pitch | [-0.8, 2.4] | -46 (back) to 137 (forward, up) |
    | shoulder roll | [-0.4, 2.2] | -23 (across the chest) to 126 (out, up) |
    | elbow | [-0.3, 2.4] | -17 (beyond straight) to 137 (bent) |

    ## Observation space

    ``Dict`` with the keys asked for in ``obs_keys`` (all by default):

    | key | shape | content | unit |
    |---|---|---|---|
    | state | (18,) float32 | x, y, z of the right elbow, right hand, left elbow, left hand; the 6 joint speeds in action order | m, rad/s |
    | target_state | (12,) float32 | the target's 12 key-point coordinates | m |
    | image | (3, 40, 40) uint8 | frontal RGB picture of the agent | |
    | target_image | (3, 40, 40) uint8 | the same camera's picture of the target | |

    The key points lie within 0.7 m of the origin; joint speeds stay below
    20 rad/s (the observation space's bounds). Facing the camera, the body's
    right arm (blue upper arm, orange forearm, red hand) is on the picture's
    left, its left arm (green, purple, yellow) on the right.

    ## Rewards

    From the potential D, the Euclidean distance (m) between the agent's 12
    key-point coordinates and the target's (see ``mirrorlab.envs.rewards``):

    | reward | r_t |
    |---|---|
    | absolute | -D_t |
    | velocity (default) | D_{t-1} - D_t |
    | velocity-costs | D_{t-1} - D_t - 0.1 * abs(a_t) |

    ## Starting state

    Every joint at the middle of its range (arms half raised forward and out,
    elbows half bent) plus uniform noise in [-0.1, 0.1] rad, at rest. The
    thesis code drew the start uniform in [-1.1, 1.1] rad, partly outside the
    joint limits; here the start is always well inside them. The target is a
    pose the body visited under random movement (``targets="visited"``, from
    the ``poses`` pool, clipped onto the ranges: a joint stop gives by up to
    about 0.02 rad when hit at speed) or uniform joint angles within the
    ranges (``targets="uniform"``; about one in eight of those puts an arm
    into the torso or the other arm, a pose the body cannot take, while no
    visited pose does). It is set after the start pose and before the first
    reward.

    ## Episode end

    No termination. Truncation after ``episode_frames`` frames (300).

    ## Arguments

    | argument | default | meaning |
    |---|---|---|
    | reward | "velocity" | reward function name |
    | targets | "visited" | "visited", "balanced" or "uniform" target sampling |
    | poses | "train" | pose pool for visited targets: "train", "test" or a .npz file |
    | episode_frames | 300 | frames per episode |
    | image_size | 40 | side of the observation images, pixels (the thesis code used 64) |
    | obs_keys | all four | which observation keys to produce |
    | render_mode | None | "rgb_array": agent and target side by side |
    | render_size | 320 | pixels per side of each half of ``render()`` |
    | body | "thesis" | the torso's motors: "thesis" (16 N m, free speed 4 rad/s) or "dance" (64 N m, 16 rad/s: :data:`~mirrorlab.envs.humanoid_body.HUMANOID_DANCE`) |

    ``gymnasium.make("mirrorlab/Humanoid-v0", image_size=64)`` passes them on.
    """

    def __init__(self, obs_keys: tuple[str, ...] = OBS_KEYS, body: str = "thesis", **kwargs):
        super().__init__(humanoid_body(body), obs_keys=obs_keys, **kwargs)

    def sample_target(self) -> np.ndarray:
        """A target pose inside the joint ranges (radians).

        A joint stop is a stiff constraint, not a wall: a joint that hits it
        at speed overshoots by up to about one physics step's motion (0.015
        rad measured), and random movement records that. The mirror shows such a
        pose at the stop itself.
        """
        q = super().sample_target()
        return np.clip(q, self.agent.ranges[:, 0], self.agent.ranges[:, 1])
