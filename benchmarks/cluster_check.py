"""The checks of benchmarks/cluster_pairs.py: the outputs' agreement, the float64 reference of
the solver's loops (the scale of their float32 round-off), and the assembly of the cluster
kernels' inner loop.

Agreement (``compare``), per output of loop A and loop B over the fluid particles:
max|d| / max|ref| and sum|d| / sum|ref| (d = cluster - solver).  The second is the form of the
float32 tolerance of tests/test_rates.py (a residual over the summed magnitudes, < 1e-6 in float32:
``test_momentum_sum_is_the_external_force_with_every_term_on``).  For scale, the max ratio of the
solver's float32 loops and of the cluster loops against the solver's float64 loops on the float64
rows of the same stage (the float32 round-off of each).
"""
from __future__ import annotations

import re

import numpy as np

from solver.sph.layout import NJ
from solver.sph.records import Closures, Geometry, PairList, Rates, loop_constants


def _ratio(a, b):
    return 0.0 if a == 0.0 else (a / b if b > 0.0 else float("inf"))


def compare(mine, ref, ref64):
    """{rel_max, rel_l1, worst (particle of the largest |d|), f32_noise, cluster_f64, ok} of one
    output: ok when rel_l1 < 1e-6 (tests/test_rates.py's float32 bound) or, where the solver's
    own float32 loops miss their float64 result by more than that (sums that cancel), when the
    cluster loops come as close to the float64 result as they do (within 2x)."""
    x, y, z = (np.asarray(v, float) for v in (mine, ref, ref64))
    d = np.abs(x - y).reshape(len(y), -1)
    zmax = float(np.abs(z).max())
    out = {"rel_max": _ratio(float(d.max()), float(np.abs(y).max())),
           "rel_l1": _ratio(float(d.sum()), float(np.abs(y).sum())),
           "worst": int(np.argmax(d.max(axis=1))),
           "f32_noise": _ratio(float(np.abs(y - z).max()), zmax),
           "cluster_f64": _ratio(float(np.abs(x - z).max()), zmax)}
    out["ok"] = bool(out["rel_l1"] < 1e-6 or out["cluster_f64"] <= 2.0 * out["f32_noise"])
    return out


def fresh(outs, views):
    """Zeroed output arrays like ``outs``; where ``views``, a column view of a wider array (the
    layout the backend passes)."""
    new = []
    for x, v in zip(outs, views):
        if v:
            buf = np.zeros((x.shape[0], NJ), x.dtype)
            x = buf[:, 0] if x.ndim == 1 else buf[:, :x.shape[1]]
            new.append(x)
        else:
            new.append(np.zeros_like(x))
    return new


def reference_f64(cap):
    """The solver's loop A and loop B in float64 on the float64 rows of the captured stage
    (the rows at each loop's call, before the float32 copy); {a: outputs, b: outputs}."""
    from solver.sph.rates import loop_a_gradients, loop_b_rates
    be, stage = cap["backend"], cap["stage"]
    kc = loop_constants(be.h, np.float64, be.disc.les_wall_len2, (0.0, 0.0, 0.0),
                        tuple(be.bounds))
    a_in, b_in = list(cap["a_in"]), list(cap["b_in"])
    a_in[4], a_in[5], a_in[6] = cap["a_rows64"].reshape(-1), kc, float(be.w_dx)
    b_in[5], b_in[6], b_in[7], b_in[8] = cap["b_rows64"].reshape(-1), kc, float(stage.mu), 0.0
    oa, ob = fresh(cap["a_out"], cap["a_view"]), fresh(cap["b_out"], cap["b_view"])
    call_a(loop_a_gradients, a_in, oa)
    call_b(loop_b_rates, b_in, ob)
    return {"a": oa, "b": ob}


def call_a(loop, a_in, oa):
    """rates.loop_a_gradients (or a compiled copy, ``loop``) on the positional inputs of the
    capture (nf, start, end, idx, rows, kc, w_dx, les_coef, delta_coef, delta_const,
    nu_delta_cap, shift_coef) and the outputs ``oa`` (records.Geometry's fields in order)."""
    nf, start, end, idx, rows, kc = a_in[:6]
    loop(nf, PairList(start, end, end, idx), rows, kc, Closures(*a_in[6:12]), Geometry(*oa))


def call_b(loop, b_in, ob):
    """rates.loop_b_rates on the positional inputs (nf, start, gstart, end, idx, rows, kc, mu,
    rho_off, body) and the outputs ``ob`` (records.Rates' fields in order)."""
    nf, start, gstart, end, idx, rows, kc, mu, rho_off, body = b_in
    loop(nf, PairList(start, gstart, end, idx), rows, kc, mu, rho_off, body, Rates(*ob))


# -- assembly -----------------------------------------------------------------------------------
ARITH = ("add", "sub", "mul", "fmadd", "fmsub", "fnmadd", "fnmsub", "max", "min", "sqrt", "div",
         "rcp", "rsqrt", "cmp", "blend", "and")
SHUFFLE = ("shuf", "perm", "extract", "insert", "unpck", "hadd", "broadcast", "movhl", "movsh")


def _synthetic(cj):
    """A tiny layout (random cloud) to compile the kernels for the solver's argument types."""
    from cluster_kernels import build_layout, build_pairs, fill_soa
    rng = np.random.default_rng(0)
    nf, ng, dx = 64, 32, 0.01
    rows = np.zeros((nf + ng, NJ), np.float32)
    rows[:, 0:3] = rng.uniform(0, 4 * dx, (nf + ng, 3))
    rows[:, 7] = dx ** 3
    lay = build_layout(rows, nf, dx, cj)
    X = np.empty((NJ, lay["perm"].shape[0]), np.float32)
    fill_soa(rows, lay["perm"], X)
    cp = build_pairs(lay, X, 3.3 * dx)
    kc = loop_constants(1.65 * dx, np.float32)
    z1, z3 = (lambda: np.zeros(nf)), (lambda: np.zeros((nf, 3)))
    a_out = [z1(), np.zeros((nf, 9)), z3(), z3(), z3(), z1(), z1(), z1(), np.zeros(nf, np.int64)]
    b_out = [z1(), z3(), z3()] + [z1() for _ in range(6)]
    a_args = (cp["nci"], lay["perm"], cp["cp_start"], cp["cp_end"], cp["cjl"], cp["bbj"],
              cp["r2"], X, kc,
              np.float32(1.0), 1.0, 1.0, 0.0, 1.0, 1.0, *a_out)
    b_args = (cp["nci"], lay["perm"], cp["cp_start"], cp["cp_gstart"], cp["cp_end"], cp["cjl"],
              cp["bbj"], cp["r2"],
              X, kc, np.float32(1e-3), np.float32(1000.0), np.zeros(3), *b_out)
    return a_args, b_args


def _solver_synthetic():
    """Arguments of the solver's loop A and loop B with the cpu backend's types (float32 rows as
    64-bit words, grad_rho, nu_delta, mu_t as column views of the float64 rows)."""
    nf, dx = 8, 0.01
    rows = np.zeros((nf, NJ), np.float32)
    rows[:, 0:3] = np.random.default_rng(0).uniform(0, 2 * dx, (nf, 3))
    flat = rows.reshape(-1).view(np.uint64)
    start = np.arange(nf, dtype=np.int64) * (nf - 1)
    idx = np.array([j for i in range(nf) for j in range(nf) if j != i], np.int64)
    end = start + nf - 1
    jd = np.zeros((nf, NJ))
    kc = loop_constants(1.65 * dx, np.float32)
    z1, z3 = (lambda: np.zeros(nf)), (lambda: np.zeros((nf, 3)))
    pairs = PairList(start, end, end, idx)
    a = (nf, pairs, flat, kc, Closures(np.float32(1.0), 1.0, 1.0, 0.0, 1.0, 1.0),
         Geometry(z1(), np.zeros((nf, 9)), z3(), z3(), jd[:, 12:15], z1(), jd[:, 15], jd[:, 16],
                  np.zeros(nf, np.int64)))
    b = (nf, pairs, flat, kc, np.float32(1e-3), np.float32(1000.0), np.zeros(3),
         Rates(z1(), z3(), z3(), *(z1() for _ in range(6))))
    return a, b


def _loops(lines):
    """(first, last) line of every loop: a label and a later jump back to it."""
    where, loops = {}, []
    for k, ln in enumerate(lines):
        m = re.match(r"^(\.LBB\d+_\d+):", ln)
        if m:
            where[m.group(1)] = k
        m = re.match(r"^\s+j\w+\s+(\.LBB\d+_\d+)\s*$", ln)
        if m and where.get(m.group(1), k) < k:
            loops.append((where[m.group(1)], k))
    return loops


def _stats(body):
    s = {"instructions": 0, "packed_arith": {"xmm": 0, "ymm": 0, "zmm": 0}, "scalar_ss_arith": 0,
         "scalar_sd_arith": 0, "gathers": 0, "shuffles": 0, "vector_loads": 0}
    for ln in body:
        t = ln.split()
        if not t or t[0].endswith(":") or t[0].startswith("."):
            continue
        op, rest = t[0], " ".join(t[1:])
        s["instructions"] += 1
        if "gather" in op:
            s["gathers"] += 1
        elif any(x in op for x in SHUFFLE):
            s["shuffles"] += 1
        elif op.startswith("vmov") and "(" in rest and re.search(r"[yz]mm", rest):
            s["vector_loads"] += 1
        elif any(x in op for x in ARITH):
            if op.endswith("ps"):
                w = "zmm" if "zmm" in rest else "ymm" if "ymm" in rest else "xmm"
                s["packed_arith"][w] += 1
            elif op.endswith("ss"):
                s["scalar_ss_arith"] += 1
            elif op.endswith("sd"):
                s["scalar_sd_arith"] += 1
    return s


def pair_loop_report(asm):
    """The innermost loops of ``asm`` that hold a square root (the pair loops), with their
    instruction statistics and the first lines of each."""
    lines = asm.splitlines()
    loops = _loops(lines)
    inner = [L for L in loops if not any(o != L and L[0] <= o[0] and o[1] <= L[1] for o in loops)]
    found = []
    for a, b in inner:
        body = lines[a:b + 1]
        if any("sqrt" in ln.split()[0] for ln in body if ln.split()):
            found.append({"lines": [a + 1, b + 1], "stats": _stats(body),
                          "excerpt": [ln.rstrip() for ln in body[:40]]})
    return found


def asm_report(cj, form, path, prune=False):
    """Compile the cluster kernels (serial twins and parallel ones) for ``cj``, write their
    assembly to ``path`` and print what their pair loops are made of."""
    import llvmlite.binding as llvm
    from cluster_loops import make_kernels
    from numba.core import config
    k = make_kernels(cj, form, prune)
    a_args, b_args = _synthetic(cj)
    print(f"host cpu {llvm.get_host_cpu_name()}, compiled for "
          f"{config.CPU_NAME or 'the host'} (NUMBA_CPU_NAME), CJ = {cj}, form {form}")
    out, res = [], {}
    import numba as nb
    from solver.sph import rates
    # the solver's loops, compiled here from their source (the cached copies hold no assembly)
    par = nb.njit(parallel=True, fastmath=True)
    sa, sb = _solver_synthetic()
    kernels = (("loop_a", k.loop_a, a_args), ("loop_b", k.loop_b, b_args),
               ("loop_a_serial", k.loop_a_serial, a_args),
               ("loop_b_serial", k.loop_b_serial, b_args),
               ("solver loop_a_gradients", par(rates.loop_a_gradients.py_func), sa),
               ("solver loop_b_rates", par(rates.loop_b_rates.py_func), sb))
    for name, f, args in kernels:
        f(*args)
        asm = f.inspect_asm(f.signatures[0])
        out.append(f"# ===== {name} (CJ = {cj}, form {form}) =====\n{asm}")
        loops = pair_loop_report(asm)
        res[name] = loops
        print(f"\n{name}: {len(loops)} innermost loop(s) with a square root")
        for L in loops:
            s = L["stats"]
            print(f"  lines {L['lines'][0]}-{L['lines'][1]} of its listing: {s['instructions']} "
                  f"instructions; packed-single arithmetic xmm {s['packed_arith']['xmm']}, ymm "
                  f"{s['packed_arith']['ymm']}, zmm {s['packed_arith']['zmm']}; scalar ss "
                  f"{s['scalar_ss_arith']}, sd {s['scalar_sd_arith']}; gathers {s['gathers']}; "
                  f"shuffles/extracts {s['shuffles']}; vector loads {s['vector_loads']}")
    with open(path, "w") as fh:
        fh.write("\n".join(out))
    print(f"\nassembly written to {path}")
    return res
