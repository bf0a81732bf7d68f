"""MuJoCo XLA (``mujoco.mjx``, JAX on the CPU) as a peer (docs/peers.md, "mjx").

The model is MuJoCo's (``MujocoAdapter``: the same URDF preparation, joint mapping
and ``qpos``); the numbers are MJX's: ``mjx.kinematics`` (+ ``mjx.com_pos`` and
``mjx.jac`` at the body's origin for Jacobians), ``jax.vmap``-ed and ``jax.jit``-ed
over the batch.

- Precision: JAX computes in **float32** unless ``jax_enable_x64`` is set before the
  arrays are made (``put_model`` then keeps float32 numbers). The adapter sets it, so
  MJX runs in float64 here (the probe pins the float32 default).
- Quaternions ``[w x y z]`` (MuJoCo's); bodies are the URDF links with
  ``fusestatic="false"`` (otherwise fixed links are fused and their frames vanish).
- Mimic: as MuJoCo, not followed (``follows_mimic = False``). MJCF is read as MuJoCo
  reads it.
- Jacobians: ``mjx.jac`` is ``local_world_aligned`` (world axes, the body origin);
  the other references follow from it.
"""

from __future__ import annotations

import numpy as np

from .base import import_peer
from .mujoco_peer import MujocoAdapter

__all__ = ["MjxAdapter", "enable_x64"]

EXTRA = "peers"


def enable_x64():
    """Import jax with 64-bit arrays on the CPU, and ``mujoco.mjx``; returns (jax, mjx)."""
    jax = import_peer("jax", EXTRA)
    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_platforms", "cpu")
    return jax, import_peer("mujoco.mjx", EXTRA)


class MjxAdapter(MujocoAdapter):
    name = "mjx"
    tolerance_class = "float64"
    extra = EXTRA

    def __init__(self, path, *, mimic: bool, joint_names=None):
        self.jax, self.mjx = jax, mjx = enable_x64()
        super().__init__(path, mimic=mimic, joint_names=joint_names)
        self.mx = mjx.put_model(self.model)
        self.dx = mjx.make_data(self.mx)
        mx, dx, jnp = self.mx, self.dx, jax.numpy

        def kin(qpos):
            d = mjx.kinematics(mx, dx.replace(qpos=qpos))
            return d.xpos, d.xmat

        def kin_jac(qpos, body):
            d = mjx.com_pos(mx, mjx.kinematics(mx, dx.replace(qpos=qpos)))
            jacp, jacr = mjx.jac(mx, d, d.xpos[body], body)
            return d.xpos[body], d.xmat[body], jnp.concatenate([jacp.T, jacr.T])

        def kin_jac_all(qpos):  # every body's Jacobian at once: the harness asks for each frame
            d = mjx.com_pos(mx, mjx.kinematics(mx, dx.replace(qpos=qpos)))

            def one(body):
                jacp, jacr = mjx.jac(mx, d, d.xpos[body], body)
                return jnp.concatenate([jacp.T, jacr.T])
            return d.xpos, d.xmat, jax.vmap(one)(jnp.arange(mx.nbody))

        self._kin = jax.jit(jax.vmap(kin))
        self._kin_jac = jax.jit(jax.vmap(kin_jac, in_axes=(0, None)))
        self._kin_jac_all = jax.jit(jax.vmap(kin_jac_all))
        self._all_key, self._all = None, None

    #: Batches are padded to a multiple of this many rows (the harness's chunk): a jitted
    #: function compiles once per shape, tens of seconds each.
    PAD = 256

    def qpos(self, Q) -> np.ndarray:
        """Canonical ``Q`` -> MuJoCo ``qpos`` rows ``(N', nq_mujoco)``, ``N'`` the next
        multiple of :attr:`PAD` (rows past ``N`` repeat the first; callers slice)."""
        Q = self._check_Q(Q)
        rows = [self.mj_q(q) for q in Q] or [self.model.qpos0.copy()]
        pad = -len(rows) % self.PAD
        return np.stack(rows + [rows[0]] * pad)

    def fk(self, Q, frames):
        Q = self._check_Q(Q)
        self._check_frames(frames)
        bodies = [self.body_id(f) for f in frames]
        xpos, xmat = (np.asarray(a)[:Q.shape[0]] for a in self._kin(self.jax.numpy.asarray(self.qpos(Q))))
        out = np.tile(np.eye(4), (Q.shape[0], len(bodies), 1, 1))
        out[:, :, :3, :3] = xmat[:, bodies].reshape(Q.shape[0], len(bodies), 3, 3)
        out[:, :, :3, 3] = xpos[:, bodies]
        return out

    def _jacobian_lwa(self, Q, frame):
        b = self.body_id(frame)
        N = Q.shape[0]
        out, poses = np.zeros((N, 6, self.nv)), np.tile(np.eye(4), (N, 1, 1))
        qpos = self.qpos(Q)
        if self.model.nv == 0 or b == 0:
            poses[:] = self.fk(Q, [frame])[:, 0]
            return out, poses
        key = (Q.shape, Q.tobytes())
        if key != self._all_key:  # one call per batch for every body (kin_jac_all)
            self._all = [np.asarray(a)[:N] for a in self._kin_jac_all(self.jax.numpy.asarray(qpos))]
            self._all_key = key
        xpos, xmat, J_all = self._all
        p, R, J = xpos[:, b], xmat[:, b], J_all[:, b]
        poses[:, :3, :3], poses[:, :3, 3] = R.reshape(N, 3, 3), p
        cols, free, planar = self._columns()
        J = J[:, :, cols]
        m = self.model
        for c, i in free:  # as MujocoAdapter: free linear velocity in the body's axes
            R_body = np.asarray(self._kin(self.jax.numpy.asarray(qpos))[1])[:N, m.jnt_bodyid[i]].reshape(N, 3, 3)
            J[:, :, c:c + 3] = J[:, :, c:c + 3] @ R_body
        for c, k in planar:
            ct, st = np.cos(Q[:, k]), np.sin(Q[:, k])
            rot = np.stack([np.stack([ct, -st], -1), np.stack([st, ct], -1)], -2)
            J[:, :, c:c + 2] = J[:, :, c:c + 2] @ rot
        out[:] = J
        return out, poses

    def native_loops(self, frames, end_effector) -> dict:
        """MJX's own batch: the jitted, vmapped ``kinematics`` (and ``com_pos`` + ``jac``),
        results blocked on."""
        jnp, b = self.jax.numpy, self.body_id(end_effector)

        def prepare(Q):  # unpadded: the batch as given
            return jnp.asarray(np.stack([self.mj_q(q) for q in self._check_Q(Q)]))

        def fk(P):
            self.jax.block_until_ready(self._kin(P))

        def jac(P):
            self.jax.block_until_ready(self._kin_jac(P, b))

        out = {("mjx (jit(vmap(kinematics)))", "fk"): (prepare, fk)}
        if b > 0 and self.model.nv:
            out["mjx (jit(vmap(kinematics + com_pos + jac)))", "jacobian"] = (prepare, jac)
        return out
