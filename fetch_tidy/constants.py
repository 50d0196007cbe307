"""Names of the Fetch robot's joints, actuators, sites, bodies and cameras, in one place.

Names are resolved to integer ids once, when a scene is built (see
:class:`fetch_tidy.scene.builder.Scene`); nothing looks names up at step time.
"""

from __future__ import annotations

PREFIX = "robot0:"

#: Torso lift, then the seven arm joints, in kinematic order: the ``joint`` control mode's order.
TORSO_JOINT = PREFIX + "torso_lift_joint"
ARM_JOINTS: tuple[str, ...] = (
    PREFIX + "shoulder_pan_joint",
    PREFIX + "shoulder_lift_joint",
    PREFIX + "upperarm_roll_joint",
    PREFIX + "elbow_flex_joint",
    PREFIX + "forearm_roll_joint",
    PREFIX + "wrist_flex_joint",
    PREFIX + "wrist_roll_joint",
)
PLANNING_JOINTS: tuple[str, ...] = (TORSO_JOINT, *ARM_JOINTS)
HEAD_JOINTS: tuple[str, ...] = (PREFIX + "head_pan_joint", PREFIX + "head_tilt_joint")
FINGER_JOINTS: tuple[str, ...] = (
    PREFIX + "r_gripper_finger_joint",
    PREFIX + "l_gripper_finger_joint",
)
#: Every actuated joint, in actuator order.
ACTUATED_JOINTS: tuple[str, ...] = (*PLANNING_JOINTS, *HEAD_JOINTS, *FINGER_JOINTS)

BASE_BODY = PREFIX + "base_link"
GRIPPER_BODY = PREFIX + "gripper_link"
FINGER_BODIES: tuple[str, ...] = (
    PREFIX + "r_gripper_finger_link",
    PREFIX + "l_gripper_finger_link",
)
#: Site between the fingertips; the end-effector point of the ``ee`` control mode.
GRIP_SITE = PREFIX + "grip"

#: Bodies whose geoms feel gravity compensation (the arm from the shoulder out).
ARM_BODIES: tuple[str, ...] = (
    PREFIX + "shoulder_pan_link",
    PREFIX + "shoulder_lift_link",
    PREFIX + "upperarm_roll_link",
    PREFIX + "elbow_flex_link",
    PREFIX + "forearm_roll_link",
    PREFIX + "wrist_flex_link",
    PREFIX + "wrist_roll_link",
    PREFIX + "gripper_link",
    *FINGER_BODIES,
)

#: Finger travel per finger (m); both fingers together open the gripper to twice this.
FINGER_OPEN = 0.05

HEAD_CAMERA = "head"
SCENE_CAMERAS: tuple[str, ...] = ("front", "left", "top", "right")
RENDER_CAMERA = "render"
CAMERAS: tuple[str, ...] = (HEAD_CAMERA, *SCENE_CAMERAS, RENDER_CAMERA, "gripper")
GRIPPER_CAMERA = "gripper"
