// Small dense linear algebra and the continuous algebraic Riccati equation, for the LQR designs.
// Matrices are arrays of rows. Sizes here are at most 8 x 8 (16 x 16 for the Lyapunov step).
//
// The Riccati solution P of A^T P + P A - P B R^-1 B^T P + Q = 0 is found as scipy's
// solve_continuous_are finds it, from the stable invariant subspace of the Hamiltonian
// H = [[A, -B R^-1 B^T], [-Q, -A^T]], here through the matrix sign function (Newton's iteration with
// determinant scaling), then polished by Newton-Kleinman steps (each a Lyapunov equation) to the
// last digits: the golden vectors hold the gain to 1e-10 of scipy's.

/** @typedef {number[][]} Mat */

export const zeros = (n, m) => Array.from({ length: n }, () => new Array(m).fill(0));
export const eye = (n) => { const I = zeros(n, n); for (let i = 0; i < n; i++) I[i][i] = 1; return I; };
export const transpose = (A) => A[0].map((_, j) => A.map((row) => row[j]));
export const matmul = (A, B) => A.map((row) => B[0].map((_, j) => row.reduce((s, a, k) => s + a * B[k][j], 0)));
export const add = (A, B, s = 1) => A.map((row, i) => row.map((a, j) => a + s * B[i][j]));
export const scale = (A, s) => A.map((row) => row.map((a) => a * s));

/** X with A X = B (A square, B a matrix), Gaussian elimination with partial pivoting; throws when singular. */
export function solve(A, B) {
  const n = A.length, m = B[0].length;
  const M = A.map((row, i) => [...row, ...B[i]]);
  for (let c = 0; c < n; c++) {
    let p = c;
    for (let r = c + 1; r < n; r++) if (Math.abs(M[r][c]) > Math.abs(M[p][c])) p = r;
    if (!(Math.abs(M[p][c]) > 0)) throw new RangeError('singular matrix');
    [M[c], M[p]] = [M[p], M[c]];
    for (let r = c + 1; r < n; r++) {
      const f = M[r][c] / M[c][c];
      if (f !== 0) for (let k = c; k < n + m; k++) M[r][k] -= f * M[c][k];
    }
  }
  const X = zeros(n, m);
  for (let r = n - 1; r >= 0; r--) {
    for (let j = 0; j < m; j++) {
      let s = M[r][n + j];
      for (let k = r + 1; k < n; k++) s -= M[r][k] * X[k][j];
      X[r][j] = s / M[r][r];
    }
  }
  return X;
}

/** log |det A| by the same elimination. */
function logAbsDet(A) {
  const n = A.length, M = A.map((r) => [...r]);
  let s = 0;
  for (let c = 0; c < n; c++) {
    let p = c;
    for (let r = c + 1; r < n; r++) if (Math.abs(M[r][c]) > Math.abs(M[p][c])) p = r;
    [M[c], M[p]] = [M[p], M[c]];
    s += Math.log(Math.abs(M[c][c]));
    for (let r = c + 1; r < n; r++) {
      const f = M[r][c] / M[c][c];
      for (let k = c; k < n; k++) M[r][k] -= f * M[c][k];
    }
  }
  return s;
}

const symmetrize = (P) => P.map((row, i) => row.map((p, j) => 0.5 * (p + P[j][i])));
const maxAbs = (A) => Math.max(...A.flat().map(Math.abs));

/** X with F^T X + X F = -C (C symmetric), through the Kronecker form (n^2 unknowns). */
export function lyapunov(F, C) {
  const n = F.length, N = n * n;
  const L = zeros(N, N), rhs = zeros(N, 1);
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < n; j++) {
      const row = i * n + j;
      rhs[row][0] = -C[i][j];
      // (F^T X)_ij = sum_k F_ki X_kj ; (X F)_ij = sum_k X_ik F_kj
      for (let k = 0; k < n; k++) {
        L[row][k * n + j] += F[k][i];
        L[row][i * n + k] += F[k][j];
      }
    }
  }
  const x = solve(L, rhs);
  return symmetrize(Array.from({ length: n }, (_, i) => Array.from({ length: n }, (_, j) => x[i * n + j][0])));
}

/**
 * The stabilising solution P of the continuous algebraic Riccati equation, and K = R^-1 B^T P.
 * @param {Mat} A n x n @param {Mat} B n x m @param {Mat} Q n x n (symmetric >= 0) @param {Mat} R m x m (symmetric > 0)
 * @returns {{P: Mat, K: Mat}}
 */
export function care(A, B, Q, R) {
  const n = A.length;
  const G = matmul(B, solve(R, transpose(B)));
  const At = transpose(A);
  let Z = zeros(2 * n, 2 * n);
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < n; j++) {
      Z[i][j] = A[i][j]; Z[i][n + j] = -G[i][j]; Z[n + i][j] = -Q[i][j]; Z[n + i][n + j] = -At[i][j];
    }
  }
  for (let it = 0; it < 100; it++) {
    const c = Math.exp(-logAbsDet(Z) / (2 * n));   // |det(c Z)| = 1
    const Zi = solve(Z, eye(2 * n));
    const next = add(scale(Z, 0.5 * c), scale(Zi, 0.5 / c));
    const change = maxAbs(add(next, Z, -1)) / Math.max(maxAbs(next), 1e-300);
    Z = next;
    if (change < 1e-13) break;
  }
  // The stable subspace [I; P] is the null space of sign(H) + I: [W12; W22 + I] P = -[W11 + I; W21].
  const Mls = zeros(2 * n, n), Rls = zeros(2 * n, n);
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < n; j++) {
      Mls[i][j] = Z[i][n + j];
      Mls[n + i][j] = Z[n + i][n + j] + (i === j ? 1 : 0);
      Rls[i][j] = -(Z[i][j] + (i === j ? 1 : 0));
      Rls[n + i][j] = -Z[n + i][j];
    }
  }
  const Mt = transpose(Mls);
  let P = symmetrize(solve(matmul(Mt, Mls), matmul(Mt, Rls)));
  // Newton-Kleinman: P <- the Lyapunov solution for the closed loop of K = R^-1 B^T P.
  const Bt = transpose(B);
  let K = solve(R, matmul(Bt, P));
  for (let it = 0; it < 6; it++) {
    const F = add(A, matmul(B, K), -1);
    const C = add(Q, matmul(transpose(K), matmul(R, K)));
    const Pn = lyapunov(F, C);
    const change = maxAbs(add(Pn, P, -1)) / Math.max(maxAbs(Pn), 1e-300);
    P = Pn;
    K = solve(R, matmul(Bt, P));
    if (change < 1e-15) break;
  }
  return { P, K };
}

/** Eigenvalues' real parts of a 4x4 closed loop are all < 0? (Routh-Hurwitz on its characteristic polynomial.) */
export function isHurwitz4(F) {
  // Characteristic polynomial s^4 + c1 s^3 + c2 s^2 + c3 s + c4 from the traces of powers (Newton's identities).
  const F2 = matmul(F, F), F3 = matmul(F2, F), F4 = matmul(F3, F);
  const tr = (M) => M.reduce((s, row, i) => s + row[i], 0);
  const p1 = tr(F), p2 = tr(F2), p3 = tr(F3), p4 = tr(F4);
  const c1 = -p1;
  const c2 = -(c1 * p1 + p2) / 2;
  const c3 = -(c2 * p1 + c1 * p2 + p3) / 3;
  const c4 = -(c3 * p1 + c2 * p2 + c1 * p3 + p4) / 4;
  return c1 > 0 && c2 > 0 && c3 > 0 && c4 > 0 && c1 * c2 - c3 > 0 && (c1 * c2 - c3) * c3 - c1 * c1 * c4 > 0;
}
