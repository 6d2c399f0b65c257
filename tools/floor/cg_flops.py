#!/usr/bin/env python3
"""Per-instruction callgrind data -> instructions and SSE2 flops per group of the solver.

usage: cg_flops.py <callgrind.out (--dump-instr=yes)> <binary> <steps> <generated-file-suffix>

Every executed instruction of the binary is disassembled (objdump -d) and classified:
  flops : addsd subsd mulsd divsd sqrtsd = 1; addpd subpd mulpd divpd sqrtpd = 2 (2 lanes).
          Portable x86-64 has no FMA: a multiply-add is two instructions, 2 flops.
  fpaux : other instructions on xmm registers that are not moves: min/max, and/andn/or/xor
          (abs, negation, selects, zeroing), compares, conversions, shuffles/unpacks.
Each execution of an instruction is one Ir event, so flops = sum over instructions of
(Ir x flops of the mnemonic): exact for the code as compiled.
The group of an instruction comes from its function and its inline chain (addr2line -i, the
innermost frame in a project source file: controller.rs / qp.rs / integrator.rs by line
range, the generated module by function; the line ranges CTRL, QP, SOLVE_TESTS and
RTI_UPDATE below are those of commit 476c911, see tools/floor/README.md). Leaf library
functions that are called, not inlined (sincos, libm, memset/memcpy), are charged to the call
site's group: Ir exactly (the call edge's inclusive cost), flops in proportion to that edge's
share of the callee's Ir.
"""
import re
import subprocess
import sys
from collections import defaultdict

cg_path, binary, steps, gen_suffix = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
binname = binary.split("/")[-1]

# ---- callgrind (positions: instr line; relative positions are decimal) -----------------
names = {}


def name(kind, tok):
    m = re.match(r"\((\d+)\)(?:\s+(.*))?$", tok)
    if not m:
        return tok
    if m.group(2) is not None:
        names[(kind, m.group(1))] = m.group(2)
    return names.get((kind, m.group(1)), tok)


self_cost = defaultdict(int)  # (ob, fn, addr) -> Ir
edges = []  # (ob, fn, addr, callee fn, calls, inclusive Ir)
ob = fn = cfn = None
last_addr = 0
pending = None
with open(cg_path) as f:
    for raw in f:
        line = raw.rstrip("\n")
        if not line or line[0] == "#":
            continue
        c0 = line[0]
        if c0 not in "+-*0123456789":
            key, _, val = line.partition("=")
            if key == "ob":
                ob = name("ob", val)
            elif key == "cob":
                name("ob", val)
            elif key == "fn":
                fn = name("fn", val)
            elif key == "cfn":
                cfn = name("fn", val)
            elif key in ("fl", "fi", "fe", "cfi", "cfl"):
                name("fl", val)
            elif key == "calls":
                pending = int(val.split()[0])
            continue
        toks = line.split()
        a = toks[0]
        if a == "*":
            addr = last_addr
        elif a[0] in "+-":
            addr = last_addr + int(a)
        else:
            addr = int(a, 16)
        last_addr = addr
        cost = int(toks[-1]) if len(toks) >= 3 else 0
        if pending is not None:
            edges.append((ob, fn, addr, cfn, pending, cost))
            pending = None
        else:
            self_cost[(ob, fn, addr)] += cost
total = sum(self_cost.values())

# ---- instruction classes ---------------------------------------------------------------
FLOP1 = {"addsd", "subsd", "mulsd", "divsd", "sqrtsd"}
FLOP2 = {"addpd", "subpd", "mulpd", "divpd", "sqrtpd"}
mnem = {}
dis = subprocess.run(["objdump", "-d", "--no-show-raw-insn", binary], capture_output=True, text=True).stdout
for l in dis.splitlines():
    m = re.match(r"\s+([0-9a-f]+):\s+(\S+)\s*(.*)", l)
    if m:
        mnem[int(m.group(1), 16)] = (m.group(2), m.group(3))


def klass(addr):
    mn, ops = mnem.get(addr, ("?", ""))
    if mn in FLOP1:
        return 1, 0
    if mn in FLOP2:
        return 2, 0
    if "xmm" in ops and not mn.startswith("mov"):
        return 0, 1
    return 0, 0


# ---- inline chains ---------------------------------------------------------------------
addrs = sorted({a for (o, _, a) in self_cost if o.endswith(binname)} |
               {e[2] for e in edges if e[0].endswith(binname)})
inp = "".join(f"{a:#x}\n0x0\n" for a in addrs)
out = subprocess.run(["addr2line", "-i", "-e", binary], input=inp, capture_output=True, text=True).stdout.splitlines()
chains, i = {}, 0
for a in addrs:
    fr = []
    while not out[i].startswith("??:"):
        fr.append(out[i])
        i += 1
    i += 1
    chains[a] = fr  # innermost first

# Line-0 code (the compiler merged or hoisted it, DWARF line 0): the chain of the nearest
# instruction with a line, by address (a heuristic; its Ir is reported as `guessed`).
def _resolved(a):
    fr = chains.get(a, [])
    return bool(fr) and not re.match(r".*:\?", fr[0].split(" (")[0]) and not fr[0].endswith(":0")


all_ins = sorted(mnem)
import bisect
guessed = set()
for a in addrs:
    if _resolved(a):
        continue
    k = bisect.bisect_left(all_ins, a)
    best = None
    for d in range(1, 400):
        for j in (k + d, k - d):
            if 0 <= j < len(all_ins):
                b = all_ins[j]
                if b not in chains:
                    fr = subprocess.run(["addr2line", "-i", "-e", binary, f"{b:#x}"], capture_output=True, text=True).stdout.splitlines()
                    chains[b] = fr
                if _resolved(b):
                    best = b
                    break
        if best is not None:
            break
    if best is not None:
        chains[a] = chains[best]
        guessed.add(a)

CTRL = [  # controller.rs line ranges (inclusive) -> group
    (678, 697, "warm-start shift"),
    (698, 733, "step: supervisor, shift call, make_feasible"),
    (784, 800, "lin: setup, input cost/grad/H diag"),
    (801, 809, "rk4 kernel (fused, incl. sincos)"),
    (810, 830, "lin: condensing S <- A S + B"),
    (831, 844, "lin: outputs kernel call, cost"),
    (845, 869, "lin: output rows J=jy S, gradient"),
    (870, 897, "lin: GN Hessian rank updates"),
    (898, 921, "lin: constraint rows"),
    (922, 936, "lin: symmetrise, totals"),
    (937, 1020, "QP build"),
    (1021, 1030, "solve_ocp: other"),
    (1031, 1036, "solve_ocp: other"),
    (1037, 1070, "stationarity / stopping tests"),
    (1071, 1093, "lin: setup, input cost/grad/H diag"),
    (1233, 1240, "stationarity / stopping tests"),
    (210, 235, "solve_ocp: other"),  # clamp_moves / clamp_input
]
QP = [
    (338, 400, "QP: solve wrapper"),
    (620, 820, "QP: warm shortcut (previous set, Cholesky of free block)"),
    (821, 891, "QP: factorisation (Cholesky, J = L^-T)"),
]
# solve_ocp lines: the stopping tests (stationarity, step norm) and the RTI update
SOLVE_TESTS = (1370, 1463)
RTI_UPDATE = (1464, 1475)


def group_of(fn_, addr):
    f = fn_ or ""
    if "rk4_sensitivities" in f:
        return "rk4 kernel (fused, incl. sincos)"
    if "cost_outputs_jacobian" in f or "outputs_jacobian" in f:
        return "lin: outputs + Jacobian kernel (incl. libm)"
    if "next_mode" in f:
        return "step: supervisor, shift call, make_feasible"
    if "weights" in f and "load" not in f:
        return "solve_ocp: other"
    for fr in chains.get(addr, []):  # innermost first
        m = re.match(r"(.*):(\d+)", fr.split(" (")[0])
        if not m:
            continue
        path, ln = m.group(1), int(m.group(2))
        if path.endswith("runtime/src/controller.rs"):
            for lo, hi, g in CTRL:
                if lo <= ln <= hi:
                    return g
            if 1241 <= ln <= 1646:
                if SOLVE_TESTS[0] <= ln <= SOLVE_TESTS[1]:
                    return "stationarity / stopping tests"
                if RTI_UPDATE[0] <= ln <= RTI_UPDATE[1]:
                    return "RTI update (w += dw, clamp)"
                return "solve_ocp: other"
            return f"controller.rs:{ln}"
        if path.endswith("runtime/src/qp.rs"):
            for lo, hi, g in QP:
                if lo <= ln <= hi:
                    return g
            return "QP: dual active set (adds/drops, steps)"
        if path.endswith("runtime/src/integrator.rs") or path.endswith(gen_suffix):
            return "rk4 kernel (fused, incl. sincos)"
    if "Chain" in f and "try_fold" in f:  # the `all(is_finite)` input checks
        return "solve_ocp: other"
    if "qp::" in f or "rotate_right" in f or "rotate_left" in f:  # rotates: QP drops
        return "QP: dual active set (adds/drops, steps)"
    return f"fn:{f[:60]}"


LEAF = re.compile(r"math::sincos|libm::|memset|memcpy|memmove|probestack")

fn_self = defaultdict(lambda: [0, 0, 0])
for (o, f_, a), c in self_cost.items():
    fl, aux = klass(a)
    s = fn_self[f_]
    s[0] += c
    s[1] += fl * c
    s[2] += aux * c
memo = {}


def incl(f_, depth=0):
    if f_ in memo:
        return memo[f_]
    ir, fl, aux = fn_self[f_]
    if depth < 20:
        for (o, cf, a, callee, n, c) in edges:
            if cf == f_ and callee != f_:
                ci, cfl, caux = incl(callee, depth + 1)
                sh = c / ci if ci else 0.0
                ir, fl, aux = ir + c, fl + cfl * sh, aux + caux * sh
    memo[f_] = (ir, fl, aux)
    return memo[f_]


grp = defaultdict(lambda: [0.0, 0.0, 0.0])
for (o, f_, a), c in self_cost.items():
    if LEAF.search(f_ or ""):
        continue
    fl, aux = klass(a)
    g = grp[group_of(f_, a)]
    g[0] += c
    g[1] += fl * c
    g[2] += aux * c
for (o, f_, a, callee, n, c) in edges:
    if LEAF.search(f_ or "") or not LEAF.search(callee or ""):
        continue
    ci, cfl, caux = incl(callee)
    sh = c / ci if ci else 0.0
    g = grp[group_of(f_, a)]
    g[0] += c
    g[1] += cfl * sh
    g[2] += caux * sh

print(f"total Ir {total} = {total / steps:.0f} per step ({steps} steps)")
print(f"| group | Ir/step | flops/step | fpaux/step | Ir/flop |")
print("|---|---:|---:|---:|---:|")
tot = [0.0, 0.0, 0.0]
for gname, (ir, fl, aux) in sorted(grp.items(), key=lambda kv: -kv[1][0]):
    tot = [tot[0] + ir, tot[1] + fl, tot[2] + aux]
    r = f"{ir / fl:.2f}" if fl else "-"
    print(f"| {gname} | {ir / steps:.0f} | {fl / steps:.0f} | {aux / steps:.0f} | {r} |")
print(f"| **sum** | {tot[0] / steps:.0f} | {tot[1] / steps:.0f} | {tot[2] / steps:.0f} | {tot[0] / tot[1]:.2f} |")
print("\nper function: self Ir, self flops | inclusive Ir, inclusive flops (per step)")
for f_, (ir, fl, aux) in sorted(fn_self.items(), key=lambda kv: -kv[1][0])[:20]:
    ii, ifl, _ = incl(f_)
    print(f"  {ir / steps:9.0f} {fl / steps:9.0f} | {ii / steps:9.0f} {ifl / steps:9.0f}  {(f_ or '')[:100]}")
print(f"guessed (line-0 code, chain of the nearest line by address): {sum(c for (o, f_, a), c in self_cost.items() if a in guessed) / steps:.0f} Ir/step")
unk = sum(c for (o, f_, a), c in self_cost.items() if o.endswith(binname) and a not in mnem)
print(f"\nIr at addresses objdump does not list as an instruction start (0 = positions parsed right): {unk}")
# libm call counts per step (for the transcendental count)
calls = defaultdict(int)
for (o, f_, a, callee, n, c) in edges:
    if LEAF.search(callee or "") and not LEAF.search(f_ or ""):
        calls[(callee or "")[:60]] += n
print("leaf calls per step:", {k: round(v / steps, 2) for k, v in calls.items()})
if len(sys.argv) > 5:
    pat = sys.argv[5]
    rows = [(c, a, f_) for (o, f_, a), c in self_cost.items() if not LEAF.search(f_ or "") and group_of(f_, a).startswith(pat)]
    rows.sort(reverse=True)
    for c, a, f_ in rows[:12]:
        print(c // steps, hex(a), mnem.get(a), chains.get(a, [])[:3])
