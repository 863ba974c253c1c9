"""The controller's law (eqs. 6-16) as one numba kernel, same bits as numpy.

Why a kernel: the law is ~30 small numpy calls a step (``@``, cross products,
norms, clips), ~1-3 us each of call overhead, so the step cost ~150-300 us
for ~300 flops (issue 13: <= 50 us). One compiled call does the arithmetic
of :mod:`rpo.blocks.controller.sliding_mode` in a few us.

Why the fused multiply-adds: the numpy version's products go through
OpenBLAS, whose kernels sum 3-vectors with FMAs in a fixed order (measured
against an exact FMA: ``a @ b`` and a column-major ``M @ v`` row are
``fma(a2, b2, fma(a1, b1, a0 b0))``; a row-major ``M @ v`` row is
``fma(a2, b2, fma(a0, b0, a1 b1))``). Doing the same here keeps the
controller's outputs, and so the closed loop's ``results.csv``, bit for bit
what they were (``tests/blocks/controller/test_kernels.py`` checks it against
the numpy functions). Without ``fastmath`` LLVM contracts nothing else.

Why element loops instead of slice assignments and ``reshape``: numba compiles each with its
shape-mismatch error, whose message formatting (``str`` of tuples) cost about 4 of the 10 s
these kernels took to compile with an empty cache (issue 13.1, the cold start).

Loaded through :func:`rpo.blocks.jit.load_kernels` (stable path, disk cache).
"""

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

#: ``out`` layout of :func:`control_law`: the block's ``N_REAL`` real outputs in the order of
#: ``spec.outputs`` (so ``out[:N_REAL]`` is its ``FlatOutputs.flat``), then the force and
#: torque commands ``F``, ``T`` before allocation and clipping
F_C, T_C, THETA, S_P, S_A, R_E, R_REQ, V_REQ, F_THR, SYNC_FRACTION, A_SYNC = 0, 3, 6, 7, 10, 13, 16, 19, 22, 28, 29
N_REAL = 30
F, T = 30, 33
N_OUT = 36
#: ``prm`` layout of :func:`control_law`
(K_P, ALPHA_P, EPS_P, M_C, K_A1, K_A2, ALPHA_A, EPS_A, POS_LAW, LOS_RATE) = range(10)
N_PRM = 10


@intrinsic
def fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (LLVM's ``llvm.fma.f64``), three float64 scalars only."""
    if not all(x == types.float64 for x in (a, b, c)):
        return None  # a typing error, not LLVM handed an array where a double goes
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()] * 3)
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.fma.f64")
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True)
def dot3(a, b):
    """``a @ b`` of two 3-vectors as OpenBLAS's ddot sums it."""
    return fma(a[2], b[2], fma(a[1], b[1], a[0] * b[0]))


@njit(cache=True)
def mv_rows(M, v, out):
    """``M @ v`` for a row-major (C-contiguous) 3x3 ``M`` given flat (``M.ravel()``), OpenBLAS's order.

    Flat: the block keeps the inertia in its flat constants, and a ``reshape`` in the kernel
    compiles its own shape checks (about 0.3 s more with an empty cache).
    """
    for i in range(3):
        out[i] = fma(M[3 * i + 2], v[2], fma(M[3 * i], v[0], M[3 * i + 1] * v[1]))


@njit(cache=True)
def mv_t(D, v, out):
    """``D.T @ v`` (a transposed, column-major view in numpy), OpenBLAS's order."""
    for i in range(3):
        out[i] = fma(D[2, i], v[2], fma(D[1, i], v[1], D[0, i] * v[0]))


@njit(cache=True)
def cross(a, b, out):
    """``a x b`` into ``out`` (the formula of ``sliding_mode.cross``)."""
    x = a[1] * b[2] - a[2] * b[1]
    y = a[2] * b[0] - a[0] * b[2]
    z = a[0] * b[1] - a[1] * b[0]
    out[0], out[1], out[2] = x, y, z


@njit(cache=True)
def reaching(S, alpha, scale, eps, out):
    """``-alpha * scale * S / (|S| + eps)``, ``scale`` (3,) (eqs. 6, 10)."""
    den = math.sqrt(dot3(S, S)) + eps
    for i in range(3):
        out[i] = ((-alpha) * scale[i]) * S[i] / den


@njit(cache=True)
def usable(est_valid, r, v, q, w, q_unit):
    """Whether the estimate may be used; writes ``q / |q|`` (``block._usable_estimate``)."""
    if not est_valid:
        return False
    for x in (r, v, q, w):
        for k in range(x.shape[0]):
            if not math.isfinite(x[k]):
                return False
    nq = math.sqrt(fma(q[3], q[3], fma(q[2], q[2], fma(q[1], q[1], q[0] * q[0]))))
    if nq < 1e-6 or math.sqrt(dot3(r, r)) < 1e-3:
        return False
    for k in range(4):
        q_unit[k] = q[k] / nq
    return True


@njit(cache=True)
def dcm(q, D):
    """``D_AB`` of ``q_AB`` after ``canonical`` (``rotation_kernels.dcm_rows``)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[3] < 0.0:
        n = -n
    x, y, z, s = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    sx, sy, sz = s * x, s * y, s * z
    D[0, 0], D[0, 1], D[0, 2] = 1.0 - 2.0 * (yy + zz), 2.0 * (xy - sz), 2.0 * (xz + sy)
    D[1, 0], D[1, 1], D[1, 2] = 2.0 * (xy + sz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - sx)
    D[2, 0], D[2, 1], D[2, 2] = 2.0 * (xz - sy), 2.0 * (yz + sx), 1.0 - 2.0 * (xx + yy)


@njit(cache=True)
def omega_dot(w, I_T, I_T_inv, out):
    """``I^-1 (-w x I w)`` (``feasibility.omega_dot``), the inertia and its inverse flat, row-major."""
    Iw, c = np.empty(3), np.empty(3)
    mv_rows(I_T, w, Iw)
    cross(w, Iw, c)
    for i in range(3):
        c[i] = -c[i]
    mv_rows(I_T_inv, c, out)


@njit(cache=True)
def hold_acceleration(r, w, w_dot):
    """``|w_dot x r + w x (w x r)|`` (``feasibility.hold_acceleration``)."""
    a, b, c = np.empty(3), np.empty(3), np.empty(3)
    cross(w_dot, r, a)
    cross(w, r, b)
    cross(w, b, c)
    for i in range(3):
        a[i] = a[i] + c[i]
    return math.sqrt(dot3(a, a))


@njit(cache=True)
def los_error(r_aim, L, q_e):
    """LOS angle [rad] and error quaternion into ``q_e`` (``sliding_mode.los_error``)."""
    r_C, c = np.empty(3), np.empty(3)
    for i in range(3):
        r_C[i] = -r_aim[i]
    nr, nl = math.sqrt(dot3(r_C, r_C)), math.sqrt(dot3(L, L))
    cos_t = -dot3(r_C, L) / (nr * nl)
    theta = math.acos(min(1.0, max(-1.0, cos_t)))
    cross(r_C, L, c)
    for i in range(3):
        c[i] = -c[i]
    nc = math.sqrt(dot3(c, c))
    if nc > 1e-12 * nr * nl:
        for i in range(3):
            c[i] = c[i] / nc
    else:  # on or opposite the boresight: the axis most normal to it
        trial = np.zeros(3)
        trial[np.argmin(np.abs(L))] = 1.0
        cross(L, trial, c)
        n = math.sqrt(dot3(c, c))
        for i in range(3):
            c[i] = c[i] / n
    half = 0.5 * theta
    s = math.sin(half)
    for i in range(3):
        q_e[i] = c[i] * s
    q_e[3] = math.cos(half)
    return theta


@njit(cache=True)
def _position(r, v, w, w_dot, D, ref, prm, out):
    r_req, v_req, a_req = ref[0], ref[1], ref[2]
    law = int(prm[POS_LAW])
    Dr, t3, v_ref, S_p = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    mv_t(D, r_req, Dr)
    cross(w, r_req, v_ref)
    if law != 0:  # the paper's eq. 9 takes the reference as fixed in {T}
        for i in range(3):
            v_ref[i] = v_ref[i] + v_req[i]
    mv_t(D, v_ref, t3)
    for i in range(3):
        out[R_E + i] = -r[i] - Dr[i]
        S_p[i] = (v[i] - t3[i]) + prm[K_P] * out[R_E + i]
        out[S_P + i] = S_p[i]
    reaching(S_p, prm[ALPHA_P], np.full(3, prm[M_C]), prm[EPS_P], out[F:F + 3])
    if law >= 2:  # + m a_ref, the reference point's inertial acceleration (eq. 6's feed-forward)
        a_T, b, c = np.empty(3), np.empty(3), np.empty(3)
        cross(w, v_req, b)
        cross(w, r_req, t3)
        cross(w, t3, c)
        for i in range(3):
            a_T[i] = (a_req[i] + 2.0 * b[i]) + c[i]
        mv_t(D, a_T, b)
        if law == 3:  # + the Euler term of the rotating reference
            cross(w_dot, r_req, t3)
            mv_t(D, t3, c)
            for i in range(3):
                b[i] = b[i] + c[i]
        for i in range(3):
            out[F + i] = out[F + i] + prm[M_C] * b[i]


@njit(cache=True)
def _attitude(r, v, w, w_C, q, D, prm, I_C, f_T, L, out):
    r_aim, v_aim, t3, q_e, w_ref = np.empty(3), np.empty(3), np.empty(3), np.empty(4), np.empty(3)
    mv_t(D, f_T, t3)
    for i in range(3):
        r_aim[i] = r[i] + t3[i]
    cross(w, f_T, t3)
    mv_t(D, t3, w_ref)
    for i in range(3):
        v_aim[i] = v[i] - w_ref[i]
    out[THETA] = los_error(r_aim, L, q_e)
    mv_t(D, w, w_ref)  # the paper's eq. 16 reference
    if prm[LOS_RATE] != 0.0:  # across the boresight: the rate of the line of sight
        for i in range(3):
            v_aim[i] = -v_aim[i]
        cross(r_aim, v_aim, t3)
        rr = dot3(r_aim, r_aim)
        for i in range(3):
            t3[i] = t3[i] / rr - w_ref[i]
        along = dot3(t3, L)
        for i in range(3):
            w_ref[i] = (w_ref[i] + t3[i]) - along * L[i]
    k1 = prm[K_A1] * (1.0 if q_e[3] >= 0.0 else -1.0)
    k2 = prm[K_A2] * q[1] * (1.0 if q[3] >= 0.0 else -1.0)
    S_a = np.empty(3)
    for i in range(3):
        S_a[i] = (w_C[i] - w_ref[i]) + k1 * q_e[i]
    S_a[0], S_a[1], S_a[2] = S_a[0] + k2 * 0.0, S_a[1] + k2, S_a[2] + k2 * 0.0  # + k2 (...) e_y, as numpy adds it
    for i in range(3):
        out[S_A + i] = S_a[i]
    reaching(S_a, prm[ALPHA_A], I_C, prm[EPS_A], out[T:T + 3])


@njit(cache=True)
def control_law(u, ref, prm, I_C, f_T, L, w_dot, out):
    """One step of the law for a usable estimate (``ControllerBlock.control``).

    Parameters
    ----------
    u : (16,) ndarray
        ``r_CT_C, v_TC_C, omega_IT_T, omega_IC_C`` and the normalised ``q_TC``.
    ref : (3, 3) ndarray
        Rows ``r_req_T, v_req_T, a_req_T`` of the guidance.
    prm : (N_PRM,) ndarray
        Gains by the ``prm`` layout.
    I_C : (3,) ndarray
        Chaser principal inertia [kg m^2].
    f_T, L : (3,) ndarray
        LOS aim point in {T} [m] and the boresight ``R_LOS_C``.
    w_dot : (3,) ndarray
        Target angular acceleration in {T} [rad/s^2].
    out : (N_OUT,) ndarray
        Results by the ``out`` layout: ``F``, ``T``, ``S_P``, ``R_E``, ``S_A``, ``THETA`` (the
        other places are left as they were).
    """
    r, v, w, w_C, q = u[0:3], u[3:6], u[6:9], u[9:12], u[12:16]
    D = np.empty((3, 3))
    dcm(q, D)
    _position(r, v, w, w_dot, D, ref, prm, out)
    _attitude(r, v, w, w_C, q, D, prm, I_C, f_T, L, out)


#: ``cst`` layout of :func:`step_law`: parameters that do not change during a run
(C_I_C, C_F_T, C_L, C_I_T, C_I_T_INV, C_F_MAX, C_T_MAX) = 0, 3, 6, 9, 18, 27, 28
N_CST = 31
#: what :func:`step_law` did
STEP_DONE, STEP_NO_GYRO, STEP_UNUSABLE = 0, 1, 2


@njit(cache=True)
def clip(x, lo, hi):
    """``np.clip`` of one float, the same bits: ``x`` kept when equal (-0.0 stays), NaN kept."""
    m = lo if x < lo else x
    return hi if m > hi else m


@njit(cache=True)
def step_law(est_valid, r, v, q, w, w_C, tab, seg, prm, cst, last, out):
    """The block's whole step for a fixed reference and ideal thrusters, in one call.

    What ``ControllerBlock.control`` does in Python calls (the guidance's
    vectors, ``usable``, ``omega_dot``, ``hold_acceleration``,
    :func:`control_law`, the allocation without quantisation, the torque
    clip), the same operations in the same order, so the same bits. An
    unusable estimate returns early: the block's Python path then coasts
    (safe mode).

    Parameters
    ----------
    est_valid : bool
        The ``est_valid`` input.
    r, v, q, w, w_C : ndarray
        ``r_CT_C``, ``v_TC_C``, ``q_TC`` (as given), ``omega_IT_T``, ``omega_IC_C``.
    tab : (n, 6) ndarray
        The waypoint table's rows ``r_T[k], d_k`` (``WaypointTable.rows``).
    seg : tuple
        ``WaypointTable.segment(time)``: ``k, moving, s, v_scale, a_scale``.
    prm : (N_PRM,) ndarray
        Gains by the ``prm`` layout.
    cst : (N_CST,) ndarray
        Inertias, aim point, boresight, thruster and torque limits by the ``cst`` layout.
    last : (10,) ndarray
        ``theta_LOS, S_p, S_a, r_e_C`` of the last usable step; updated when used.
    out : (N_OUT,) ndarray
        Every place of the ``out`` layout, except ``SYNC_FRACTION`` and, for an
        unusable estimate, the law's and the allocation's.

    Returns
    -------
    int
        ``STEP_DONE``; ``STEP_NO_GYRO`` (a non-finite gyro: zero torque, ``S_a``
        held); ``STEP_UNUSABLE`` (nothing of the law written).
    """
    k, moving, s, v_scale, a_scale = seg
    ref = np.zeros((3, 3))  # WaypointTable.reference: r_T[k] + s d, v_scale d, a_scale d
    for i in range(3):
        if moving:
            d = tab[k, 3 + i]
            ref[0, i], ref[1, i], ref[2, i] = tab[k, i] + s * d, v_scale * d, a_scale * d
        else:
            ref[0, i] = tab[k, i]
    u = np.empty(16)
    ok = usable(est_valid, r, v, q, w, u[12:16])
    w_T = np.zeros(3)
    if ok:
        for i in range(3):
            w_T[i] = w[i]
    w_dot = np.empty(3)
    omega_dot(w_T, cst[C_I_T:C_I_T + 9], cst[C_I_T_INV:C_I_T_INV + 9], w_dot)
    out[A_SYNC] = hold_acceleration(ref[0], w_T, w_dot)
    for i in range(3):
        out[R_REQ + i], out[V_REQ + i] = ref[0, i], ref[1, i]
    if not ok:
        return STEP_UNUSABLE
    for i in range(3):
        u[i], u[3 + i], u[6 + i], u[9 + i] = r[i], v[i], w[i], w_C[i]
    control_law(u, ref, prm, cst[C_I_C:C_I_C + 3], cst[C_F_T:C_F_T + 3], cst[C_L:C_L + 3], w_dot, out)
    done = STEP_DONE
    if not (math.isfinite(w_C[0]) and math.isfinite(w_C[1]) and math.isfinite(w_C[2])):
        done = STEP_NO_GYRO
        for i in range(3):
            out[S_A + i], out[T + i] = last[S_A - THETA + i], 0.0
    for i in range(R_E + 3 - THETA):
        last[i] = out[THETA + i]
    f_max = cst[C_F_MAX]
    for i in range(3):  # ThrusterAllocator.allocate_into, ideal throttling
        out[F_THR + 2 * i] = clip(out[F + i], 0.0, f_max)
        out[F_THR + 2 * i + 1] = clip(-out[F + i], 0.0, f_max)
        out[F_C + i] = out[F_THR + 2 * i] - out[F_THR + 2 * i + 1]
        out[T_C + i] = clip(out[T + i], -cst[C_T_MAX + i], cst[C_T_MAX + i])
    return done
