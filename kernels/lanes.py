"""Lane algebra: arithmetic on W instances at once, in float32 or float64.

A *lane* is a ``wp.types.vector(W, real)`` holding one number of W different instances;
elementwise Warp operations on it (``+``, ``-``, scalar ``*``, ``wp.cw_mul``, ``wp.cw_div``,
``wp.abs``, ``wp.min``, ``wp.max``) compile to loops of fixed length W that the CPU compiler turns
into SIMD instructions, so one Warp thread advances W instances with the same instruction
stream. Warp vectors cannot nest (there is no vec3 of lanes), so the 3-D quantities are small
matrices whose rows are lanes:

* ``lane3``  (3, W): a 3-vector per instance, row c = component c;
* ``lane33`` (9, W): a 3x3 matrix per instance, row 3 r + c = entry (r, c);
* ``lane_inertia`` (21, W): a symmetric 6x6 spatial inertia ``[[A, B], [B^T, M]]`` per instance,
  rows 0-5 the symmetric A (xx, yy, zz, xy, xz, yz), rows 6-14 B (row-major), rows 15-20 the
  symmetric M (same order as A). Storing the 21 independent entries instead of 36 saves
  memory traffic and a third of the flops of the ABA's rank-one updates.

Spatial vectors are pairs of lane3 (angular or moment part, linear or force part), as in
spatial.py. Functions that have no elementwise Warp built-in for vectors are written here:
:func:`sincos` by polynomials, :func:`sqrt` as a W-long loop, and :func:`fma` (``a b + c``
rounded once) as a small native snippet on clang's vector extension: Warp emits every
elementwise product and sum as its own statement, which the compiler does not contract into
FMA instructions, and the sums of products below (dot products, rotations, inertia products)
are most of the arithmetic (``fma`` made the humanoid step about 12 % faster,
docs/performance.md).

Everything comes from :func:`make_lanes`, called once per (width, precision). In float64
:func:`sincos` is the C library's per lane (the polynomials above are sized for float32).
"""


from types import SimpleNamespace

import warp as wp

# sin / cos (x / 2) on [-pi/2, pi/2] by Taylor polynomials to degree 11 / 12: truncation errors
# (pi/2)^13 / 13! = 6e-8 and (pi/2)^14 / 14! = 6e-9, below float32 resolution
_SIN = (1.0, -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0, -1.0 / 39916800.0)
_COS = (1.0, -1.0 / 2.0, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0, -1.0 / 3628800.0,
        1.0 / 479001600.0)
# 2 pi split in two (Cody-Waite): TWO_PI_HI has few mantissa bits, so k * TWO_PI_HI is exact
SIN0, SIN1, SIN2, SIN3, SIN4, SIN5 = _SIN  # Warp kernels read scalar constants, not tuples
COS0, COS1, COS2, COS3, COS4, COS5, COS6 = _COS
TWO_PI_HI = 6.28125
TWO_PI_LO = 0.0019353071795864769
ROUND_MAGIC = 12582912.0  # 1.5 * 2^23: (y + M) - M rounds a float32 |y| < 2^22 to an integer


REALS = {"float32": (wp.float32, "float", "fmaf"), "float64": (wp.float64, "double", "fma")}


def make_lanes(width: int, precision: str = "float32") -> SimpleNamespace:
    W = int(width)
    real, c_type, c_fma = REALS[precision]
    lane = wp.types.vector(W, real)
    ilane = wp.types.vector(W, wp.int32)
    lane3 = wp.types.matrix((3, W), real)
    lane33 = wp.types.matrix((9, W), real)
    lane_inertia = wp.types.matrix((21, W), real)
    vec3 = wp.types.vector(3, real)
    mat33 = wp.types.matrix((3, 3), real)

    @wp.func
    def mul(a: lane, b: lane):
        return wp.cw_mul(a, b)

    # CPU: the lane as a clang vector of W reals, one packed FMA instruction (vfmadd on AVX);
    # CUDA (nvcc has no clang vector extension): fmaf / fma per lane, one FFMA / DFMA each
    @wp.func_native(f"""
    wp::vec_t<{W}, wp::{precision}> out;
    #if defined(__CUDA_ARCH__)
    for (int l = 0; l < {W}; ++l) out.c[l] = {c_fma}(a.c[l], b.c[l], c.c[l]);
    #else
    typedef {c_type} packed __attribute__((ext_vector_type({W})));
    packed pa, pb, pc;
    __builtin_memcpy(&pa, a.c, sizeof(pa));
    __builtin_memcpy(&pb, b.c, sizeof(pb));
    __builtin_memcpy(&pc, c.c, sizeof(pc));
    packed r = __builtin_elementwise_fma(pa, pb, pc);
    __builtin_memcpy(out.c, &r, sizeof(r));
    #endif
    return out;
    """)
    def fma(a: lane, b: lane, c: lane) -> lane:
        """a b + c elementwise, rounded once (the compiler's FMA instruction)."""
        ...

    @wp.func
    def sqrt(x: lane):
        out = lane()
        for l in range(W):
            out[l] = wp.sqrt(x[l])
        return out

    @wp.func
    def sincos_poly(x: lane):
        """sin x, cos x: reduce x to y in [-pi, pi] (y = x - 2 pi k, k = round(x / 2 pi)), take
        h = y / 2 by polynomials, then sin y = 2 sin h cos h, cos y = (cos h - sin h)(cos h +
        sin h). Accurate to a few float32 ulps for |x| < 2^22."""
        k = (x * real(1.0 / 6.283185307179586) + lane(real(ROUND_MAGIC))) - lane(real(ROUND_MAGIC))
        h = ((x - k * real(TWO_PI_HI)) - k * real(TWO_PI_LO)) * real(0.5)
        h2 = mul(h, h)
        s = lane(real(SIN5))
        s = lane(real(SIN4)) + mul(h2, s)
        s = lane(real(SIN3)) + mul(h2, s)
        s = lane(real(SIN2)) + mul(h2, s)
        s = lane(real(SIN1)) + mul(h2, s)
        s = mul(h, lane(real(SIN0)) + mul(h2, s))
        c = lane(real(COS6))
        c = lane(real(COS5)) + mul(h2, c)
        c = lane(real(COS4)) + mul(h2, c)
        c = lane(real(COS3)) + mul(h2, c)
        c = lane(real(COS2)) + mul(h2, c)
        c = lane(real(COS1)) + mul(h2, c)
        c = lane(real(COS0)) + mul(h2, c)
        return real(2.0) * mul(s, c), mul(c - s, c + s)

    @wp.func
    def sincos_libm(x: lane):
        """sin x, cos x per lane by the C library (float64: to double precision)."""
        s = lane()
        c = lane()
        for l in range(W):
            s[l] = wp.sin(x[l])
            c[l] = wp.cos(x[l])
        return s, c

    sincos = sincos_poly if precision == "float32" else sincos_libm

    # ---- scratch storage: one lane per array element ---------------------------------------
    # Scratch arrays are [group, body, component] of lanes, so that on a GPU (one lane, group
    # axis innermost in memory, warp_ep/simd.py) neighbouring threads read neighbouring floats
    # of every component, and on the CPU (group axis outermost) a lane3 / lane33 / lane_inertia
    # sits in memory exactly as the matrix would. Written out, not looped: Warp unrolls loops
    # of at most 16 iterations, and a rolled loop would index the matrix at run time.
    Comp = wp.array3d(dtype=lane)

    @wp.func
    def load3(a: Comp, g: int, b: int):
        return wp.matrix_from_rows(a[g, b, 0], a[g, b, 1], a[g, b, 2])

    @wp.func
    def store3(a: Comp, g: int, b: int, v: lane3):
        a[g, b, 0] = v[0]
        a[g, b, 1] = v[1]
        a[g, b, 2] = v[2]

    @wp.func
    def load33(a: Comp, g: int, b: int):
        return wp.matrix_from_rows(a[g, b, 0], a[g, b, 1], a[g, b, 2], a[g, b, 3], a[g, b, 4],
                                   a[g, b, 5], a[g, b, 6], a[g, b, 7], a[g, b, 8])

    @wp.func
    def store33(a: Comp, g: int, b: int, R: lane33):
        a[g, b, 0] = R[0]
        a[g, b, 1] = R[1]
        a[g, b, 2] = R[2]
        a[g, b, 3] = R[3]
        a[g, b, 4] = R[4]
        a[g, b, 5] = R[5]
        a[g, b, 6] = R[6]
        a[g, b, 7] = R[7]
        a[g, b, 8] = R[8]

    @wp.func
    def load_inertia(a: Comp, g: int, b: int):
        return wp.matrix_from_rows(
            a[g, b, 0], a[g, b, 1], a[g, b, 2], a[g, b, 3], a[g, b, 4], a[g, b, 5], a[g, b, 6],
            a[g, b, 7], a[g, b, 8], a[g, b, 9], a[g, b, 10], a[g, b, 11], a[g, b, 12],
            a[g, b, 13], a[g, b, 14], a[g, b, 15], a[g, b, 16], a[g, b, 17], a[g, b, 18],
            a[g, b, 19], a[g, b, 20])

    @wp.func
    def store_inertia(a: Comp, g: int, b: int, I: lane_inertia):
        a[g, b, 0] = I[0]
        a[g, b, 1] = I[1]
        a[g, b, 2] = I[2]
        a[g, b, 3] = I[3]
        a[g, b, 4] = I[4]
        a[g, b, 5] = I[5]
        a[g, b, 6] = I[6]
        a[g, b, 7] = I[7]
        a[g, b, 8] = I[8]
        a[g, b, 9] = I[9]
        a[g, b, 10] = I[10]
        a[g, b, 11] = I[11]
        a[g, b, 12] = I[12]
        a[g, b, 13] = I[13]
        a[g, b, 14] = I[14]
        a[g, b, 15] = I[15]
        a[g, b, 16] = I[16]
        a[g, b, 17] = I[17]
        a[g, b, 18] = I[18]
        a[g, b, 19] = I[19]
        a[g, b, 20] = I[20]

    # ---- 3-vectors ----------------------------------------------------------------------------
    @wp.func
    def v3(x: lane, y: lane, z: lane):
        return wp.matrix_from_rows(x, y, z)

    @wp.func
    def broadcast3(v: vec3):
        """The same 3-vector in every lane."""
        return v3(lane(v[0]), lane(v[1]), lane(v[2]))

    @wp.func
    def scale3(v: lane3, s: lane):
        return v3(mul(v[0], s), mul(v[1], s), mul(v[2], s))

    @wp.func
    def dot3(a: lane3, b: lane3):
        return fma(a[2], b[2], fma(a[1], b[1], mul(a[0], b[0])))

    @wp.func
    def dot3_const(n: vec3, x: lane3):
        """n . x for a vector n shared by all lanes."""
        return x[0] * n[0] + x[1] * n[1] + x[2] * n[2]

    @wp.func
    def cross3(a: lane3, b: lane3):
        return v3(mul(a[1], b[2]) - mul(a[2], b[1]),
                  mul(a[2], b[0]) - mul(a[0], b[2]),
                  mul(a[0], b[1]) - mul(a[1], b[0]))

    # ---- 3x3 matrices (rotations) -------------------------------------------------------------
    @wp.func
    def identity33():
        R = lane33()
        R[0] = lane(real(1.0))
        R[4] = lane(real(1.0))
        R[8] = lane(real(1.0))
        return R

    @wp.func
    def broadcast33(M: mat33):
        R = lane33()
        for r in range(3):
            for c in range(3):
                R[3 * r + c] = lane(M[r, c])
        return R

    @wp.func
    def rotate(R: lane33, v: lane3):
        """R v."""
        return v3(fma(R[2], v[2], fma(R[1], v[1], mul(R[0], v[0]))),
                  fma(R[5], v[2], fma(R[4], v[1], mul(R[3], v[0]))),
                  fma(R[8], v[2], fma(R[7], v[1], mul(R[6], v[0]))))

    @wp.func
    def rotate_const(R: lane33, v: vec3):
        """R v for a vector shared by all lanes."""
        return v3(R[0] * v[0] + R[1] * v[1] + R[2] * v[2],
                  R[3] * v[0] + R[4] * v[1] + R[5] * v[2],
                  R[6] * v[0] + R[7] * v[1] + R[8] * v[2])

    @wp.func
    def rotate_t(R: lane33, v: lane3):
        """R^T v (for a rotation, the inverse rotation)."""
        return v3(fma(R[6], v[2], fma(R[3], v[1], mul(R[0], v[0]))),
                  fma(R[7], v[2], fma(R[4], v[1], mul(R[1], v[0]))),
                  fma(R[8], v[2], fma(R[5], v[1], mul(R[2], v[0]))))

    @wp.func
    def const_matmul33(A: mat33, B: lane33):
        """A B for a matrix A shared by all lanes."""
        out = lane33()
        for r in range(3):
            for c in range(3):
                out[3 * r + c] = B[c] * A[r, 0] + B[3 + c] * A[r, 1] + B[6 + c] * A[r, 2]
        return out

    @wp.func
    def matmul33(A: lane33, B: lane33):
        out = lane33()
        for r in range(3):
            for c in range(3):
                out[3 * r + c] = fma(A[3 * r + 2], B[6 + c],
                                     fma(A[3 * r + 1], B[3 + c], mul(A[3 * r], B[c])))
        return out

    @wp.func
    def matmul33_const(A: lane33, B: mat33):
        """A B for a matrix B shared by all lanes."""
        out = lane33()
        for r in range(3):
            for c in range(3):
                out[3 * r + c] = (A[3 * r] * B[0, c] + A[3 * r + 1] * B[1, c]
                                  + A[3 * r + 2] * B[2, c])
        return out

    @wp.func
    def axis_angle(k: vec3, c: lane, s: lane):
        """Rodrigues, R = I cos a + sin a [k]x + (1 - cos a) k k^T for a unit axis k shared by
        all lanes, from c = cos a and s = sin a: R_rc = k_r k_c + c (delta_rc - k_r k_c)
        + s [k]x_rc."""
        skew = mat33(real(0.0), -k[2], k[1], k[2], real(0.0), -k[0], -k[1], k[0], real(0.0))
        R = lane33()
        for r in range(3):
            for col in range(3):
                kk = k[r] * k[col]
                delta = real(0.0)
                if r == col:
                    delta = real(1.0)
                R[3 * r + col] = lane(kk) + c * (delta - kk) + s * skew[r, col]
        return R

    # ---- spatial vectors as (top, bottom) lane3 pairs ------------------------------------------
    @wp.func
    def cross_motion(w: lane3, v: lane3, xw: lane3, xv: lane3):
        """(w, v) x (xw, xv) for motion vectors: (w x xw, w x xv + v x xw)."""
        return cross3(w, xw), cross3(w, xv) + cross3(v, xw)

    @wp.func
    def cross_force(w: lane3, v: lane3, n: lane3, f: lane3):
        """(w, v) x* (n, f) for a force vector: (w x n + v x f, w x f)."""
        return cross3(w, n) + cross3(v, f), cross3(w, f)

    @wp.func
    def point_velocity(w: lane3, v: lane3, point: lane3):
        """Velocity of the body point at world position ``point``: v + w x p."""
        return v + cross3(w, point)

    # ---- symmetric spatial inertias ------------------------------------------------------------
    @wp.func
    def sym_apply(I: lane_inertia, o: int, x: lane3):
        """The symmetric 3x3 block of I at row offset o (0: A, 15: M) times x."""
        return v3(fma(I[o + 4], x[2], fma(I[o + 3], x[1], mul(I[o], x[0]))),
                  fma(I[o + 5], x[2], fma(I[o + 1], x[1], mul(I[o + 3], x[0]))),
                  fma(I[o + 2], x[2], fma(I[o + 5], x[1], mul(I[o + 4], x[0]))))

    @wp.func
    def inertia_apply(I: lane_inertia, w: lane3, v: lane3):
        """[[A, B], [B^T, M]] (w, v) = (A w + B v, B^T w + M v)."""
        Bv = v3(fma(I[8], v[2], fma(I[7], v[1], mul(I[6], v[0]))),
                fma(I[11], v[2], fma(I[10], v[1], mul(I[9], v[0]))),
                fma(I[14], v[2], fma(I[13], v[1], mul(I[12], v[0]))))
        Btw = v3(fma(I[12], w[2], fma(I[9], w[1], mul(I[6], w[0]))),
                 fma(I[13], w[2], fma(I[10], w[1], mul(I[7], w[0]))),
                 fma(I[14], w[2], fma(I[11], w[1], mul(I[8], w[0]))))
        return sym_apply(I, 0, w) + Bv, Btw + sym_apply(I, 15, v)

    @wp.func
    def sym_outer_minus(I: lane_inertia, o: int, a: lane3, ad: lane3):
        """Symmetric block at offset o minus a ad^T (a ad^T is symmetric when ad = a d)."""
        out = I
        out[o] = I[o] - mul(a[0], ad[0])
        out[o + 1] = I[o + 1] - mul(a[1], ad[1])
        out[o + 2] = I[o + 2] - mul(a[2], ad[2])
        out[o + 3] = I[o + 3] - mul(a[0], ad[1])
        out[o + 4] = I[o + 4] - mul(a[0], ad[2])
        out[o + 5] = I[o + 5] - mul(a[1], ad[2])
        return out

    @wp.func
    def inertia_minus_outer(I: lane_inertia, ut: lane3, ub: lane3, d: lane):
        """I - U U^T d for U = (ut, ub): A -= ut ut^T d, B -= ut ub^T d, M -= ub ub^T d."""
        utd = scale3(ut, d)
        out = sym_outer_minus(I, 0, ut, utd)
        out = sym_outer_minus(out, 15, ub, scale3(ub, d))
        for r in range(3):
            for c in range(3):
                out[6 + 3 * r + c] = out[6 + 3 * r + c] - mul(utd[r], ub[c])
        return out

    @wp.func
    def rigid_inertia(mass: real, com: lane3, R: lane33, inertia_local: mat33):
        """Spatial inertia at the world origin of a body with world COM ``com``, rotation R and
        body-frame inertia about its COM ``inertia_local``: Ic = R I_local R^T and
        I = [[Ic + m (|c|^2 1 - c c^T), m [c]x], [m [c]x^T, m 1]]
        (the same matrix as spatial.rigid_inertia, since [c]x [c]x^T = |c|^2 1 - c c^T)."""
        RI = matmul33_const(R, inertia_local)
        I = lane_inertia()
        cc = dot3(com, com)
        mc = com * mass
        # A: (xx, yy, zz, xy, xz, yz) of Ic + m (|c|^2 1 - c c^T)
        I[0] = (mul(RI[0], R[0]) + mul(RI[1], R[1]) + mul(RI[2], R[2]) + mass * cc
                - mul(mc[0], com[0]))
        I[1] = (mul(RI[3], R[3]) + mul(RI[4], R[4]) + mul(RI[5], R[5]) + mass * cc
                - mul(mc[1], com[1]))
        I[2] = (mul(RI[6], R[6]) + mul(RI[7], R[7]) + mul(RI[8], R[8]) + mass * cc
                - mul(mc[2], com[2]))
        I[3] = mul(RI[0], R[3]) + mul(RI[1], R[4]) + mul(RI[2], R[5]) - mul(mc[0], com[1])
        I[4] = mul(RI[0], R[6]) + mul(RI[1], R[7]) + mul(RI[2], R[8]) - mul(mc[0], com[2])
        I[5] = mul(RI[3], R[6]) + mul(RI[4], R[7]) + mul(RI[5], R[8]) - mul(mc[1], com[2])
        # B = m [c]x = [[0, -m c_z, m c_y], [m c_z, 0, -m c_x], [-m c_y, m c_x, 0]]
        I[7] = -mc[2]
        I[8] = mc[1]
        I[9] = mc[2]
        I[11] = -mc[0]
        I[12] = -mc[1]
        I[13] = mc[0]
        # M = m 1
        I[15] = lane(mass)
        I[16] = lane(mass)
        I[17] = lane(mass)
        return I

    return SimpleNamespace(
        width=W, precision=precision, real=real, lane=lane, ilane=ilane, lane3=lane3, lane33=lane33, lane_inertia=lane_inertia,
        Comp=Comp, load3=load3, store3=store3, load33=load33, store33=store33,
        load_inertia=load_inertia, store_inertia=store_inertia,
        vec3=vec3, mat33=mat33, mul=mul, fma=fma, sqrt=sqrt, sincos=sincos, v3=v3,
        broadcast3=broadcast3,
        scale3=scale3, dot3=dot3, dot3_const=dot3_const, cross3=cross3, identity33=identity33,
        broadcast33=broadcast33,
        rotate=rotate, rotate_const=rotate_const, rotate_t=rotate_t,
        const_matmul33=const_matmul33, matmul33=matmul33,
        matmul33_const=matmul33_const, axis_angle=axis_angle, cross_motion=cross_motion,
        cross_force=cross_force, point_velocity=point_velocity, sym_apply=sym_apply,
        inertia_apply=inertia_apply, inertia_minus_outer=inertia_minus_outer,
        rigid_inertia=rigid_inertia)
