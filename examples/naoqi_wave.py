"""Raise Pepper's right arm and wave: a plain NAOqi program, written for a real robot.

Nothing in it knows about mirrorlab. Point it at a robot or at the simulator
with libqi's own option:

    python examples/naoqi_wave.py --qi-url=tcp://192.168.1.10:9559   # a Pepper on NAOqi 2.5
    python -m mirrorlab serve-pepper &                                # or the served simulator,
    python examples/naoqi_wave.py --qi-url=tcp://127.0.0.1:9559       # at its default address

It prints the right arm's measured angles (radians) after each move and ends
with the robot at rest.
"""
import sys

import qi

ARM = ["RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw", "RHand"]


def main():
    app = qi.Application(sys.argv)  # reads --qi-url (default tcp://127.0.0.1:9559)
    app.start()
    motion = app.session.service("ALMotion")
    posture = app.session.service("ALRobotPosture")

    motion.wakeUp()
    posture.goToPosture("StandInit", 0.5)
    # the arm up, the elbow bent, the hand open: 1.5 s, blocking
    raised = [-1.0, -0.3, 1.2, 1.0, 0.0, 0.9]
    motion.angleInterpolation(ARM, raised, [1.5] * len(ARM), True)
    print("raised:", " ".join(f"{a:+.3f}" for a in motion.getAngles(ARM, True)))
    # wave: the elbow swings twice, keyframes relative to where it is
    motion.angleInterpolation("RElbowRoll", [-0.5, 0.0, -0.5, 0.0], [0.4, 0.8, 1.2, 1.6], False)
    print("waved: ", " ".join(f"{a:+.3f}" for a in motion.getAngles(ARM, True)))
    # a non-blocking target at 20 % of max speed, then the same read back as the command
    motion.setAngles("RWristYaw", 1.0, 0.2)
    print("wrist command:", f"{motion.getAngles('RWristYaw', False)[0]:+.3f}")
    motion.rest()
    print("at rest:", motion.robotIsWakeUp() is False)


if __name__ == "__main__":
    main()
