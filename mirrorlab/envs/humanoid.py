"""The thesis's humanoid upper torso in the mirror (``mirrorlab/Humanoid-v0``)."""
from __future__ import annotations

import numpy as np

from mirrorlab.envs.actuators import TorqueActuator
from mirrorlab.envs.body import AgentSpec, Camera, Physics
from mirrorlab.envs.mirror import OBS_KEYS, MirrorEnv

# Human-like ranges in radians, the same for both arms (the URDF mirrors the
# axes, so equal angles give mirror-image arms). Each contains the
# zero-action rest of a hanging arm (all zeros) with room on both sides, so
# gravity never lays a joint on a stop:
SHOULDER_PITCH = (-0.8, 2.4)  # flexion: -46 deg (arm back) to 137 deg (forward and up)
SHOULDER_ROLL = (-0.4, 2.2)   # abduction: -23 deg (across the chest) to 126 deg (out and up)
ELBOW = (-0.3, 2.4)           # flexion: -17 deg (beyond straight) to 137 deg (bent)

HUMANOID = AgentSpec(
    name="humanoid",
    model="humanoid.urdf",
    # the thesis code's order: right arm, then left
    joints=(
        "right_shoulder_pitch", "right_shoulder_roll", "right_elbow",
        "left_shoulder_pitch", "left_shoulder_roll", "left_elbow",
    ),
    joint_ranges=(SHOULDER_PITCH, SHOULDER_ROLL, ELBOW) * 2,
    # the forearm links' frames sit on the elbows, the hand links' at the hands'
    # centres; the same right-then-left order as the joints (the thesis code
    # listed the left arm's key points first)
    key_points=("right_forearm", "right_hand", "left_forearm", "left_hand"),
    key_point_axes=(0, 1, 2),
    features="key_points",
    # 16 N m is twice the largest gravity torque on a shoulder (8.1 N m, the arm
    # stretched horizontally) and seven times the elbow's (2.2 N m), so full
    # torque lifts an arm out of any pose; free speed 16 / 4 = 4 rad/s. The
    # damping is explicit (one step late), which is stable while
    # b dt / (smallest effective joint inertia) < 2: 4 N m s/rad keeps that
    # under 1 (see the URDF's shoulder rotor).
    actuator=TorqueActuator(scale=16.0, damping=4.0),
    physics=Physics(timestep=0.0165 / 4, frame_skip=4, gravity=9.81),
    # from the front (+x); a 50 deg view 1.8 m away keeps arms stretched
    # sideways (0.75 m out) or towards the camera inside the picture
    camera=Camera(eye=(1.8, 0.0, -0.02), target=(0.0, 0.0, -0.02), up=(0.0, 0.0, 1.0), fov=50.0),
    # the middle of every range: arms half raised forward and out, elbows bent
    start_pose=tuple(float(np.mean(r)) for r in (SHOULDER_PITCH, SHOULDER_ROLL, ELBOW)) * 2,
    start_noise=0.1,
    # measured under random actions: below 9 rad/s (an arm falling with gravity and full torque)
    max_joint_speed=20.0,
    feature_bound=1.0,  # key points lie within 0.17 + 0.53 m of the torso's centre
)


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

    ``gymnasium.make("mirrorlab/Humanoid-v0", image_size=64)`` passes them on.
    """

    def __init__(self, obs_keys: tuple[str, ...] = OBS_KEYS, **kwargs):
        super().__init__(HUMANOID, obs_keys=obs_keys, **kwargs)

    def sample_target(self) -> np.ndarray:
        """A target pose inside the joint ranges (radians).

        A joint stop is a stiff constraint, not a wall: a joint that hits it
        at speed overshoots by up to about one physics step's motion (0.015
        rad measured), and random movement records that. The mirror shows such a
        pose at the stop itself.
        """
        q = super().sample_target()
        return np.clip(q, self.agent.ranges[:, 0], self.agent.ranges[:, 1])
