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
#: IK seed of the ``ready`` arm pose (torso + arm), elbow up.
READY_SEED = np.array([0.2, 0.0, 0.6, 0.0, 1.5, 0.0, 1.0, 0.0])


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
        self.dof_idx = self.model.jnt_dofadr[ids]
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

    def _aim(self, q_planning: npt.ArrayLike, target_pos: npt.ArrayLike, target_quat: npt.ArrayLike) -> None:
        """Start from ``q_planning`` with the grip-site target set and the posture held at the start."""
        self._set(q_planning)
        rot = mink.SO3(np.asarray(target_quat, dtype=np.float64))
        self.frame_task.set_target(
            mink.SE3.from_rotation_and_translation(rot, np.asarray(target_pos, dtype=np.float64))
        )
        self.posture_task.set_target(self.configuration.q)

    def _velocity(self, dt: float) -> npt.NDArray[np.float64]:
        return mink.solve_ik(
            self.configuration,
            [self.frame_task, self.posture_task],
            dt,
            self._solver,
            damping=1e-3,
            limits=self._limits,
            constraints=self._constraints,
        )

    def grip_pose(self, q_planning: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics: grip-site position (3,) and wxyz quaternion (4,) for torso + arm values."""
        self._set(q_planning)
        T = self.configuration.get_transform_frame_to_world(C.GRIP_SITE, "site")
        return T.translation(), T.rotation().wxyz

    def velocity(
        self, q_planning: npt.ArrayLike, target_pos: npt.ArrayLike, target_quat: npt.ArrayLike, dt: float
    ) -> npt.NDArray[np.float64]:
        """One differential-IK step: torso + arm joint velocities (8,) moving the grip site toward the target."""
        self._aim(q_planning, target_pos, target_quat)
        return self._velocity(dt)[self.dof_idx]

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
        tolerances were not met; its ``q`` is then the closest attempt, not a solution.
        """
        q = np.zeros(len(self.qpos_idx)) if seed is None else np.array(seed, dtype=np.float64)
        self._aim(q, target_pos, target_quat)
        best = (np.inf, np.inf, self.configuration.q[self.qpos_idx].copy())
        for it in range(1, max_iters + 1):
            self.configuration.integrate_inplace(self._velocity(dt), dt)
            e = self.frame_task.compute_error(self.configuration)
            err_p, err_r = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
            if err_p + 0.1 * err_r < best[0] + 0.1 * best[1]:
                best = (err_p, err_r, self.configuration.q[self.qpos_idx].copy())
            if err_p < pos_tol and err_r < rot_tol:
                return IKResult(self.configuration.q[self.qpos_idx].copy(), True, err_p, err_r, it)
        return IKResult(best[2], False, best[0], best[1], max_iters)

    def solve_seeds(
        self, target_pos: npt.ArrayLike, target_quat: npt.ArrayLike, seeds: list[npt.NDArray[np.float64]]
    ) -> IKResult:
        """:meth:`solve` from each seed in turn; the first converged result, else the closest failure."""
        best: IKResult | None = None
        for seed in seeds:
            r = self.solve(target_pos, target_quat, seed)
            if r.converged:
                return r
            if best is None or r.position_error < best.position_error:
                best = r
        if best is None:
            raise ValueError("solve_seeds needs at least one seed")
        return best

    def line(
        self, q_start: npt.ArrayLike, end_pos: npt.ArrayLike, quat: npt.ArrayLike, step: float = 0.02
    ) -> tuple[npt.NDArray[np.float64], bool]:
        """Waypoints (n, 8) moving the grip site in a straight line from where ``q_start`` puts it to ``end_pos``.

        Each waypoint is solved from the previous one, every ``step`` metres; the flag
        is False (and the waypoints stop) where a point has no converged solution.
        """
        q = np.asarray(q_start, dtype=np.float64)
        p0, _ = self.grip_pose(q)
        p1 = np.asarray(end_pos, dtype=np.float64)
        n = max(1, int(np.ceil(np.linalg.norm(p1 - p0) / step)))
        out = [q]
        for t in np.linspace(0.0, 1.0, n + 1)[1:]:
            r = self.solve(p0 + (p1 - p0) * t, quat, out[-1])
            if not r.converged:
                return np.array(out), False
            out.append(r.q)
        return np.array(out), True
