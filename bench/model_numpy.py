#!/usr/bin/env python3
"""The numpy reference of bench_model: a plain Gram-based ST-HOSVD (views first: only the view
Gram of D, then the illumination Gram of the projected tensor) of a tensor of
the same size and layout (views x lights x texels, texels fastest, float32), in blocks of 8192
texels, on numpy's BLAS (OpenBLAS on Debian). Run by bench/model_speed.sh beside bench_model.

    python3 bench/model_numpy.py [illum_rank view_rank] [texels] [--both-grams]

--both-grams also forms the illumination Gram of D in the first loop, as btfkit did before
2026-12-24 and as the script issue 14 measured did (two Grams of D: its 282 GFLOP count).
"""
import resource
import sys
import time

import numpy as np

both_grams = "--both-grams" in sys.argv
sys.argv = [a for a in sys.argv if a != "--both-grams"]
rl = int(sys.argv[1]) if len(sys.argv) > 2 else 16
rv = int(sys.argv[2]) if len(sys.argv) > 2 else 16
T = int(sys.argv[3]) if len(sys.argv) > 3 else 256 * 256 * 3
L = V = 81
B = 8192

# GEMM peak: float32 square products.
n = 2048
a = np.random.default_rng(1).random((n, n), dtype=np.float32)
t = time.perf_counter()
reps = 0
while time.perf_counter() - t < 2.0:
    a @ a
    reps += 1
print(f"numpy float32 GEMM {n}^3: {2 * n**3 * reps / (time.perf_counter() - t) / 1e9:.1f} GFLOP/s")

rng = np.random.default_rng(2)
D = np.empty((V, L, T), dtype=np.float32)
tex = rng.random(T, dtype=np.float32)
lobe = (0.5 + 0.4 * np.cos(0.07 * np.arange(L, dtype=np.float32)))[:, None]
for v in range(V):  # smooth lobes times a texture plus noise, like bench_model's data
    D[v] = lobe * tex[None, :] * np.float32(0.5 + 0.3 * np.sin(0.05 * v))
    D[v] += np.float32(0.01) * (rng.random((L, T), dtype=np.float32) - np.float32(0.5))
print(f"data {V} x {L} x {T} float32 = {D.nbytes / 1e9:.2f} GB")

def sthosvd(D):
    t0 = time.perf_counter()
    GV = np.zeros((V, V))
    GL = np.zeros((L, L))
    for s in range(0, T, B):                                   # the view Gram of D: one pass
        X = D[:, :, s:s + B]                                   # V x L x b
        if both_grams:
            GL += np.matmul(X, X.transpose(0, 2, 1)).sum(0)    # sum_v X_v X_v^T, unused after
        Y = np.ascontiguousarray(X.transpose(1, 0, 2))         # L x V x b
        GV += np.matmul(Y, Y.transpose(0, 2, 1)).sum(0)
    t_gram = time.perf_counter() - t0
    Uv = np.linalg.eigh(GV)[1][:, ::-1][:, :rv].astype(np.float32)
    Dv = (Uv.T @ D.reshape(V, L * T)).reshape(rv, L, T)       # projection onto U_view
    GL2 = np.zeros((L, L))
    for r in range(rv):
        GL2 += Dv[r] @ Dv[r].T
    Ul = np.linalg.eigh(GL2)[1][:, ::-1][:, :rl].astype(np.float32)
    core = np.matmul(Ul.T[None, :, :], Dv)                     # rv x rl x T: the basis T
    total = np.trace(GV)
    err = np.sqrt(max(0.0, total - float(np.sum(core.astype(np.float64) ** 2))) / total)
    return time.perf_counter() - t0, t_gram, err


# Twice, as bench_model: the first run also pays for memory the process never touched before.
cold = sthosvd(D)[0]
t_all, t_gram, err = sthosvd(D)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
print(f"numpy sthosvd ranks {rl},{rv}{' (both Grams of D)' if both_grams else ''}: first run {cold:.1f} s, second {t_all:.1f} s (Grams {t_gram:.1f} s), "
      f"relative error {err:.4f}, peak RSS {peak:.2f} GiB")
