#!/usr/bin/env python3
"""Reference J of hinf_exact (closed-loop H2^2 of the central controller (4.25)) to ~30 digits.

Usage: flexloc export CONFIG [--x ...] -o point.json; scripts/hinf-exact-reference-j.py point.json ...

At the exported gamma: X and Y of (4.23)-(4.24) by Newton from SciPy's solutions (a balanced
Hamiltonian where SciPy's pencil solver fails), every Newton step and the closed-loop Gramian
solved in double and refined against mpmath residuals; prints J for the plant in both exported
realizations next to the code's J (docs/performance.md, "Issue 13, session 12"). Assumes
D11 = D22 = 0, C1'D12 = 0, B1 D21' = 0 (the thesis plants). Slow: ~10 s at 21 states.
"""
import json, sys
import numpy as np, scipy.linalg as sl
import mpmath as mp
mp.mp.dps = 40

def M(a): return mp.matrix([[mp.mpf(float(v)) for v in row] for row in a])
def tonp(m): return np.array([[float(m[i,j]) for j in range(m.cols)] for i in range(m.rows)])
def T(m): return m.T

def lyap_refined(S, C, iters=8):
    """Solve S' E + E S + C = 0 (mp matrices), double solves, mp residual refinement."""
    Sd = tonp(S)
    E = mp.zeros(S.rows, S.cols)
    for _ in range(iters):
        R = T(S)*E + E*S + C
        Rd = tonp(R)
        if np.abs(Rd).max() == 0: break
        dE = sl.solve_continuous_lyapunov(Sd.T, -Rd)
        E = E + M(dE)
        E = (E + T(E))/2
    return E

def care_mp(A, G, Q, X0, steps=12, tag=''):
    """Newton on A'X + XA - XGX + Q = 0 in mp, Newton step S'E+ES+R=0, S = A - G X."""
    X = X0
    qn = mp.mnorm(Q, 'f')
    for k in range(steps):
        R = T(A)*X + X*A - X*G*X + Q
        scale = 2*mp.mnorm(T(A)*X,'f') + mp.mnorm(X*G*X,'f') + qn
        rel = mp.mnorm(R,'f')/scale
        if rel < mp.mpf(10)**-34: break
        S = A - G*X
        E = lyap_refined(S, R)
        X = X + E
        X = (X+T(X))/2
    R = T(A)*X + X*A - X*G*X + Q
    scale = 2*mp.mnorm(T(A)*X,'f') + mp.mnorm(X*G*X,'f') + qn
    print(f'  {tag} Newton steps {k}, relative residual {float(mp.mnorm(R,"f")/scale):.2e}', file=sys.stderr)
    return X

def j_of(A, B1, B2, C1, C2, D12, D21, R1i, R2i, g, X, Y):
    F = -R1i*T(B2)*X
    L = -Y*T(C2)*R2i
    Z = (mp.eye(A.rows) - Y*X/g**2)**-1
    Ak = A + B1*T(B1)*X/g**2 + B2*F + Z*L*C2
    Bk = -Z*L
    Ck = F
    n = A.rows
    Acl = mp.zeros(2*n, 2*n); Bcl = mp.zeros(2*n, B1.cols); Ccl = mp.zeros(C1.rows, 2*n)
    D12m = M(D12); D21m = M(D21)
    for i in range(n):
        for j in range(n):
            Acl[i,j] = A[i,j]; Acl[n+i,n+j] = Ak[i,j]
    BC = B2*Ck; BkC2 = Bk*C2
    for i in range(n):
        for j in range(n):
            Acl[i,n+j] = BC[i,j]; Acl[n+i,j] = BkC2[i,j]
    BkD21 = Bk*D21m
    for i in range(n):
        for j in range(B1.cols):
            Bcl[i,j] = B1[i,j]; Bcl[n+i,j] = BkD21[i,j]
    D12Ck = D12m*Ck
    for i in range(C1.rows):
        for j in range(n):
            Ccl[i,j] = C1[i,j]; Ccl[i,n+j] = D12Ck[i,j]
    # controllability Gramian: Acl P + P Acl' + Bcl Bcl' = 0
    P = lyap_refined(T(Acl), Bcl*T(Bcl), iters=10)
    J = sum((Ccl*P*T(Ccl))[i,i] for i in range(C1.rows))
    return J

def balanced_start(A, G, Q):
    n = A.shape[0]
    H = np.block([[A, -G], [-Q, -A.T]])
    Hb, (sc, _) = sl.matrix_balance(H, permute=False, separate=True)
    T_, U, sdim = sl.schur(Hb, sort='lhp')
    assert sdim == n, sdim
    U = sc[:, None] * U[:, :n]
    X = np.linalg.solve(U[:n].T, U[n:].T)
    return (X + X.T) / 2

def reference(path, key='plant'):
    d = json.load(open(path))
    p = d[key]
    g = mp.mpf(d['gamma'])
    A, B1, B2, C1, C2 = (M(np.array(p[k])) for k in ('A','B1','B2','C1','C2'))
    D11, D12, D21, D22 = (np.array(p[k]) for k in ('D11','D12','D21','D22'))
    assert np.abs(D11).max() == 0 and np.abs(D22).max() == 0
    assert np.abs(np.array(p['C1']).T @ D12).max() == 0 and np.abs(np.array(p['B1']) @ D21.T).max() == 0
    R1 = M(D12.T @ D12); R2 = M(D21 @ D21.T)
    R1i = R1**-1; R2i = R2**-1
    GX = B2*R1i*T(B2) - B1*T(B1)/g**2
    GY = T(C2)*R2i*C2 - T(C1)*C1/g**2
    QX = T(C1)*C1; QY = B1*T(B1)
    # double starts
    gd = float(g)
    Ad = tonp(A)
    X0 = sl.solve_continuous_are(Ad, np.hstack([tonp(B2), tonp(B1)]), tonp(QX), sl.block_diag(tonp(R1), -gd**2*np.eye(B1.cols)))
    try:
        Y0 = sl.solve_continuous_are(Ad.T, np.hstack([tonp(T(C2)), tonp(T(C1))]), tonp(QY), sl.block_diag(tonp(R2), -gd**2*np.eye(C1.rows)))
    except ValueError:
        Y0 = balanced_start(Ad.T, tonp(GY), tonp(QY))
    X = care_mp(A, GX, QX, M(X0), tag='X')
    Y = care_mp(T(A), GY, QY, M(Y0), tag='Y')
    J = j_of(A, B1, B2, C1, C2, D12, D21, R1i, R2i, g, X, Y)
    reference.last = (A, B1, B2, C1, C2, D12, D21, R1i, R2i, g, X, Y)
    return J, d['J'], X, Y

if __name__ == '__main__':
    for path in sys.argv[1:]:
        for key in ('plant', 'plant_bd'):
            J, Jcode, X, Y = reference(path, key)
            print(f'{path} {key}: gamma = {json.load(open(path))["gamma"]!r} J_ref = {mp.nstr(J, 20)}  J_code = {Jcode!r}  rel(code-ref) = {float((Jcode-J)/J):.3e}', flush=True)
