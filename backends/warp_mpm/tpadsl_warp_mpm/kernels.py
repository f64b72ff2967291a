"""Warp kernels of the explicit MLS-MPM solver (quadratic B-splines, APIC transfer).

Importing this module imports warp; the solver imports it lazily. Every kernel runs on
``cpu`` and ``cuda:N`` unchanged; the caller picks the device with ``wp.launch(device=...)``.
Units: positions [m], velocities [m/s], masses [kg], volumes [m^3], stresses [Pa], time [s].
The grid is one node-centred ``array3d`` of ``vec4``, node (i, j, k) at
``origin + (i, j, k) * dx``: P2G accumulates momentum in xyz and mass in w, the grid update
turns xyz into velocity in place (w keeps the mass).
"""

from __future__ import annotations

import os
from typing import Any

import warp as wp

# forward-only kernels (no adjoints: half the compile time); -O3 on CPU too (CUDA's default)
wp.set_module_options({"enable_backward": False, "optimization_level": 3})

# material kinds, mirrored from materials.MaterialKind
M_FLUID = wp.constant(0)
M_ELASTIC = wp.constant(1)
M_RIGID = wp.constant(2)
M_SNOW = wp.constant(3)
M_SAND = wp.constant(4)
M_MUD = wp.constant(5)
M_FRACTURE = wp.constant(6)

# boundary conditions
BC_STICKY = wp.constant(0)
BC_SLIP = wp.constant(1)
BC_SEPARATE = wp.constant(2)

# analytic collider / shape SDF kinds
SDF_BOX = wp.constant(0)
SDF_ELLIPSOID = wp.constant(1)
SDF_CYLINDER = wp.constant(2)
SDF_CAPSULE = wp.constant(3)
SDF_CONE = wp.constant(4)
SDF_TORUS = wp.constant(5)
SDF_GRID = wp.constant(6)       # sampled signed distance grid (meshes, from tpadsl.assets)


@wp.struct
class MaterialParams:
    """One material: kind, Lame mu/lam [Pa], bulk K [Pa], viscosity [Pa s], yield [Pa],
    Drucker-Prager alpha, snow theta_c/theta_s/hardening, crack strain, Tait gamma."""

    kind: int
    mu: float
    lam: float
    bulk: float
    visc: float
    yield_stress: float
    alpha: float
    theta_c: float
    theta_s: float
    hardening: float
    crack: float
    gamma: float


# ---- helpers -----------------------------------------------------------------------------

# One vector reduction per grid node instead of four scalar atomics: `red.global.add.v4.f32`
# exists from sm_90 (H100) on. Older GPUs and the CPU (single-threaded: a plain add) use
# Warp's component-wise atomic_add. TPADSL_MPM_VECTOR_RED=0 turns the vector form off.
_VECTOR_RED = os.environ.get("TPADSL_MPM_VECTOR_RED", "1") != "0"
_GRID_ADD_SNIPPET = ("""
#if defined(__CUDA_ARCH__) && (__CUDA_ARCH__ >= 900) && TPADSL_VECTOR_RED
    size_t g = __cvta_generic_to_global(wp::address(grid, i, j, k));
    asm volatile("red.global.add.v4.f32 [%0], {%1, %2, %3, %4};"
                 :: "l"(g), "f"(value[0]), "f"(value[1]), "f"(value[2]), "f"(value[3])
                 : "memory");
#else
    wp::atomic_add(wp::address(grid, i, j, k), value);
#endif
""").replace("TPADSL_VECTOR_RED", "1" if _VECTOR_RED else "0")


@wp.func_native(_GRID_ADD_SNIPPET)
def mpm_grid_add(grid: wp.array3d(dtype=wp.vec4), i: int, j: int, k: int, value: wp.vec4):
    """grid[i, j, k] += value, atomically (no return value: a reduction)."""
    ...



@wp.func
def mpm_stencil_base(xg: wp.vec3):
    """First node of the 3x3x3 quadratic B-spline stencil of a point at grid coordinates xg."""
    return wp.vec3i(int(wp.floor(xg[0] - 0.5)), int(wp.floor(xg[1] - 0.5)),
                    int(wp.floor(xg[2] - 0.5)))


@wp.func
def mpm_weights(fx: wp.vec3):
    """Quadratic B-spline weights, rows = node offsets 0, 1, 2; columns = axes."""
    w0 = wp.vec3(0.5 * (1.5 - fx[0]) * (1.5 - fx[0]), 0.5 * (1.5 - fx[1]) * (1.5 - fx[1]),
                 0.5 * (1.5 - fx[2]) * (1.5 - fx[2]))
    w1 = wp.vec3(0.75 - (fx[0] - 1.0) * (fx[0] - 1.0), 0.75 - (fx[1] - 1.0) * (fx[1] - 1.0),
                 0.75 - (fx[2] - 1.0) * (fx[2] - 1.0))
    w2 = wp.vec3(0.5 * (fx[0] - 0.5) * (fx[0] - 0.5), 0.5 * (fx[1] - 0.5) * (fx[1] - 0.5),
                 0.5 * (fx[2] - 0.5) * (fx[2] - 0.5))
    return wp.matrix_from_rows(w0, w1, w2)


@wp.func
def mpm_log_sigma(s: wp.vec3):
    return wp.vec3(wp.log(wp.max(s[0], 1.0e-4)), wp.log(wp.max(s[1], 1.0e-4)),
                   wp.log(wp.max(s[2], 1.0e-4)))


@wp.func
def mpm_exp_vec(e: wp.vec3):
    return wp.vec3(wp.exp(e[0]), wp.exp(e[1]), wp.exp(e[2]))


@wp.func
def mpm_corotated_tau(F: wp.mat33, mu: float, lam: float, intact: float):
    """Kirchhoff stress tau = P F^T of fixed-corotated elasticity [Pa]; ``intact`` in [0, 1]
    (1 - damage) scales the deviatoric stress and the volumetric tension (1: undamaged)."""
    U = wp.mat33()
    s = wp.vec3()
    V = wp.mat33()
    wp.svd3(F, U, s, V)
    R = U * wp.transpose(V)
    J = s[0] * s[1] * s[2]
    vol = lam * J * (J - 1.0)
    if J > 1.0:
        vol = vol * intact
    return (intact * 2.0 * mu) * (F - R) * wp.transpose(F) + wp.identity(n=3, dtype=float) * vol


@wp.func
def mpm_hencky_tau(F: wp.mat33, mu: float, lam: float):
    """Kirchhoff stress of St.Venant-Kirchhoff on Hencky strain: U (2 mu eps + lam tr eps) U^T."""
    U = wp.mat33()
    s = wp.vec3()
    V = wp.mat33()
    wp.svd3(F, U, s, V)
    e = mpm_log_sigma(s)
    tr = e[0] + e[1] + e[2]
    t = 2.0 * mu * e + wp.vec3(lam * tr)
    return U * wp.diag(t) * wp.transpose(U)


@wp.func
def mpm_kirchhoff(F: wp.mat33, Jp: float, C: wp.mat33, m: MaterialParams):
    """Kirchhoff stress tau [Pa] of a particle (J sigma)."""
    I = wp.identity(n=3, dtype=float)
    tau = wp.mat33()
    if m.kind == M_FLUID:
        J = Jp
        p = m.bulk / m.gamma * (wp.pow(J, -m.gamma) - 1.0)
        tau = J * (-p * I + m.visc * (C + wp.transpose(C)))
    elif m.kind == M_ELASTIC or m.kind == M_RIGID:
        tau = mpm_corotated_tau(F, m.mu, m.lam, 1.0)
    elif m.kind == M_SNOW:
        h = wp.exp(m.hardening * (1.0 - Jp))
        tau = mpm_corotated_tau(F, m.mu * h, m.lam * h, 1.0)
    elif m.kind == M_SAND or m.kind == M_MUD:
        tau = mpm_hencky_tau(F, m.mu, m.lam)
    elif m.kind == M_FRACTURE:
        tau = mpm_corotated_tau(F, m.mu, m.lam, 1.0 - Jp)     # Jp holds the damage
    return tau


# ---- grid --------------------------------------------------------------------------------


@wp.kernel
def mpm_grid_zero(grid: wp.array3d(dtype=wp.vec4), lo: wp.vec3i):
    i, j, k = wp.tid()
    grid[lo[0] + i, lo[1] + j, lo[2] + k] = wp.vec4(0.0)


@wp.kernel
def mpm_p2g(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3),
            C: wp.array(dtype=wp.mat33), F: wp.array(dtype=wp.mat33),
            Jp: wp.array(dtype=float), mat: wp.array(dtype=int),
            mass: wp.array(dtype=float), vol: wp.array(dtype=float),
            materials: wp.array(dtype=MaterialParams),
            origin: wp.vec3, dx: float, dt: float, grid: wp.array3d(dtype=wp.vec4)):
    """Particle to grid: APIC momentum plus MLS stress impulse (Hu et al. 2018); mass in w."""
    p = wp.tid()
    inv_dx = 1.0 / dx
    xg = (x[p] - origin) * inv_dx
    base = mpm_stencil_base(xg)
    fx = xg - wp.vec3(float(base[0]), float(base[1]), float(base[2]))
    w = mpm_weights(fx)
    mp = mass[p]
    m = materials[mat[p]]
    Cp = C[p]
    tau = wp.mat33()
    if m.kind == M_FLUID:        # no F (nor SVD) for fluids: fewer bytes per particle
        J = Jp[p]
        pr = m.bulk / m.gamma * (wp.pow(J, -m.gamma) - 1.0)
        tau = J * (-pr * wp.identity(n=3, dtype=float) + m.visc * (Cp + wp.transpose(Cp)))
    else:
        tau = mpm_kirchhoff(F[p], Jp[p], Cp, m)
    affine = (-dt * vol[p] * 4.0 * inv_dx * inv_dx) * tau + mp * Cp
    # node momentum m v + A (x_i - x_p) with x_i - x_p = ((i, j, k) - fx) dx, built up by
    # adding A's columns times dx along each axis (3 adds per node instead of a mat-vec)
    qi = mp * v[p] - affine * (fx * dx)
    ax = wp.vec3(affine[0, 0], affine[1, 0], affine[2, 0]) * dx
    ay = wp.vec3(affine[0, 1], affine[1, 1], affine[2, 1]) * dx
    az = wp.vec3(affine[0, 2], affine[1, 2], affine[2, 2]) * dx
    for i in range(3):
        qj = qi
        for j in range(3):
            wij = w[i, 0] * w[j, 1]
            qk = qj
            for k in range(3):
                weight = wij * w[k, 2]
                mom = weight * qk
                mpm_grid_add(grid, base[0] + i, base[1] + j, base[2] + k,
                             wp.vec4(mom[0], mom[1], mom[2], weight * mp))
                qk = qk + az
            qj = qj + ay
        qi = qi + ax


@wp.func
def mpm_sdf(kind: int, q: wp.vec3, half: wp.vec3):
    """Signed distance [m] of point q (in the shape's frame) to an analytic shape with half
    extents ``half``; y is the axis of cylinders, capsules, cones and the torus's normal."""
    d = float(0.0)
    if kind == SDF_BOX:
        a = wp.vec3(wp.abs(q[0]), wp.abs(q[1]), wp.abs(q[2])) - half
        outside = wp.length(wp.vec3(wp.max(a[0], 0.0), wp.max(a[1], 0.0), wp.max(a[2], 0.0)))
        d = outside + wp.min(wp.max(a[0], wp.max(a[1], a[2])), 0.0)
    elif kind == SDF_ELLIPSOID:
        r = wp.min(half[0], wp.min(half[1], half[2]))
        s = wp.vec3(q[0] / half[0], q[1] / half[1], q[2] / half[2])
        d = (wp.length(s) - 1.0) * r
    elif kind == SDF_CYLINDER:
        r = wp.min(half[0], half[2])
        radial = wp.sqrt((q[0] / half[0]) * (q[0] / half[0]) + (q[2] / half[2]) * (q[2] / half[2])) * r - r
        axial = wp.abs(q[1]) - half[1]
        d = wp.length(wp.vec2(wp.max(radial, 0.0), wp.max(axial, 0.0))) + wp.min(wp.max(radial, axial), 0.0)
    elif kind == SDF_CAPSULE:
        r = wp.min(half[0], half[2])
        h = wp.max(half[1] - r, 0.0)
        y = wp.clamp(q[1], -h, h)
        d = wp.length(q - wp.vec3(0.0, y, 0.0)) - r
    elif kind == SDF_CONE:
        # apex up at +half.y, base disc of radius r at -half.y
        r = wp.min(half[0], half[2])
        hh = 2.0 * half[1]
        rad = wp.sqrt(q[0] * q[0] + q[2] * q[2])
        t = wp.clamp((half[1] - q[1]) / hh, 0.0, 1.0)
        slant = (rad - r * t) * hh / wp.sqrt(hh * hh + r * r)
        d = wp.max(slant, wp.abs(q[1]) - half[1])
    elif kind == SDF_TORUS:
        # ring in the xz plane: tube radius from the height, ring radius fills the extents
        tube = wp.min(half[1], 0.5 * wp.min(half[0], half[2]))
        ring = wp.min(half[0], half[2]) - tube
        rad = wp.sqrt(q[0] * q[0] + q[2] * q[2])
        d = wp.length(wp.vec2(rad - ring, q[1])) - tube
    return d


@wp.func
def mpm_grid_sdf(q: wp.vec3, h: float, dims: wp.vec3i, off: int, values: wp.array(dtype=float)):
    """Trilinear signed distance [m] from a node grid of spacing ``h`` stored flat from
    ``values[off]`` (x slowest); q is relative to the grid's first node. Outside the grid
    the distance to its box is added (positive, conservative)."""
    g = q / h
    gc = wp.vec3(wp.clamp(g[0], 0.0, float(dims[0] - 1)), wp.clamp(g[1], 0.0, float(dims[1] - 1)),
                 wp.clamp(g[2], 0.0, float(dims[2] - 1)))
    i0 = wp.min(int(wp.floor(gc[0])), dims[0] - 2)
    j0 = wp.min(int(wp.floor(gc[1])), dims[1] - 2)
    k0 = wp.min(int(wp.floor(gc[2])), dims[2] - 2)
    t = gc - wp.vec3(float(i0), float(j0), float(k0))
    d = float(0.0)
    for a in range(2):
        wa = wp.where(a == 0, 1.0 - t[0], t[0])
        for b in range(2):
            wb = wa * wp.where(b == 0, 1.0 - t[1], t[1])
            row = off + ((i0 + a) * dims[1] + (j0 + b)) * dims[2] + k0
            d += wb * ((1.0 - t[2]) * values[row] + t[2] * values[row + 1])
    return d + wp.length((g - gc) * h)


@wp.func
def mpm_collider_sdf(kind: int, q: wp.vec3, half: wp.vec3, h: float, dims: wp.vec3i, off: int,
                     values: wp.array(dtype=float)):
    """Signed distance of a collider: analytic (q in its frame) or sampled (q from its grid's
    first node)."""
    d = float(0.0)
    if kind == SDF_GRID:
        d = mpm_grid_sdf(q, h, dims, off, values)
    else:
        d = mpm_sdf(kind, q, half)
    return d


@wp.func
def mpm_apply_bc(v: wp.vec3, n: wp.vec3, bc: int, mu: float):
    """Boundary condition at a wall of outward-into-domain normal n: sticky (v = 0), slip
    (no normal velocity) or separate (no velocity into the wall), Coulomb friction mu."""
    vn = wp.dot(v, n)
    out = v
    if bc == BC_STICKY:
        out = wp.vec3(0.0)
    elif bc == BC_SLIP or vn < 0.0:
        vt = v - vn * n
        lt = wp.length(vt)
        if lt > 1.0e-12 and vn < 0.0:
            out = vt * wp.max(0.0, 1.0 - mu * (-vn) / lt)
        else:
            out = vt
    return out


@wp.func
def mpm_collider_normal(kind: int, q: wp.vec3, hf: wp.vec3, gh: float, gd: wp.vec3i, go: int,
                        values: wp.array(dtype=float), e: float):
    """Unit outward normal of a collider at q (central differences of step e); zero where
    the gradient vanishes."""
    ex = wp.vec3(e, 0.0, 0.0)
    ey = wp.vec3(0.0, e, 0.0)
    ez = wp.vec3(0.0, 0.0, e)
    g = wp.vec3(
        mpm_collider_sdf(kind, q + ex, hf, gh, gd, go, values) - mpm_collider_sdf(kind, q - ex, hf, gh, gd, go, values),
        mpm_collider_sdf(kind, q + ey, hf, gh, gd, go, values) - mpm_collider_sdf(kind, q - ey, hf, gh, gd, go, values),
        mpm_collider_sdf(kind, q + ez, hf, gh, gd, go, values) - mpm_collider_sdf(kind, q - ez, hf, gh, gd, go, values))
    lg = wp.length(g)
    n = wp.vec3(0.0)
    if lg > 1.0e-12:
        n = g / lg
    return n


@wp.func
def mpm_wall_node(x: float, wall: float, dx: float):
    """Whether a node at coordinate x lies at or behind a wall at ``wall`` (along the wall's
    inward normal), with a tolerance for the float32 node positions."""
    return x - wall <= 1.0e-3 * dx


@wp.kernel
def mpm_grid_update(grid: wp.array3d(dtype=wp.vec4), lo: wp.vec3i,
                    origin: wp.vec3, dx: float, dt: float, accel: wp.vec3,
                    wall_lo: wp.vec3, wall_hi: wp.vec3, walls: wp.array(dtype=int),
                    wall_bc: wp.array(dtype=int), wall_mu: wp.array(dtype=float),
                    col_kind: wp.array(dtype=int), col_center: wp.array(dtype=wp.vec3),
                    col_half: wp.array(dtype=wp.vec3), col_bc: wp.array(dtype=int),
                    col_mu: wp.array(dtype=float), col_h: wp.array(dtype=float),
                    col_dims: wp.array(dtype=wp.vec3i), col_off: wp.array(dtype=int),
                    sdf_values: wp.array(dtype=float), n_col: int):
    """Momentum to velocity (in place, xyz), external acceleration [m/s^2], walls and SDF
    colliders on every node at or behind their true surfaces; empty nodes get zero velocity."""
    ii, jj, kk = wp.tid()
    i = lo[0] + ii
    j = lo[1] + jj
    k = lo[2] + kk
    node = grid[i, j, k]
    m = node[3]
    v = wp.vec3(0.0)
    if m > 0.0:
        v = wp.vec3(node[0], node[1], node[2]) / m + dt * accel
        xn = origin + wp.vec3(float(i), float(j), float(k)) * dx
        for a in range(3):
            if walls[2 * a] != 0 and mpm_wall_node(xn[a], wall_lo[a], dx):
                n = wp.vec3(0.0)
                n[a] = 1.0
                v = mpm_apply_bc(v, n, wall_bc[2 * a], wall_mu[2 * a])
            if walls[2 * a + 1] != 0 and mpm_wall_node(-xn[a], -wall_hi[a], dx):
                n = wp.vec3(0.0)
                n[a] = -1.0
                v = mpm_apply_bc(v, n, wall_bc[2 * a + 1], wall_mu[2 * a + 1])
        for c in range(n_col):
            q = xn - col_center[c]
            kind = col_kind[c]
            d = mpm_collider_sdf(kind, q, col_half[c], col_h[c], col_dims[c], col_off[c],
                                 sdf_values)
            if d <= 1.0e-3 * dx:
                nc = mpm_collider_normal(kind, q, col_half[c], col_h[c], col_dims[c],
                                         col_off[c], sdf_values, 0.25 * dx)
                if wp.length(nc) > 0.0:
                    v = mpm_apply_bc(v, nc, col_bc[c], col_mu[c])
                else:
                    v = wp.vec3(0.0)
    grid[i, j, k] = wp.vec4(v[0], v[1], v[2], m)


@wp.kernel
def mpm_collider_keep_out(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3),
                          body: wp.array(dtype=int), dx: float,
                          col_kind: wp.array(dtype=int), col_center: wp.array(dtype=wp.vec3),
                          col_half: wp.array(dtype=wp.vec3), col_bc: wp.array(dtype=int),
                          col_mu: wp.array(dtype=float), col_h: wp.array(dtype=float),
                          col_dims: wp.array(dtype=wp.vec3i), col_off: wp.array(dtype=int),
                          sdf_values: wp.array(dtype=float), n_col: int):
    """After G2P: a particle inside a collider is projected back onto its surface (along the
    SDF gradient), the collider's condition applied to its velocity (the grid acts only at
    nodes). Launched only where the scene has colliders."""
    p = wp.tid()
    if body[p] >= 0:
        return
    xp = x[p]
    vp = v[p]
    moved = int(0)
    for c in range(n_col):
        q = xp - col_center[c]
        kind = col_kind[c]
        d = mpm_collider_sdf(kind, q, col_half[c], col_h[c], col_dims[c], col_off[c], sdf_values)
        if d < 0.0:
            nc = mpm_collider_normal(kind, q, col_half[c], col_h[c], col_dims[c], col_off[c],
                                     sdf_values, 0.25 * dx)
            xp = xp - d * nc
            vp = mpm_apply_bc(vp, nc, col_bc[c], col_mu[c])
            moved = 1
    if moved != 0:
        x[p] = xp
        v[p] = vp


# ---- grid to particles and plasticity ------------------------------------------------------


@wp.func
def mpm_project(Fn: wp.mat33, Jp_old: float, C: wp.mat33, dt: float, m: MaterialParams,
                jp_out: wp.array(dtype=float), p: int):
    """Plasticity / damage return mapping; returns the new (elastic) F, writes jp_out[p]."""
    Fr = Fn
    jp = Jp_old
    if m.kind == M_FLUID:
        jp = Jp_old * (1.0 + dt * (C[0, 0] + C[1, 1] + C[2, 2]))
        Fr = wp.identity(n=3, dtype=float)
    elif m.kind != M_ELASTIC and m.kind != M_RIGID:
        U = wp.mat33()
        s = wp.vec3()
        V = wp.mat33()
        wp.svd3(Fn, U, s, V)
        if m.kind == M_SNOW:
            sc = wp.vec3(wp.clamp(s[0], 1.0 - m.theta_c, 1.0 + m.theta_s),
                         wp.clamp(s[1], 1.0 - m.theta_c, 1.0 + m.theta_s),
                         wp.clamp(s[2], 1.0 - m.theta_c, 1.0 + m.theta_s))
            jp = wp.clamp(Jp_old * (s[0] * s[1] * s[2]) / (sc[0] * sc[1] * sc[2]), 0.6, 20.0)
            Fr = U * wp.diag(sc) * wp.transpose(V)
        elif m.kind == M_SAND:
            # Klar et al. 2016 with the volume correction of Tampubolon et al. 2017: Jp holds
            # the log-volume v_c a dilated particle must regain before it carries stress
            # again; the return mapping acts on the corrected Hencky strain e + v_c / 3, and
            # v_c <- v_c + log det F_trial - log det F_new
            e = mpm_log_sigma(s) + wp.vec3(Jp_old / 3.0)
            tr = e[0] + e[1] + e[2]
            if tr >= 0.0:
                Fr = U * wp.transpose(V)       # expansion: stress-free, cohesionless
                jp = tr
            else:
                jp = 0.0
                eh = e - wp.vec3(tr / 3.0)
                neh = wp.length(eh) + 1.0e-20
                dg = neh + (3.0 * m.lam + 2.0 * m.mu) / (2.0 * m.mu) * tr * m.alpha
                e = e - (wp.max(dg, 0.0) / neh) * eh
                Fr = U * wp.diag(mpm_exp_vec(e)) * wp.transpose(V)
        elif m.kind == M_MUD:
            e = mpm_log_sigma(s)
            tr = e[0] + e[1] + e[2]
            eh = e - wp.vec3(tr / 3.0)
            neh = wp.length(eh)
            s_trial = 2.0 * m.mu * neh
            k = wp.sqrt(2.0 / 3.0) * m.yield_stress
            if s_trial > k:
                relax = 1.0 + 2.0 * m.mu * dt / wp.max(m.visc, 1.0e-9)
                s_new = k + (s_trial - k) / relax
                e = eh * (s_new / s_trial) + wp.vec3(tr / 3.0)
                Fr = U * wp.diag(mpm_exp_vec(e)) * wp.transpose(V)
        elif m.kind == M_FRACTURE:
            smax = wp.max(s[0], wp.max(s[1], s[2]))
            dmg = wp.clamp((smax - 1.0 - m.crack) / m.crack, 0.0, 1.0)
            jp = wp.max(Jp_old, dmg)
            if jp >= 1.0:
                # fully broken: no stored tension, still resists compression
                Fr = U * wp.diag(wp.vec3(wp.min(s[0], 1.0), wp.min(s[1], 1.0),
                                         wp.min(s[2], 1.0))) * wp.transpose(V)
    jp_out[p] = jp
    return Fr


@wp.kernel
def mpm_g2p(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3),
            C: wp.array(dtype=wp.mat33), F: wp.array(dtype=wp.mat33),
            Jp: wp.array(dtype=float), mat: wp.array(dtype=int), body: wp.array(dtype=int),
            materials: wp.array(dtype=MaterialParams),
            grid: wp.array3d(dtype=wp.vec4), origin: wp.vec3, dx: float, dt: float,
            safe_lo: wp.vec3, safe_hi: wp.vec3, escaped: wp.array(dtype=int),
            wall_lo: wp.vec3, wall_hi: wp.vec3, walls: wp.array(dtype=int),
            wall_bc: wp.array(dtype=int), wall_mu: wp.array(dtype=float)):
    """Grid to particle: APIC velocity and affine matrix, advection (a particle that crosses
    a wall is projected back onto it, that wall's condition applied to its velocity; colliders:
    mpm_collider_keep_out), F update, plasticity.
    Particles of projected rigid bodies (body >= 0) are advected by mpm_rigid_apply."""
    p = wp.tid()
    inv_dx = 1.0 / dx
    xg = (x[p] - origin) * inv_dx
    base = mpm_stencil_base(xg)
    fx = xg - wp.vec3(float(base[0]), float(base[1]), float(base[2]))
    w = mpm_weights(fx)
    # v = sum w v_i and C = 4/dx sum w v_i ((i, j, k) - fx)^T, with the first moments
    # sum w v_i i (cx), ... summed axis by axis: C's column a is (c_a - fx_a v) 4 / dx
    nv = wp.vec3(0.0)
    cx = wp.vec3(0.0)
    cy = wp.vec3(0.0)
    cz = wp.vec3(0.0)
    for i in range(3):
        for j in range(3):
            n0 = grid[base[0] + i, base[1] + j, base[2]]
            n1 = grid[base[0] + i, base[1] + j, base[2] + 1]
            n2 = grid[base[0] + i, base[1] + j, base[2] + 2]
            t1 = w[1, 2] * wp.vec3(n1[0], n1[1], n1[2])
            t2 = w[2, 2] * wp.vec3(n2[0], n2[1], n2[2])
            row = w[0, 2] * wp.vec3(n0[0], n0[1], n0[2]) + t1 + t2
            wij = w[i, 0] * w[j, 1]
            nv += wij * row
            cx += (float(i) * wij) * row
            cy += (float(j) * wij) * row
            cz += wij * (t1 + 2.0 * t2)
    s4 = 4.0 * inv_dx
    nC = wp.matrix_from_cols(s4 * (cx - fx[0] * nv), s4 * (cy - fx[1] * nv),
                             s4 * (cz - fx[2] * nv))
    C[p] = nC
    m = materials[mat[p]]
    if body[p] < 0:
        xn = x[p] + dt * nv
        for a in range(3):
            if xn[a] < safe_lo[a] or xn[a] > safe_hi[a]:
                wp.atomic_add(escaped, 0, 1)
                xn[a] = wp.clamp(xn[a], safe_lo[a], safe_hi[a])
            if xn[a] < wall_lo[a] and walls[2 * a] != 0:
                xn[a] = wall_lo[a]
                n = wp.vec3(0.0)
                n[a] = 1.0
                nv = mpm_apply_bc(nv, n, wall_bc[2 * a], wall_mu[2 * a])
            if xn[a] > wall_hi[a] and walls[2 * a + 1] != 0:
                xn[a] = wall_hi[a]
                n = wp.vec3(0.0)
                n[a] = -1.0
                nv = mpm_apply_bc(nv, n, wall_bc[2 * a + 1], wall_mu[2 * a + 1])
        x[p] = xn
        v[p] = nv
        if m.kind == M_FLUID:
            Jp[p] = Jp[p] * (1.0 + dt * (nC[0, 0] + nC[1, 1] + nC[2, 2]))
        else:
            Fn = (wp.identity(n=3, dtype=float) + dt * nC) * F[p]
            F[p] = mpm_project(Fn, Jp[p], nC, dt, m, Jp, p)
    else:
        v[p] = nv


# ---- near-rigid bodies ------------------------------------------------------------------------


@wp.kernel
def mpm_rigid_sum(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3),
                  mass: wp.array(dtype=float), body: wp.array(dtype=int),
                  rb_m: wp.array(dtype=float), rb_mx: wp.array(dtype=wp.vec3),
                  rb_mv: wp.array(dtype=wp.vec3)):
    p = wp.tid()
    b = body[p]
    if b >= 0:
        wp.atomic_add(rb_m, b, mass[p])
        wp.atomic_add(rb_mx, b, mass[p] * x[p])
        wp.atomic_add(rb_mv, b, mass[p] * v[p])


@wp.kernel
def mpm_rigid_moments(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3),
                      mass: wp.array(dtype=float), body: wp.array(dtype=int),
                      rb_m: wp.array(dtype=float), rb_mx: wp.array(dtype=wp.vec3),
                      rb_L: wp.array(dtype=wp.vec3), rb_I: wp.array(dtype=wp.mat33)):
    p = wp.tid()
    b = body[p]
    if b >= 0:
        c = rb_mx[b] / rb_m[b]
        r = x[p] - c
        wp.atomic_add(rb_L, b, mass[p] * wp.cross(r, v[p]))
        wp.atomic_add(rb_I, b, mass[p] * (wp.dot(r, r) * wp.identity(n=3, dtype=float) - wp.outer(r, r)))


@wp.kernel
def mpm_rigid_apply(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3),
                    C: wp.array(dtype=wp.mat33), body: wp.array(dtype=int),
                    rb_m: wp.array(dtype=float), rb_mx: wp.array(dtype=wp.vec3),
                    rb_mv: wp.array(dtype=wp.vec3), rb_L: wp.array(dtype=wp.vec3),
                    rb_I: wp.array(dtype=wp.mat33), rb_R: wp.array(dtype=wp.mat33), dt: float,
                    safe_lo: wp.vec3, safe_hi: wp.vec3, escaped: wp.array(dtype=int)):
    """Replace a rigid body's particle velocities by the rigid motion with the same linear
    and angular momentum, then advect; the body's rotation is integrated in rb_R."""
    p = wp.tid()
    b = body[p]
    if b >= 0:
        c = rb_mx[b] / rb_m[b]
        V = rb_mv[b] / rb_m[b]
        Ib = rb_I[b]
        omega = wp.vec3(0.0)
        if wp.determinant(Ib) > 1.0e-30:
            omega = wp.inverse(Ib) * rb_L[b]
        r = x[p] - c
        vp = V + wp.cross(omega, r)
        W = wp.skew(omega)
        v[p] = vp
        C[p] = W
        # rotate the offset exactly (Rodrigues) so the body does not grow
        ang = wp.length(omega) * dt
        rn = r
        if ang > 1.0e-12:
            q = wp.quat_from_axis_angle(omega / wp.length(omega), ang)
            rn = wp.quat_rotate(q, r)
        xn = c + V * dt + rn
        for a in range(3):
            if xn[a] < safe_lo[a] or xn[a] > safe_hi[a]:
                wp.atomic_add(escaped, 0, 1)
                xn[a] = wp.clamp(xn[a], safe_lo[a], safe_hi[a])
        x[p] = xn


@wp.kernel
def mpm_rigid_rotate(rb_L: wp.array(dtype=wp.vec3), rb_I: wp.array(dtype=wp.mat33),
                     rb_R: wp.array(dtype=wp.mat33), dt: float):
    b = wp.tid()
    Ib = rb_I[b]
    if wp.determinant(Ib) > 1.0e-30:
        omega = wp.inverse(Ib) * rb_L[b]
        ang = wp.length(omega) * dt
        if ang > 1.0e-12:
            q = wp.quat_from_axis_angle(omega / wp.length(omega), ang)
            rb_R[b] = wp.quat_to_matrix(q) * rb_R[b]


# ---- sorting, diagnostics, surfaces ------------------------------------------------------------


@wp.kernel
def mpm_cell_keys(x: wp.array(dtype=wp.vec3), origin: wp.vec3, dx: float, nby: int, nbz: int,
                  keys: wp.array(dtype=int), values: wp.array(dtype=int)):
    """Sort key: 4x4x4-cell block, then the particle's octant within its cell, then the
    cell within the block. Neighbours in memory stay neighbours in space (cache reuse), yet
    the 32 threads of a GPU warp hold particles of 32 different cells with the same
    sub-cell offset, so the 27 scatter instructions of P2G never hit one node twice."""
    p = wp.tid()
    xg = (x[p] - origin) / dx
    i = int(xg[0])
    j = int(xg[1])
    k = int(xg[2])
    octant = 0
    if xg[0] - float(i) >= 0.5:
        octant += 4
    if xg[1] - float(j) >= 0.5:
        octant += 2
    if xg[2] - float(k) >= 0.5:
        octant += 1
    block = ((i >> 2) * nby + (j >> 2)) * nbz + (k >> 2)
    local = ((i & 3) * 4 + (j & 3)) * 4 + (k & 3)
    keys[p] = (block * 8 + octant) * 64 + local
    values[p] = p


@wp.kernel
def mpm_particle_cauchy(F: wp.array(dtype=wp.mat33), Jp: wp.array(dtype=float),
                        C: wp.array(dtype=wp.mat33), mat: wp.array(dtype=int),
                        materials: wp.array(dtype=MaterialParams),
                        sigma: wp.array(dtype=wp.mat33)):
    """Cauchy stress sigma = tau / J [Pa] of each particle."""
    p = wp.tid()
    m = materials[mat[p]]
    tau = mpm_kirchhoff(F[p], Jp[p], C[p], m)
    J = wp.determinant(F[p])
    if m.kind == M_FLUID:
        J = Jp[p]
    sigma[p] = tau / J


@wp.kernel
def mpm_splat_volume(x: wp.array(dtype=wp.vec3), vol: wp.array(dtype=float),
                     owner: wp.array(dtype=int), which: int, origin: wp.vec3, h: float,
                     field: wp.array3d(dtype=float)):
    """Volume fraction field (quadratic B-spline splat of particle volumes) of one object."""
    p = wp.tid()
    if owner[p] == which:
        xg = (x[p] - origin) / h
        base = mpm_stencil_base(xg)
        fx = xg - wp.vec3(float(base[0]), float(base[1]), float(base[2]))
        w = mpm_weights(fx)
        s = vol[p] / (h * h * h)
        for i in range(3):
            for j in range(3):
                for k in range(3):
                    wp.atomic_add(field, base[0] + i, base[1] + j, base[2] + k,
                                  w[i, 0] * w[j, 1] * w[k, 2] * s)


@wp.kernel
def mpm_collider_distance(points: wp.array(dtype=wp.vec3), kind: int, center: wp.vec3,
                          half: wp.vec3, h: float, dims: wp.vec3i, off: int,
                          values: wp.array(dtype=float), out: wp.array(dtype=float)):
    """Signed distance [m] of world points to one collider (as the grid update sees it)."""
    p = wp.tid()
    out[p] = mpm_collider_sdf(kind, points[p] - center, half, h, dims, off, values)


@wp.kernel
def mpm_gather(src: wp.array(dtype=Any), perm: wp.array(dtype=int), dst: wp.array(dtype=Any)):
    i = wp.tid()
    dst[i] = src[perm[i]]


# every overload declared up front, so the module (and its cache hash) is complete at first load
for _t in (wp.vec3, wp.mat33, float, int):
    wp.overload(mpm_gather, {"src": wp.array(dtype=_t), "perm": wp.array(dtype=int),
                             "dst": wp.array(dtype=_t)})


@wp.kernel
def mpm_max_speed(v: wp.array(dtype=wp.vec3), out: wp.array(dtype=float)):
    """out[0] = max particle speed [m/s] (out zeroed by the caller)."""
    p = wp.tid()
    wp.atomic_max(out, 0, wp.length(v[p]))
