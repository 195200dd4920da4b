"""Batched motor planning (paper §II-A): one thread per instance, each with its own target.

Torres-Zipser gradient (Eq. 1-2): with ``e = x_D - f(q)`` and ``r = ||e||``,
``dq = beta J^T e / r`` until ``r < tol``; the postures it passes through are recorded (Fig. 2
left). Joint limits clamp each step; ``beta`` halves whenever a step fails to reduce ``r``.

Energy minimisation under the end-point constraint (Eq. 3) by an augmented Lagrangian:
``L(q, lam) = M g h(q) + lam . (f(q) - x_D) + rho/2 ||f(q) - x_D||^2`` with ``lower <= q <= upper``.
Inner iterations take Levenberg-Marquardt-damped steps
``(rho J^T J + mu I) dq = -grad L`` (joints pressed against a limit are held), accepted only if
``L`` falls; ``mu`` shrinks on success and grows on failure. Each outer iteration updates the
multiplier ``lam += rho (f(q) - x_D)``; the posture after each is recorded (Fig. 2 right).
Only the joints with ``planned[j] = 1`` move (warp_ep.plan.planned_joints: the chain from the
base to the hand; for the humanoid, the torso and the reaching arm without its fingers); the
others keep their start angles.
"""


from types import SimpleNamespace

import warp as wp


def make_planning(T: SimpleNamespace, sp, st, kin, statics):
    scalar, vec3 = T.scalar, T.vec3
    ModelArrays, Scratch = st.ModelArrays, st.Scratch

    @wp.struct
    class PlanWork:
        q_trial: wp.array2d(dtype=scalar)
        grad: wp.array2d(dtype=scalar)
        step: wp.array2d(dtype=scalar)
        jac: wp.array3d(dtype=scalar)  # [instance, xyz, dof] end-effector Jacobian
        hess: wp.array3d(dtype=scalar)  # [instance, a, b] damped Gauss-Newton matrix of the
        #                                 active joints (its Cholesky factor after the solve)
        active: wp.array2d(dtype=wp.int32)  # [instance, a] the joints with a gradient, in order

    @wp.func
    def hand_and_jacobian(m: ModelArrays, i: int, q: wp.array2d(dtype=scalar), s: Scratch,
                          w: PlanWork):
        kin.forward_kinematics(m, i, q, s)
        x = kin.world_point(i, m.ee_body, m.ee_point, s)
        for j in range(m.n_dof):
            col = vec3()
            if kin.is_ancestor_or_self(m, j, m.ee_body):
                col = kin.point_jacobian_column(m, i, j, x, s)
            for c in range(3):
                w.jac[i, c, j] = col[c]
        return x

    @wp.func
    def potential(m: ModelArrays, i: int, s: Scratch):
        """M g h(q) = -sum_b m_b g . c_b (needs forward kinematics)."""
        pe = scalar(0.0)
        for b in range(m.n_dof):
            pe = pe - m.body_mass[b] * wp.dot(m.gravity, kin.world_com(m, i, b, s))
        return pe

    @wp.func
    def clamp_to_limits(m: ModelArrays, value: scalar, j: int):
        return wp.clamp(value, m.joint_lower[j], m.joint_upper[j])

    @T.kernel("planning")
    def torres_zipser(m: ModelArrays, target: wp.array(dtype=vec3),
                      planned: wp.array(dtype=wp.int32), beta0: scalar, tol: scalar,
                      s: Scratch, w: PlanWork, q: wp.array2d(dtype=scalar),
                      path: wp.array3d(dtype=scalar), n_iters: wp.array(dtype=wp.int32),
                      residual: wp.array(dtype=scalar)):
        """Eq. 2 from the posture already in q; path[i, k] is the posture after k steps."""
        i = wp.tid()
        max_iters = path.shape[1] - 1
        beta = beta0
        x = hand_and_jacobian(m, i, q, s, w)
        r = wp.length(target[i] - x)
        for j in range(m.n_dof):
            path[i, 0, j] = q[i, j]
        k = int(0)
        while k < max_iters and r > tol:
            e = target[i] - x
            for j in range(m.n_dof):
                jte = w.jac[i, 0, j] * e[0] + w.jac[i, 1, j] * e[1] + w.jac[i, 2, j] * e[2]
                w.q_trial[i, j] = clamp_to_limits(m, q[i, j] + beta * scalar(planned[j]) * jte / r,
                                                  j)
            x_new = hand_and_jacobian(m, i, w.q_trial, s, w)
            r_new = wp.length(target[i] - x_new)
            if r_new < r:
                for j in range(m.n_dof):
                    q[i, j] = w.q_trial[i, j]
                x = x_new
                r = r_new
            else:
                beta = beta * scalar(0.5)
                x = hand_and_jacobian(m, i, q, s, w)  # restore this posture's Jacobian
            k = k + 1
            for j in range(m.n_dof):
                path[i, k, j] = q[i, j]
        for kk in range(k + 1, max_iters + 1):
            for j in range(m.n_dof):
                path[i, kk, j] = q[i, j]
        n_iters[i] = k
        residual[i] = r

    @wp.func
    def lagrangian(m: ModelArrays, i: int, q: wp.array2d(dtype=scalar), target: vec3,
                   lam: vec3, rho: scalar, s: Scratch, w: PlanWork):
        x = hand_and_jacobian(m, i, q, s, w)
        res = x - target
        return potential(m, i, s) + wp.dot(lam, res) + scalar(0.5) * rho * wp.dot(res, res)

    @wp.func
    def solve_damped(i: int, n: int, w: PlanWork):
        """Solve hess dq = -grad over the n active joints in place by Cholesky (hess is
        symmetric positive definite); the step goes to w.step of the active joints."""
        for c in range(n):
            d = w.hess[i, c, c]
            for k in range(c):
                d = d - w.hess[i, c, k] * w.hess[i, c, k]
            d = wp.sqrt(d)
            w.hess[i, c, c] = d
            for r in range(c + 1, n):
                v = w.hess[i, r, c]
                for k in range(c):
                    v = v - w.hess[i, r, k] * w.hess[i, c, k]
                w.hess[i, r, c] = v / d
        for r in range(n):  # forward: L y = -grad (y, then dq, in w.q_trial's first n slots)
            v = -w.grad[i, w.active[i, r]]
            for k in range(r):
                v = v - w.hess[i, r, k] * w.q_trial[i, k]
            w.q_trial[i, r] = v / w.hess[i, r, r]
        for rr in range(n):  # backward: L^T dq = y
            r = n - 1 - rr
            v = w.q_trial[i, r]
            for k in range(r + 1, n):
                v = v - w.hess[i, k, r] * w.q_trial[i, k]
            w.q_trial[i, r] = v / w.hess[i, r, r]
        for a in range(n):
            w.step[i, w.active[i, a]] = w.q_trial[i, a]

    @T.kernel("planning")
    def energy_min(m: ModelArrays, target: wp.array(dtype=vec3),
                   planned: wp.array(dtype=wp.int32), rho: scalar, mu0: scalar,
                   inner_iters: int, s: Scratch, w: PlanWork, q: wp.array2d(dtype=scalar),
                   path: wp.array3d(dtype=scalar), residual: wp.array(dtype=scalar),
                   energy: wp.array(dtype=scalar)):
        """Eq. 3 from the posture already in q; path[i, k] is the posture after k outer steps."""
        i = wp.tid()
        outer_iters = path.shape[1] - 1
        n = m.n_dof
        lam = vec3()
        mu = mu0
        for j in range(n):
            q[i, j] = clamp_to_limits(m, q[i, j], j)
            path[i, 0, j] = q[i, j]
        for outer in range(outer_iters):
            value = lagrangian(m, i, q, target[i], lam, rho, s, w)
            for _inner in range(inner_iters):
                # gradient of L at q: dPE/dq = -Q_gravity, constraint part J^T (lam + rho res)
                x = hand_and_jacobian(m, i, q, s, w)
                weight = lam + rho * (x - target[i])
                for j in range(n):
                    g = scalar(0.0)
                    if planned[j] != 0:  # (the others' gradient is dropped below anyway)
                        # gravity joint by joint, summed in this order on purpose: the one-pass
                        # statics.gravity_forces rounds differently, and that was enough to
                        # send a via-point plan to another minimum (the humanoid's hand over
                        # a table, tests/test_box_contacts.py: wrist at its other limit)
                        g = -statics.gravity_force(m, i, j, s)
                    for c in range(3):
                        g = g + w.jac[i, c, j] * weight[c]
                    at_lower = q[i, j] <= m.joint_lower[j] and g > scalar(0.0)
                    at_upper = q[i, j] >= m.joint_upper[j] and g < scalar(0.0)
                    if at_lower or at_upper:
                        g = scalar(0.0)  # held at its limit: drop from this step
                    if planned[j] == 0:
                        g = scalar(0.0)  # not planned (off the hand's chain, or a finger)
                    w.grad[i, j] = g
                # Only the joints with a gradient move: the others' rows of the damped matrix
                # are mu on the diagonal and zero elsewhere, so their step is 0 and the solve
                # runs over the active joints alone (the same numbers, at most 6x6 instead of
                # 33x33 for the humanoid reaching with its right arm)
                n_active = int(0)
                for j in range(n):
                    w.step[i, j] = scalar(0.0)
                    if w.grad[i, j] != scalar(0.0):
                        w.active[i, n_active] = j
                        n_active = n_active + 1
                for a in range(n_active):
                    r = w.active[i, a]
                    for b in range(n_active):
                        c = w.active[i, b]
                        h = scalar(0.0)
                        for d in range(3):
                            h = h + w.jac[i, d, r] * w.jac[i, d, c]
                        h = rho * h
                        if a == b:
                            h = h + mu
                        w.hess[i, a, b] = h
                solve_damped(i, n_active, w)
                for j in range(n):
                    w.q_trial[i, j] = clamp_to_limits(m, q[i, j] + w.step[i, j], j)
                trial = lagrangian(m, i, w.q_trial, target[i], lam, rho, s, w)
                if trial < value:
                    for j in range(n):
                        q[i, j] = w.q_trial[i, j]
                    value = trial
                    mu = wp.max(mu * scalar(0.3), scalar(1e-6))
                else:
                    mu = wp.min(mu * scalar(4.0), scalar(1e9))
            x = hand_and_jacobian(m, i, q, s, w)
            lam = lam + rho * (x - target[i])
            for j in range(n):
                path[i, outer + 1, j] = q[i, j]
        x = hand_and_jacobian(m, i, q, s, w)
        residual[i] = wp.length(x - target[i])
        energy[i] = potential(m, i, s)

    return SimpleNamespace(PlanWork=PlanWork, torres_zipser=torres_zipser, energy_min=energy_min)
