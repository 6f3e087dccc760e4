# Least-squares fit of eq. (1), gamma_dot = a sigma^1/2 - b sigma + c sigma^2, to the steady
# low-stress flow at phi = 0.785 (weights 1/sem^2 of gamma_dot_flow); exploratory, not a gate.
import csv, math, os
here = os.path.dirname(os.path.abspath(__file__))
rows = list(csv.DictReader(open(os.path.join(here, 'summary.csv'))))
pts = [(float(r['sigma']), float(r['gamma_dot_flow']), float(r['gamma_dot_flow_sem'])) for r in rows]
def solve(A, b):
    n = len(b); M = [A[i][:] + [b[i]] for i in range(n)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(M[r][c])); M[c], M[p] = M[p], M[c]
        for r in range(n):
            if r != c:
                f = M[r][c] / M[c][c]; M[r] = [x - f * y for x, y in zip(M[r], M[c])]
    return [M[i][n] / M[i][i] for i in range(n)]
fits = {}
for name, basis in [("a, b, c", lambda s: [math.sqrt(s), -s, s * s]), ("a, b", lambda s: [math.sqrt(s), -s]), ("a only (Bagnold)", lambda s: [math.sqrt(s)])]:
    k = len(basis(1.0)); A = [[0.0] * k for _ in range(k)]; y = [0.0] * k
    for s, g, e in pts:
        v = basis(s); w = 1 / e**2
        for i in range(k):
            y[i] += w * v[i] * g
            for j in range(k): A[i][j] += w * v[i] * v[j]
    p = solve(A, y)
    fits[name] = p
    chi2 = sum(((g - sum(pi * vi for pi, vi in zip(p, basis(s)))) / e) ** 2 for s, g, e in pts)
    print(f"{name}: params {['%.4g' % x for x in p]}, chi2 {chi2:.1f} for {len(pts) - k} dof;",
          "residuals", ['%+.1f%%' % (100 * (sum(pi * vi for pi, vi in zip(p, basis(s))) / g - 1)) for s, g, e in pts])
for s, g, e in pts: print(f"sigma {s:.2e}: gamma_dot {g:.4e} +- {e:.1e}")
# the three-term fit extrapolated to the higher stresses of the one-sample grid (T_run = 4e4)
a, b, c = fits["a, b, c"]
old = {r['sigma']: float(r['gamma_dot_flow']) for r in csv.DictReader(open(os.path.join(here, '..', 'stress_n8000_fig4_1sample', 'summary.csv'))) if r['phi'] == '0.785'}
for s in ['4.6e-4', '1e-3', '2.2e-3', '4.6e-3', '1e-2']:
    x = float(s); print(s, "fit", '%.3e' % (a * math.sqrt(x) - b * x + c * x * x), "measured", '%.3e' % old[s])
