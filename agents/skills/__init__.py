"""The skills every tidying agent shares: the robot interface, the arm executor, pick-and-place and the move loop.

Skills act only through :class:`~fetch_tidy.agents.skills.robot.Robot` (joint commands, joint
state, cameras, the gripper); they never import the env's module or reach into the simulator.
"""
