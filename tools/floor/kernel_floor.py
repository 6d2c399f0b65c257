#!/usr/bin/env python3
"""Flops of the default spec's fused RK4 sensitivity kernel (rk4_sensitivities, 2 substeps),
counted on its dataflow with a structural lattice Z (exact 0) / O (exact 1) / G (general).

Three counts per interval:
  written : every operation in the generated source, minus those LLVM folds at compile time
            (x * 1.0 -> x; constant subexpressions t6, t7, t9, t10, t13 are consts)
  struct  : the same algorithm without operations on structural zeros and ones of the
            codegen's sparsity pattern (Z * x, Z + x, O * x cost nothing)
  const0  : struct, plus the zeros the spec's constants make: M_x = M_y, so
            t10 = (M_y - M_x)/Lambda_z = 0 and d omega'/du = d omega'/dv = 0
sincos is not counted here (its flops are measured separately: one call per stage).
"""
import sys

# usage: kernel_floor.py [substeps] [paper]   (paper: no current terms c_X, c_Y: 2 flops fewer
# per stage in f)
SUBSTEPS = int(sys.argv[1]) if len(sys.argv) > 1 else 2
PAPER = len(sys.argv) > 2 and sys.argv[2] == "paper"

Z, O, G = "Z", "O", "G"


class Counter:
    def __init__(self, mode):
        self.mode, self.n = mode, 0

    def mul(self, a, b):
        if self.mode == "written":
            if a == O and b != G or b == O and a != G:
                pass
            self.n += 0 if (a == "1lit" or b == "1lit") else 1
            a = O if a == "1lit" else a
            b = O if b == "1lit" else b
            if Z in (a, b):
                return Z
            return b if a == O else a if b == O else G
        a = O if a == "1lit" else a
        b = O if b == "1lit" else b
        if Z in (a, b):
            return Z
        if a == O:
            return b
        if b == O:
            return a
        self.n += 1
        return G

    def add(self, a, b):
        if self.mode == "written":
            self.n += 1
            if a == Z:
                return b
            if b == Z:
                return a
            return G
        if a == Z:
            return b
        if b == Z:
            return a
        self.n += 1
        return G


def stage_nominal(c, mode):
    """Flops of f and the Jacobian entries of one stage (without sincos)."""
    return _stage_nominal(c, mode) - (2 if PAPER else 0)


def _stage_nominal(c, mode):
    if mode == "const0":
        # t2 3, t3 1, t4 1, t5 1, t8 1, t12 1 | xdot: X 1, Y 2, u 5, v 5, omega 3 | jac: 1,1,1,1
        return 3 + 1 + 1 + 1 + 1 + 1 + 1 + 2 + 5 + 5 + 3 + 4
    # + t11 = t10 u (1), omega row t11 v (2 incl. its add), jac t10 v (1)
    return 3 + 1 + 1 + 1 + 1 + 1 + 1 + 1 + 2 + 5 + 5 + 5 + 5


def kernel(mode, substeps=2):
    c = Counter(mode)
    # f_x pattern: rows X, Y: (psi, u, v); psi: omega (literal 1.0); u, v, omega: (u, v, omega)
    jx = {0: [(2, G), (3, G), (4, G)], 1: [(2, G), (3, G), (4, G)], 2: [(5, "1lit")],
          3: [(3, G), (4, G), (5, G)], 4: [(3, G), (4, G), (5, G)], 5: [(3, G), (4, G), (5, G)]}
    if mode == "const0":
        jx[5] = [(5, G)]
    ju = {3: 4, 4: 5, 5: 5}  # row -> sensitivity column (u1 -> col 4, u2 -> col 5)
    # sensitivity columns: psi, u, v, omega, u1, u2
    S = [[Z] * 6 for _ in range(6)]
    for r, col in ((2, 0), (3, 1), (4, 2), (5, 3)):
        S[r][col] = O
    nominal = 0
    for sub in range(substeps):
        T = [row[:] for row in S]
        acc = None
        for st in range(4):
            nominal += stage_nominal(c, mode)
            if sub == 0 and st == 0:
                # rk_id: the Jacobian entries themselves (T = identity), no flops
                d = [[Z] * 6 for _ in range(6)]
                for i, terms in jx.items():
                    for (l, v) in terms:
                        if l >= 2:
                            d[i][l - 2] = O if v == "1lit" else G
                for i, col in ju.items():
                    d[i][col] = G
            else:
                d = []
                for i in range(6):
                    row = []
                    for col in range(6):
                        v = None
                        for (l, jv) in jx[i]:
                            p = c.mul(jv, T[l][col])
                            v = p if v is None else c.add(v, p)
                        if ju.get(i) == col:
                            v = c.add(v, G)
                        row.append(v)
                    d.append(row)
            # accumulate: stage 1 assigns, 2 and 3 add 2 d, 4 adds 1.0 d
            if st == 0:
                acc = [row[:] for row in d]
            else:
                w = "1lit" if st == 3 else G  # 2.0 * d is one flop (d + d)
                acc = [[c.add(acc[i][j], c.mul(w, d[i][j])) for j in range(6)] for i in range(6)]
            if st < 3:
                # rows X, Y of T are never read (no derivative depends on X, Y): LLVM
                # removes their stores, so they are not counted in any mode
                T = [[c.add(S[i][j], c.mul(G, d[i][j])) for j in range(6)] if i >= 2 else S[i][:]
                     for i in range(6)]
        S = [[c.add(S[i][j], c.mul(G, acc[i][j])) for j in range(6)] for i in range(6)]
    # state part: stage points 3 x 12, accumulation 12 + 12 + 6, final 12 per substep
    state = substeps * (36 + 30 + 12)
    pattern = ["".join(v[0] for v in row) for row in S]
    return c.n, nominal, state, pattern


for mode in ("written", "struct", "const0"):
    tan, nom, st, pat = kernel(mode, SUBSTEPS)
    print(f"{mode:8s} tangent {tan:5d}  nominal f+jac {nom:4d}  state rk4 {st:4d}  "
          f"sum {tan + nom + st:5d} per interval (+{4 * SUBSTEPS} sincos)  final [A|B] pattern {pat}")
