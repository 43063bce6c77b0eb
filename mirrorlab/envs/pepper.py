"""SoftBank Robotics' Pepper in the mirror (``mirrorlab/Pepper-v0``): both arms, 12 joints.

The body (joint names and order, limits, max speeds, the named postures, the :class:`AgentSpec`) is in
:mod:`mirrorlab.envs.pepper_body`, which the NAOqi server and backend read too; this module is the env.
"""
from __future__ import annotations

from mirrorlab.envs.mirror import OBS_KEYS, MirrorEnv
from mirrorlab.envs.world import make_world
from mirrorlab.envs.pepper_body import pepper_body
from mirrorlab.envs.pepper_body import (  # noqa: F401  (Pepper's numbers, read from here too)
    ARM, HURRAY, HURRAY_THESIS, JOINT_RANGES, JOINTS, MAX_SPEEDS, PEPPER, STAND_INIT)
from mirrorlab.core.errors import MirrorlabError, unknown_name

BACKENDS = ("pybullet", "naoqi")
"""where Pepper's body is: simulated here (pybullet), or whatever answers NAOqi at a URL"""


class PepperEnv(MirrorEnv):
    """Pepper's two arms learn to take the pose of Pepper's mirror image.

    The thesis's third agent (sections 3.2, 4.2): SoftBank Robotics' Pepper,
    there moved over NAOqi in Choregraphe's simulator. Here a model of its
    torso, head and arms from simple shapes with the real kinematics, joint
    limits, max speeds and masses; the base is fixed, nothing collides, and the
    joints are position controlled like the robot's own motion controller.

    ## Action space

    ``Box(-1, 1, (12,), float32)``; values outside are clipped. One action
    per joint, in NAOqi's order (left arm, then right arm):

    | index | joint | range (rad) | max speed (rad/s) | 5 % step (rad) |
    |---|---|---|---|---|
    | 0, 6 | L/RShoulderPitch (y; + turns the arm down) | +-2.08567 | 7.33998 | 0.2086 |
    | 1, 7 | L/RShoulderRoll (z) | 0.00873 .. 1.56207 / -1.56207 .. -0.00873 | 9.22756 | 0.0777 |
    | 2, 8 | L/RElbowYaw (x) | +-2.08567 | 7.33998 | 0.2086 |
    | 3, 9 | L/RElbowRoll (z) | -1.56207 .. -0.00873 / 0.00873 .. 1.56207 | 9.22756 | 0.0777 |
    | 4, 10 | L/RWristYaw (x) | +-1.82387 | 17.3835 | 0.1824 |
    | 5, 11 | L/RHand (fraction open) | 0.02 .. 0.98 | 12.56 | 0.0480 |

    Table 2 of the thesis: the joint's command changes by a times 5 % of its
    range, executed at 10 % of its max speed, clipped to its limits (see
    :class:`~mirrorlab.envs.actuators.IncrementalAngleActuator`). A frame
    lasts 0.05 s (5 physics steps of 0.01 s), the thesis's sleep between two
    ``changeAngles`` calls; at 10 % of max speed a joint travels at most
    0.1 * max speed * 0.05 s in a frame (0.037 rad for ShoulderPitch), less
    than the 5 % step for every joint but the hands: larger actions
    saturate, as they did on the robot.

    The Hand joints are in NAOqi's unit, the fraction the hand is open. The
    model turns one finger hinge by that many radians (0.02 .. 0.98 rad), so
    the state reads like NAOqi's and the opening shows in pictures.

    ## Observation space

    ``Dict`` with the keys asked for in ``obs_keys`` (all by default):

    | key | shape | content | unit |
    |---|---|---|---|
    | state | (24,) float32 | the 12 joint angles, then the 12 joint speeds, in the action's order | rad (Hand: fraction), rad/s |
    | target_state | (12,) float32 | the target's 12 joint angles | rad (Hand: fraction) |
    | image | (3, 40, 40) uint8 | frontal RGB picture of the agent (its left arm on the picture's right) | |
    | target_image | (3, 40, 40) uint8 | the same camera's picture of the target | |

    The thesis's Pepper images were 64x64 (``image_size=64``).

    ## Rewards

    From the potential D, the Euclidean distance (rad) between the agent's
    12 joint angles and the target's (see ``mirrorlab.envs.rewards``):

    | reward | r_t |
    |---|---|
    | absolute | -D_t |
    | velocity (default) | D_{t-1} - D_t |
    | velocity-costs | D_{t-1} - D_t - 0.1 * abs(a_t) |

    ## Starting state

    "StandInit" (ALRobotPosture's), at rest, every episode: arms hanging,
    elbows slightly bent, hands half open. The target is set after the start
    pose and before the first reward, one of:

    | targets | the target |
    |---|---|
    | "visited" (default) | a pose the arms visited under random movement (the ``poses`` pool) |
    | "balanced" | the same pool, rarely visited poses drawn more often (``mirrorlab.envs.poses.balanced_weights``) |
    | "uniform" | joint angles uniform within the limits (the thesis's random Pepper targets) |
    | "hurray" | the thesis's static target, arms raised (``HURRAY``; Table 6's runs 0 and 1) |

    ## Episode end

    No termination. Truncation after ``episode_frames`` frames (300).

    ## Arguments

    | argument | default | meaning |
    |---|---|---|
    | reward | "velocity" | reward function name |
    | targets | "visited" | "visited", "balanced", "uniform" or "hurray" |
    | poses | "train" | pose pool for visited targets: "train", "test" or a .npz file |
    | episode_frames | 300 | frames per episode |
    | image_size | 40 | side of the observation images, pixels (the thesis: 64) |
    | obs_keys | all four | which observation keys to produce |
    | render_mode | None | "rgb_array": agent and target side by side |
    | render_size | 320 | pixels per side of each half of ``render()`` |
    | speed_fraction | 0.1 | the fraction of each joint's max speed it moves at (the thesis's 10 %; the real robot's speeds: 1) |
    | step_fraction | 0.05 | the most an action moves a joint's command in a frame, as a fraction of its range (the thesis's 5 %) |
    | backend | "pybullet" | "pybullet", or "naoqi": the body is the NAOqi robot at ``url`` |
    | url | "tcp://127.0.0.1:9559" | naoqi: the robot's (or ``serve-pepper``'s) NAOqi URL |
    | camera | None | naoqi: the picture of the robot from an opencv source (device index, stream URL, video file); None: the served simulator's mirror camera |
    | crop | None | naoqi: (x, y, width, height) of the robot in the camera's picture (default: the centre square) |
    | timeout | 5.0 | naoqi: seconds before a call that does not answer counts as hung |
    | user, password | None | naoqi: NAOqi 2.9's login ("nao") |

    ``gymnasium.make("mirrorlab/Pepper-v0", targets="hurray")`` passes them on.

    ## The backend seam

    ``PEPPER`` holds no simulator specifics beyond its model file: the env
    moves the body only through the world's methods. A NAOqi backend for the
    real robot would implement them with ALMotion: ``set_position_targets``
    as ``setAngles(names, angles, fractionMaxSpeed)``, ``commanded_angles``
    as ``getAngles(names, False)``, the angles of ``joint_state`` as
    ``getAngles(names, True)`` (speeds by differencing them over a frame),
    ``set_pose`` as an interpolated ``setAngles`` (or
    ``ALRobotPosture.goToPosture("StandInit", speed)``) that waits until done,
    and ``render`` as a camera picture of the robot. ``backend="naoqi"`` is
    that backend (:class:`mirrorlab.naoqi.backend.NaoqiWorld`, registered with
    :func:`mirrorlab.envs.world.register_world` when ``mirrorlab.naoqi`` is
    imported: the env never imports the robot); the target, mirrorlab's own
    pose, stays a simulated copy.
    """

    def __init__(self, obs_keys: tuple[str, ...] = OBS_KEYS, backend: str = "pybullet", url: str | None = None,
                 camera=None, crop=None, timeout: float = 5.0, user: str | None = None, password: str | None = None,
                 speed_fraction: float | None = None, step_fraction: float | None = None, **kwargs):
        if backend not in BACKENDS:
            raise unknown_name("Pepper backend", str(backend), BACKENDS)
        naoqi_args = {"url": url, "camera": camera, "crop": crop, "user": user, "password": password}
        if backend == "pybullet" and any(v is not None for v in naoqi_args.values()):
            given = ", ".join(k for k, v in naoqi_args.items() if v is not None)
            raise MirrorlabError(f"{given} belong to the naoqi backend: add backend='naoqi'")
        self.backend = backend
        self._naoqi_args = {**naoqi_args, "timeout": timeout}
        # the module's PEPPER, read at call time: control.ceiling.faster_pepper replaces it for a block
        super().__init__(pepper_body(speed_fraction, step_fraction, base=PEPPER), obs_keys=obs_keys, **kwargs)

    def _make_world(self, agent):
        if self.backend == "pybullet":
            return super()._make_world(agent)
        return make_world(self.backend, agent, **self._naoqi_args)  # registered by mirrorlab.naoqi
