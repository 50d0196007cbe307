"""Inverse kinematics of the Fetch gripper with mink, over torso + arm joints only."""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np
import numpy.typing as npt

from fetch_tidy import constants as C
from fetch_tidy.scene.fetch_robot import fetch_spec

#: Gripper pointing straight down (its x axis along world -z), fingers closing along world y.
TOP_DOWN_QUAT = np.array([np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0])


@dataclass(frozen=True)
class IKResult:
    """Outcome of :meth:`ArmIK.solve`: joint values (8,) torso + arm, success, and residual errors."""

    q: npt.NDArray[np.float64]
    converged: bool
    position_error: float
    orientation_error: float
    iterations: int


class ArmIK:
    """Differential and iterative IK for the grip site on a robot-only copy of the Fetch model.

    Args:
        solver: QP solver name for mink (``daqp`` by default).
        posture_cost: weight pulling joints toward the seed (keeps solutions near it).
    """

    def __init__(self, solver: str = "daqp", posture_cost: float = 1e-3) -> None:
        self.model = fetch_spec().compile()
        self.configuration = mink.Configuration(self.model)
        self._solver = solver
        J = mujoco.mjtObj.mjOBJ_JOINT
        ids = [mujoco.mj_name2id(self.model, J, n) for n in C.PLANNING_JOINTS]
        self.qpos_idx = self.model.jnt_qposadr[ids]
        frozen = [
            int(self.model.jnt_dofadr[mujoco.mj_name2id(self.model, J, n)]) for n in C.HEAD_JOINTS + C.FINGER_JOINTS
        ]
        self.frame_task = mink.FrameTask(C.GRIP_SITE, "site", position_cost=1.0, orientation_cost=1.0, lm_damping=1e-3)
        self.posture_task = mink.PostureTask(self.model, cost=posture_cost)
        self._constraints = [mink.DofFreezingTask(self.model, dof_indices=frozen)]
        self._limits = [mink.ConfigurationLimit(self.model)]

    def _set(self, q_planning: npt.ArrayLike) -> None:
        q = self.configuration.q.copy()
        q[self.qpos_idx] = q_planning
        self.configuration.update(q)

    def grip_pose(self, q_planning: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics: grip-site position (3,) and wxyz quaternion (4,) for torso + arm values."""
        self._set(q_planning)
        T = self.configuration.get_transform_frame_to_world(C.GRIP_SITE, "site")
        return T.translation(), T.rotation().wxyz

    def velocity(
        self, q_planning: npt.ArrayLike, target_pos: npt.ArrayLike, target_quat: npt.ArrayLike, dt: float
    ) -> npt.NDArray[np.float64]:
        """One differential-IK step: torso + arm joint velocities (8,) moving the grip site toward the target."""
        self._set(q_planning)
        self.frame_task.set_target(
            mink.SE3.from_rotation_and_translation(
                mink.SO3(np.asarray(target_quat, float)), np.asarray(target_pos, float)
            )
        )
        self.posture_task.set_target(self.configuration.q)
        vel = mink.solve_ik(
            self.configuration,
            [self.frame_task, self.posture_task],
            dt,
            self._solver,
            damping=1e-3,
            limits=self._limits,
            constraints=self._constraints,
        )
        return vel[
            self.model.jnt_dofadr[
                [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in C.PLANNING_JOINTS]
            ]
        ]

    def solve(
        self,
        target_pos: npt.ArrayLike,
        target_quat: npt.ArrayLike = TOP_DOWN_QUAT,
        seed: npt.ArrayLike | None = None,
        max_iters: int = 200,
        pos_tol: float = 2e-3,
        rot_tol: float = 1e-2,
        dt: float = 0.05,
    ) -> IKResult:
        """Iterate differential IK from ``seed`` (torso + arm, default the model's zero pose).

        Returns an :class:`IKResult` whose ``converged`` is False when the
        tolerances were not met; its ``q`` is then the best attempt, not a solution.
        """
        q = np.zeros(len(self.qpos_idx)) if seed is None else np.array(seed, dtype=np.float64)
        self._set(q)
        target = mink.SE3.from_rotation_and_translation(
            mink.SO3(np.asarray(target_quat, float)), np.asarray(target_pos, float)
        )
        self.frame_task.set_target(target)
        self.posture_task.set_target(self.configuration.q)
        err_p = err_r = np.inf
        for it in range(1, max_iters + 1):
            vel = mink.solve_ik(
                self.configuration,
                [self.frame_task, self.posture_task],
                dt,
                self._solver,
                damping=1e-3,
                limits=self._limits,
                constraints=self._constraints,
            )
            self.configuration.integrate_inplace(vel, dt)
            e = self.frame_task.compute_error(self.configuration)
            err_p, err_r = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
            if err_p < pos_tol and err_r < rot_tol:
                return IKResult(self.configuration.q[self.qpos_idx].copy(), True, err_p, err_r, it)
        return IKResult(self.configuration.q[self.qpos_idx].copy(), False, err_p, err_r, max_iters)
