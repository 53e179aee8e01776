"""The controller's kinematics of a serial arm, compiled: the tip's pose, its Jacobian,
the bias acceleration J' v and the gravity torque in one call.

Drake computes all four (and the tests compare against it), but through five Python
calls a step that cost ~50 us of a ~400 us step on a 2-core AMD EPYC, more than the
arithmetic itself (docs/DESIGN.md, "The controller"). The chain is read once from the
control plant: its revolute joints in order, the constant transforms between them
(everything else in the plant is welded: `drake_systems.arm` holds every other joint),
and the mass and centre of mass of the rigid segment after each joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, RevoluteJoint


@dataclass(frozen=True)
class SerialChain:
    """A control plant's arm as a chain of revolute joints, for `chain_kinematics`.

    Each transform is a 3 x 4 array [R | p]. Joint i turns its child frame M_i about
    `axes[i]` (in M_i, equal to its parent frame F_i at q_i = 0) by q_i; `links[i]` is
    X_{M_{i-1} F_i} (`links[0]` is X_{W F_0}), `tip` is X_{M_{n-1} Tip}. `masses[i]` and
    `coms[i]` (in M_i) are those of everything rigidly attached after joint i.
    `velocity_index[i]` is joint i's index in the plant's q and v.
    """

    links: np.ndarray  # (n, 3, 4)
    axes: np.ndarray  # (n, 3)
    tip: np.ndarray  # (3, 4)
    masses: np.ndarray  # (n,)
    coms: np.ndarray  # (n, 3)
    gravity: np.ndarray  # (3,) the plant's gravity field [m/s^2]
    velocity_index: np.ndarray  # (n,) int

    @staticmethod
    def of(plant: MultibodyPlant, tip_frame: Frame) -> SerialChain:
        """The chain of a finalized `plant` from the world to `tip_frame`.

        Raises:
            ValueError: a joint on the way is neither revolute nor welded, a movable
                joint is off the chain, or a position is not a velocity.
        """
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, np.zeros(plant.num_positions()))
        world = plant.world_frame()
        world_body = world.body().index()
        # a tree: each body but the world is the child of one joint
        inboard = {}
        for j in plant.GetJointIndices():
            joint = plant.get_joint(j)
            inboard[joint.child_body().index()] = joint
        # the joints from the tip's body back to the world
        chain = []
        body = tip_frame.body()
        while body.index() != world_body:
            joint = inboard[body.index()]
            if joint.num_velocities() > 0:
                if not isinstance(joint, RevoluteJoint):
                    raise ValueError(f"joint {joint.name()} is a {joint.type_name()}, not revolute")
                chain.append(joint)
            body = joint.parent_body()
        chain.reverse()
        if sum(j.num_velocities() for j in chain) != plant.num_velocities():
            raise ValueError("the plant has movable joints off the arm's chain")
        if plant.num_positions() != plant.num_velocities():
            raise ValueError("every position must be a velocity")

        def X(frame_a, frame_b) -> np.ndarray:
            return plant.CalcRelativeTransform(context, frame_a, frame_b).GetAsMatrix34()

        links = [X(world, chain[0].frame_on_parent())]
        for previous, joint in zip(chain, chain[1:], strict=False):
            links.append(X(previous.frame_on_child(), joint.frame_on_parent()))
        tip = X(chain[-1].frame_on_child(), tip_frame)
        axes = [j.revolute_axis() for j in chain]
        # each segment's mass and centre of mass: the bodies welded to the joint's child
        # (Drake's composite inertia of that set, about M_i)
        masses, coms = np.zeros(len(chain)), np.zeros((len(chain), 3))
        for i, joint in enumerate(chain):
            bodies = [b.index() for b in plant.GetBodiesWeldedTo(joint.child_body())]
            M = plant.CalcSpatialInertia(context, joint.frame_on_child(), bodies)
            masses[i] = M.get_mass()
            if masses[i] > 0:
                coms[i] = M.get_com()
        return SerialChain(
            links=np.ascontiguousarray(links),
            axes=np.ascontiguousarray(axes, dtype=float),
            tip=np.ascontiguousarray(tip),
            masses=masses,
            coms=coms,
            gravity=np.asarray(plant.gravity_field().gravity_vector(), dtype=float),
            velocity_index=np.array([j.velocity_start() for j in chain], dtype=np.int64),
        )

    @property
    def arrays(self) -> tuple:
        """The arrays `chain_kinematics` takes after q and v, in its order."""
        return (
            self.links,
            self.axes,
            self.tip,
            self.masses,
            self.coms,
            self.gravity,
            self.velocity_index,
        )

    def tip_kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """X_WT (K, 3, 4) and the tip's spatial Jacobian J (K, 6, n) at each row of the
        joint positions q (K, n): a logged run's kinematics in one compiled call, where
        the plant's own calls cost ~30 us a sample."""
        q = np.ascontiguousarray(np.atleast_2d(q), dtype=float)
        return _tip_kinematics(q, *self.arrays)


# 3-vector and 3 x 3 helpers, written out: numba's `@` and np.cross on such small
# arrays go through BLAS calls and temporaries that cost more than the arithmetic.
# Arrays are filled element by element, not by slice assignment (`A[:, :3] = B`): numba
# compiles a shape check with a formatted error message for each such assignment, which
# took most of a cold compile of `chain_kinematics`, and slowed each call.


@numba.njit(cache=True, inline="always")
def _mm(A, B):
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


@numba.njit(cache=True, inline="always")
def _mv(A, x):
    return np.array(
        [
            A[0, 0] * x[0] + A[0, 1] * x[1] + A[0, 2] * x[2],
            A[1, 0] * x[0] + A[1, 1] * x[1] + A[1, 2] * x[2],
            A[2, 0] * x[0] + A[2, 1] * x[1] + A[2, 2] * x[2],
        ]
    )


@numba.njit(cache=True, inline="always")
def _cross(a, b):
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


@numba.njit(cache=True)
def chain_kinematics(q, v, links, axes, tip, masses, coms, gravity, index):
    """At joint positions q and velocities v (the plant's order): X_WT (3 x 4), the tip's
    spatial Jacobian J (6 x n, rows [w; v], at the tip's origin, in the world), the bias
    acceleration J' v (6) and the generalized force of gravity (n), as Drake's
    CalcRelativeTransform, CalcJacobianSpatialVelocity, CalcBiasSpatialAcceleration and
    CalcGravityGeneralizedForces give them."""
    n = axes.shape[0]
    R = np.eye(3)
    p = np.zeros(3)
    z = np.empty((n, 3))  # joint axes in the world
    o = np.empty((n, 3))  # points on them (the joint frames' origins)
    R_M = np.empty((n, 3, 3))  # the joints' child frames in the world
    for i in range(n):
        # X_W F_i = X_W M_{i-1} X_{M_{i-1} F_i}
        L = links[i]
        p = p + _mv(R, L[:, 3])
        R = _mm(R, L[:, :3])
        # X_F M(q): the rotation by q about the axis (Rodrigues)
        a = axes[i]
        qi = q[index[i]]
        c, s = np.cos(qi), np.sin(qi)
        rot = np.empty((3, 3))
        for r in range(3):
            for m in range(3):
                rot[r, m] = (1.0 - c) * a[r] * a[m]
            rot[r, r] += c
        rot[0, 1] -= s * a[2]
        rot[0, 2] += s * a[1]
        rot[1, 0] += s * a[2]
        rot[1, 2] -= s * a[0]
        rot[2, 0] -= s * a[1]
        rot[2, 1] += s * a[0]
        R = _mm(R, rot)
        z_i = _mv(R, a)
        for r in range(3):
            for m in range(3):
                R_M[i, r, m] = R[r, m]
            o[i, r] = p[r]
            z[i, r] = z_i[r]
    p_tip = p + _mv(R, tip[:, 3])
    X_WT = np.empty((3, 4))
    R_WT = _mm(R, tip[:, :3])
    for r in range(3):
        for m in range(3):
            X_WT[r, m] = R_WT[r, m]
        X_WT[r, 3] = p_tip[r]
    qd = np.empty(n)
    for i in range(n):
        qd[i] = v[index[i]]
    # J: [z_i; z_i x (p_tip - o_i)]
    J = np.zeros((6, n))
    v_tip = np.zeros(3)
    for i in range(n):
        col = _cross(z[i], p_tip - o[i])
        for r in range(3):
            J[r, index[i]] = z[i, r]
            J[3 + r, index[i]] = col[r]
        v_tip += col * qd[i]
    # J' v: z_i turns with the body before it (z_i' = w_{i-1} x z_i), o_i moves with it
    # (v_o: its velocity, the joints before it turning); scalars, no temporaries
    bias = np.zeros(6)
    w0 = w1 = w2 = 0.0  # w_{i-1}
    for i in range(n):
        v0 = v1 = v2 = 0.0
        for j in range(i):
            d0, d1, d2 = o[i, 0] - o[j, 0], o[i, 1] - o[j, 1], o[i, 2] - o[j, 2]
            v0 += (z[j, 1] * d2 - z[j, 2] * d1) * qd[j]
            v1 += (z[j, 2] * d0 - z[j, 0] * d2) * qd[j]
            v2 += (z[j, 0] * d1 - z[j, 1] * d0) * qd[j]
        zd0 = w1 * z[i, 2] - w2 * z[i, 1]
        zd1 = w2 * z[i, 0] - w0 * z[i, 2]
        zd2 = w0 * z[i, 1] - w1 * z[i, 0]
        r0, r1, r2 = p_tip[0] - o[i, 0], p_tip[1] - o[i, 1], p_tip[2] - o[i, 2]
        e0, e1, e2 = v_tip[0] - v0, v_tip[1] - v1, v_tip[2] - v2
        bias[0] += zd0 * qd[i]
        bias[1] += zd1 * qd[i]
        bias[2] += zd2 * qd[i]
        bias[3] += (zd1 * r2 - zd2 * r1 + z[i, 1] * e2 - z[i, 2] * e1) * qd[i]
        bias[4] += (zd2 * r0 - zd0 * r2 + z[i, 2] * e0 - z[i, 0] * e2) * qd[i]
        bias[5] += (zd0 * r1 - zd1 * r0 + z[i, 0] * e1 - z[i, 1] * e0) * qd[i]
        w0 += z[i, 0] * qd[i]
        w1 += z[i, 1] * qd[i]
        w2 += z[i, 2] * qd[i]
    # gravity: tau_j = sum over the segments i >= j of (z_j x (c_i - o_j)) . m_i g
    tau_g = np.zeros(n)
    g0, g1, g2 = gravity[0], gravity[1], gravity[2]
    for i in range(n):
        if masses[i] == 0.0:
            continue
        c_i = _mv(R_M[i], coms[i]) + o[i]
        f0, f1, f2 = masses[i] * g0, masses[i] * g1, masses[i] * g2
        for j in range(i + 1):
            d0, d1, d2 = c_i[0] - o[j, 0], c_i[1] - o[j, 1], c_i[2] - o[j, 2]
            tau_g[index[j]] += (
                (z[j, 1] * d2 - z[j, 2] * d1) * f0
                + (z[j, 2] * d0 - z[j, 0] * d2) * f1
                + (z[j, 0] * d1 - z[j, 1] * d0) * f2
            )
    return X_WT, J, bias, tau_g


@numba.njit(cache=True)
def _tip_kinematics(qs, links, axes, tip, masses, coms, gravity, index):
    """`chain_kinematics`' X_WT and J at each row of qs, at rest."""
    K, n = qs.shape[0], axes.shape[0]
    X = np.empty((K, 3, 4))
    J = np.empty((K, 6, n))
    v = np.zeros(qs.shape[1])
    for k in range(K):
        X_WT, J_k, _, _ = chain_kinematics(qs[k], v, links, axes, tip, masses, coms, gravity, index)
        for r in range(3):
            for m in range(4):
                X[k, r, m] = X_WT[r, m]
        for r in range(6):
            for m in range(n):
                J[k, r, m] = J_k[r, m]
    return X, J
