"""RobotKinematics: forward kinematics and Jacobians of one robot, in its own robot frame R."""

import functools

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from .robot_specs import IIWA_MALLET_WELD_PITCH, robot_spec

# Points whose height the link constraint watches (SPEC section 6): elbow and wrist of the iiwa.
IIWA_LINK_BODIES = ("iiwa_link_4", "iiwa_link_7")


@functools.lru_cache(maxsize=None)
def _robot_plant(kind: str):
    """(plant, robot instance) of ``kind``, built once per process: a finalized plant is read-only,
    and every RobotKinematics keeps its own Context of it."""
    spec = robot_spec(kind)
    plant = MultibodyPlant(0.0)
    (instance,) = Parser(plant).AddModels(str(spec.model_file))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(spec.base_link, instance))
    if spec.mallet_model_file is not None:
        (mallet,) = Parser(plant, "tool").AddModels(str(spec.mallet_model_file))
        plant.WeldFrames(
            plant.GetFrameByName(spec.ee_frame, instance),
            plant.GetFrameByName("mallet", mallet),
            RigidTransform(RotationMatrix.MakeYRotation(IIWA_MALLET_WELD_PITCH)),
        )
    plant.Finalize()
    return plant, instance


class RobotKinematics:
    """A robot-only MultibodyPlant with its base at the origin, so that every result is in R (the
    plant is shared by the instances of one kind; each has its own Context).

    Agents and evaluators use it for the ee and link positions from (possibly noisy) joint angles,
    without touching the world's plant. It keeps one scratch Context, overwritten by every call: it
    holds no state, but one instance must not be shared between threads.
    """

    def __init__(self, kind: str):
        self.spec = spec = robot_spec(kind)
        self.plant, instance = plant, instance = _robot_plant(kind)
        self.instance = instance
        self._context = plant.CreateDefaultContext()
        self._ee = plant.GetFrameByName(spec.ee_frame, instance)
        self._links = (
            [plant.GetBodyByName(b, instance).body_frame() for b in IIWA_LINK_BODIES] if kind == "iiwa" else []
        )
        self._world = plant.world_frame()
        joints = [plant.GetJointByName(n, instance) for n in spec.joint_names]
        self.q_min = np.array([j.position_lower_limits()[0] for j in joints])
        self.q_max = np.array([j.position_upper_limits()[0] for j in joints])
        self.v_max = np.array([j.velocity_upper_limits()[0] for j in joints])
        self.n = spec.num_joints
        # The bytes of the q and v last set: a call with the same values keeps the Context's
        # cached kinematics (several callers ask about the same q in one step).
        self._q_bytes = self._v_bytes = None
        self._task_key = self._task = None  # the last task_kinematics result and its (q, v)

    @property
    def num_links(self) -> int:
        return len(self._links)

    def _set(self, q) -> None:
        q = np.asarray(q, float)
        if q.shape != (self.n,):
            raise ValueError(f"expected {self.n} joint positions, got shape {q.shape}")
        key = q.tobytes()
        if key != self._q_bytes:
            self.plant.SetPositions(self._context, q)
            self._q_bytes = key

    def _set_velocities(self, v) -> None:
        v = np.asarray(v, float)
        key = v.tobytes()
        if key != self._v_bytes:
            self.plant.SetVelocities(self._context, v)
            self._v_bytes = key

    def ee_position(self, q) -> np.ndarray:
        """ee (universal joint centre, or the planar arm's mallet centre) in R."""
        self._set(q)
        return self._ee.CalcPoseInWorld(self._context).translation().copy()

    def ee_jacobian(self, q) -> np.ndarray:
        """d(ee position)/dq, shape (3, n)."""
        self._set(q)
        return self.plant.CalcJacobianTranslationalVelocity(
            self._context, JacobianWrtVariable.kQDot, self._ee, np.zeros(3), self._world, self._world
        )

    def task_kinematics(self, q, v):
        """Positions, Jacobians and bias accelerations (J_dot v) of the ee and the watched links.

        Returns (p_ee (3,), J_ee (3, n), b_ee (3,), z_links (m,), J_links (m, n), b_links (m,)),
        where the link entries are the z components of the elbow and wrist origins.
        """
        self._set(q)
        self._set_velocities(v)
        key = (self._q_bytes, self._v_bytes)
        # A second caller at the same state (a skill, then its layer) gets copies of the last
        # result; the copies keep each array's memory order, which decides BLAS's summation order.
        if self._task_key == key:
            return tuple(a.copy(order="K") for a in self._task)
        ctx, kv, world, zero = self._context, JacobianWrtVariable.kV, self._world, np.zeros(3)
        p_ee = self._ee.CalcPoseInWorld(ctx).translation().copy()
        J_ee = self.plant.CalcJacobianTranslationalVelocity(ctx, kv, self._ee, zero, world, world)
        b_ee = self.plant.CalcBiasTranslationalAcceleration(ctx, kv, self._ee, zero, world, world)[:, 0]
        z, J, b = [], [], []
        for frame in self._links:
            z.append(frame.CalcPoseInWorld(ctx).translation()[2])
            J.append(self.plant.CalcJacobianTranslationalVelocity(ctx, kv, frame, zero, world, world)[2])
            b.append(self.plant.CalcBiasTranslationalAcceleration(ctx, kv, frame, zero, world, world)[2, 0])
        m = len(self._links)
        self._task = (p_ee, J_ee, b_ee, np.array(z), np.array(J).reshape(m, self.n), np.array(b))
        self._task_key = key
        return tuple(a.copy(order="K") for a in self._task)

    def link_heights(self, q) -> np.ndarray:
        """z of the watched link origins (iiwa: elbow, wrist) in R; empty for the planar arm."""
        self._set(q)
        return np.array([f.CalcPoseInWorld(self._context).translation()[2] for f in self._links])

    def link_height_jacobians(self, q) -> np.ndarray:
        """d(link heights)/dq, shape (num_links, n)."""
        self._set(q)
        rows = [
            self.plant.CalcJacobianTranslationalVelocity(
                self._context, JacobianWrtVariable.kQDot, f, np.zeros(3), self._world, self._world
            )[2]
            for f in self._links
        ]
        return np.array(rows).reshape(len(self._links), self.n)
