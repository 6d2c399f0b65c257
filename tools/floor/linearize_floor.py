#!/usr/bin/env python3
"""Structural flop floor of one linearisation of the default spec (N = 20, TC = 6, NU = 2,
4 weighted outputs e_u, e_v, h_s, h_c, no path constraints), on a Z/O/G lattice.

For every stage k the condensed sensitivity S_k = dx_k/dw (6 x 12) is propagated as a
pattern. A flop is counted only when no operand is a structural zero (or a one, for
products); a multiply-add is 2 flops. Two sparsity levels:
  struct : the codegen's pattern (16 of 36 non-zeros of f_x)
  const0 : also the zeros the spec's constants make (M_x = M_y: d omega'/du = d omega'/dv = 0)
Two ways to get S_{k+1}:
  AB     : the kernel as generated (tangents of [A | B], 6 columns) then S <- A S + B E_m
  direct : the RK4 tangent recursion seeded with [S_k | E_m] (only the non-zero columns of
           S_k: 2, 4, ..., 10 in intervals 1..5; 12 after), no A at all
The floor takes the cheaper per interval. Kernel flops exclude sincos (8 calls per interval,
the same in every variant; measured separately).
"""
import importlib.util
import sys

Z, O, G = "Z", "O", "G"
NX, NU, N, TC = 6, 2, 20, 6
NW = NU * TC


def mul(a, b, cnt):
    if Z in (a, b):
        return Z
    if a == O:
        return b
    if b == O:
        return a
    cnt[0] += 1
    return G


def add(a, b, cnt):
    if a == Z:
        return b
    if b == Z:
        return a
    cnt[0] += 1
    return G


def jx_pattern(mode):
    jx = {0: [2, 3, 4], 1: [2, 3, 4], 2: [5], 3: [3, 4, 5], 4: [3, 4, 5], 5: [3, 4, 5]}
    if mode == "const0":
        jx[5] = [5]
    ones = {(2, 5)}  # d psi'/d omega = 1
    return jx, ones


JU = {3: 0, 4: 1, 5: 1}  # row -> input (u1 -> u, u2 -> v and omega)


def rk4_tangent(mode, seed, inputs, substeps=2):
    """Flops of the RK4 tangent recursion over one interval from tangent `seed` (6 x m
    pattern) with input columns `inputs` (col -> input index). Returns (flops, final)."""
    jx, ones = jx_pattern(mode)
    cnt = [0]
    m = len(seed[0])
    S = [row[:] for row in seed]
    for sub in range(substeps):
        T = [row[:] for row in S]
        acc = None
        for st in range(4):
            d = []
            for i in range(NX):
                row = []
                for c in range(m):
                    v = Z
                    for l in jx[i]:
                        jv = O if (i, l) in ones else G
                        v = add(v, mul(jv, T[l][c], cnt), cnt)
                    if i in JU and inputs.get(c) == JU[i]:
                        v = add(v, G, cnt)
                    row.append(v)
                d.append(row)
            if st == 0:
                acc = [r[:] for r in d]
            else:
                w = O if st == 3 else G
                acc = [[add(acc[i][j], mul(w, d[i][j], cnt), cnt) for j in range(m)] for i in range(NX)]
            if st < 3:
                T = [[add(S[i][j], mul(G, d[i][j], cnt), cnt) for j in range(m)] if i >= 2 else S[i][:]
                     for i in range(NX)]
        S = [[add(S[i][j], mul(G, acc[i][j], cnt), cnt) for j in range(m)] for i in range(NX)]
    return cnt[0], S


NOMINAL = {"struct": 256, "const0": 224}  # f + Jacobian entries, 8 stages (kernel_floor.py)
STATE = 156  # RK4 of the state itself, 2 substeps


def ab_kernel(mode):
    seed = [[Z] * 6 for _ in range(NX)]
    for r, c in ((2, 0), (3, 1), (4, 2), (5, 3)):
        seed[r][c] = O
    f, S = rk4_tangent(mode, seed, {4: 0, 5: 1})
    # A (6 x 6): inert columns X, Y are e_X, e_Y; columns psi..omega from S[:, 0..4]
    A = [[O if (i == j and j < 2) else Z for j in range(NX)] for i in range(NX)]
    for i in range(NX):
        for j in range(4):
            A[i][2 + j] = S[i][j]
    B = [[S[i][4], S[i][5]] for i in range(NX)]
    return f, A, B


# jy pattern of the 4 weighted outputs (cost_outputs_jacobian_0): e_u X,Y,psi,u; e_v X,Y,psi,v;
# h_s X,Y,psi; h_c X,Y,psi
JY = [[0, 1, 2, 3], [0, 1, 2, 4], [0, 1, 2], [0, 1, 2]]


def linearize(mode, choose):
    fl = {"kernel tangent": 0, "kernel nominal+state": 0, "condense": 0, "output rows": 0,
          "gradient": 0, "hessian": 0, "inputs": 0}
    fab, A, B = ab_kernel(mode)
    S = [[Z] * NW for _ in range(NX)]
    for k in range(N):
        mv = min(k, TC - 1)
        fl["inputs"] += 2 * NU  # cost r u^2 (2), grad 2 r u (2) per input... kept small
        fl["kernel nominal+state"] += NOMINAL[mode] + STATE
        # AB: kernel + S <- A S + B E
        cnt = [0]
        Sn_ab = [[Z] * NW for _ in range(NX)]
        for i in range(NX):
            for c in range(NW):
                v = Z
                for l in range(NX):
                    v = add(v, mul(A[i][l], S[l][c], cnt), cnt)
                if mv * NU <= c < (mv + 1) * NU:
                    v = add(v, B[i][c - mv * NU], cnt)
                Sn_ab[i][c] = v
        cost_ab = fab + cnt[0]
        # direct: seed with the non-zero columns of S and the current move's columns
        cols = [c for c in range(NW) if any(S[i][c] != Z for i in range(NX)) or mv * NU <= c < (mv + 1) * NU]
        seed = [[S[i][c] for c in cols] for i in range(NX)]
        inputs = {j: cols[j] - mv * NU for j in range(len(cols)) if mv * NU <= cols[j] < (mv + 1) * NU}
        fd, Sd = rk4_tangent(mode, seed, inputs)
        if choose == "AB" or (choose == "best" and cost_ab <= fd):
            fl["kernel tangent"] += fab
            fl["condense"] += cnt[0]
            S = Sn_ab
        else:
            fl["kernel tangent"] += fd
            Sn = [[Z] * NW for _ in range(NX)]
            for i in range(NX):
                for j, c in enumerate(cols):
                    Sn[i][c] = Sd[i][j]
            S = Sn
        # output rows J_i = jy_i S, gradient += 2 w y J_i, H += 2 w J_i^T J_i (lower triangle)
        cnt = [0]
        rows = []
        for nz in JY:
            r = []
            for c in range(NW):
                v = Z
                for l in nz:
                    v = add(v, mul(G, S[l][c], cnt), cnt)
                r.append(v)
            rows.append(r)
        fl["output rows"] += cnt[0]
        cnt = [0]
        for r in rows:
            gy = mul(G, G, cnt)  # 2 w y
            for c in range(NW):
                add(G, mul(gy, r[c], cnt), cnt)
        fl["gradient"] += cnt[0]
        cnt = [0]
        H = [[Z] * NW for _ in range(NW)]
        for r in rows:
            for a in range(NW):
                ra = mul(G, r[a], cnt)  # 2 w J_i[a]
                for b in range(a + 1):
                    H[a][b] = add(G if k else Z, mul(ra, r[b], cnt), cnt) if ra != Z and r[b] != Z else H[a][b]
        fl["hessian"] += cnt[0]
    return fl


for mode in ("struct", "const0"):
    for choose in ("AB", "best"):
        fl = linearize(mode, choose)
        print(f"{mode:6s} {choose:4s} " + "  ".join(f"{k} {v}" for k, v in fl.items()) + f"  total {sum(fl.values())}")
