"""The human: motion-capture clips, the arms' kinematics, retargeting onto a body, the human rendered in the mirror."""
