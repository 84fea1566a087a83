// Linear-quadratic regulation about a rest point (twolink.control.LQR), from the arm's analytic linearisation.
// The gain is solved here (riccati.js), not handed over from Python: the page changes the arm live, and the
// golden vectors hold this solution to scipy's.
import { Controller } from './controllers.js';
import { wrapAngle } from './model.js';
import { care, isHurwitz4, matmul, add } from './riccati.js';

/** @typedef {import('./model.js').Vec2} Vec2 */
/** @typedef {import('./model.js').Arm} Arm */

/** A symmetric (semi-)definite n x n weight from an n x n matrix or its n diagonal entries (as lqr._weight). */
export function weight(name, value, n, definite) {
  const need = `${definite ? 'a symmetric positive definite' : 'a symmetric positive semi-definite'} ${n}x${n} matrix `
    + `(or ${n} diagonal entries ${definite ? '> 0' : '>= 0'})`;
  let W;
  if (Array.isArray(value) && value.length === n && value.every((x) => typeof x === 'number')) {
    W = value.map((x, i) => value.map((_, j) => (i === j ? x : 0)));
  } else if (Array.isArray(value) && value.length === n && value.every((r) => Array.isArray(r) && r.length === n)) {
    W = value.map((r) => r.map(Number));
  } else {
    throw new RangeError(`${name} must be ${need}, got ${JSON.stringify(value)}`);
  }
  if (!W.flat().every(Number.isFinite)) throw new RangeError(`${name} must be ${need} with finite entries, got ${JSON.stringify(W)}`);
  const s = Math.max(0, ...W.flat().map(Math.abs));
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < n; j++) {
      if (Math.abs(W[i][j] - W[j][i]) > 1e-12 * s) throw new RangeError(`${name} must be ${need}; it is not symmetric: ${JSON.stringify(W)}`);
    }
  }
  W = W.map((r, i) => r.map((w, j) => 0.5 * (w + W[j][i])));
  // Definiteness by Cholesky with a tolerance (semi-definite: pivots >= -tol).
  const L = W.map((r) => r.map(() => 0));
  for (let j = 0; j < n; j++) {
    let d = W[j][j];
    for (let k = 0; k < j; k++) d -= L[j][k] * L[j][k];
    if (definite ? !(d > 0) : d < -1e-12 * s) throw new RangeError(`${name} must be ${need}, got ${JSON.stringify(W)}`);
    L[j][j] = Math.sqrt(Math.max(d, 0));
    for (let i = j + 1; i < n; i++) {
      let v = W[i][j];
      for (let k = 0; k < j; k++) v -= L[i][k] * L[j][k];
      L[i][j] = L[j][j] > 0 ? v / L[j][j] : 0;
    }
  }
  return W;
}

/** A stable parameter key of an arm: a design is redone when it changes (as Python compares arm.params). */
export function armKey(arm) {
  return [arm.l1, arm.l2, arm.m1, arm.m2, arm.lc1, arm.lc2, arm.I1, arm.I2, arm.g, arm.b1, arm.b2, arm.cf1, arm.cf2,
    arm.base[0], arm.base[1]].join(',');
}

/**
 * LQR about (q_goal, 0): tau = G(q_goal) - K (wrap(q - q_goal), qd), K = R^-1 B^T P for the linearisation there.
 */
export class LQR extends Controller {
  /** @param {{q_goal: Vec2, Q: number[]|number[][], R: number[]|number[][], model?: Arm|null}} opts */
  constructor({ q_goal, Q, R, model = null }) {
    super(model);
    if (!Array.isArray(q_goal) || q_goal.length !== 2 || !q_goal.every(Number.isFinite)) {
      throw new RangeError(`q_goal must be a finite pair of joint angles (rad), got ${JSON.stringify(q_goal)}`);
    }
    this.q_goal = [q_goal[0], q_goal[1]];
    this.Q = weight('Q', Q, 4, false);
    this.R = weight('R', R, 2, true);
    this.K = this.P = this.A = this.B = this.tau_hold = null;
    this._for = null;
    this.phase = 'hold';
  }

  /** Design the gain for arm (or the model) and return it, 2x4. */
  design(arm) {
    const model = this._model(arm), key = armKey(model);
    if (this._for === key) return this.K;
    const [A, B] = model.linearize(this.q_goal);
    let P, K;
    try {
      ({ P, K } = care(A, B, this.Q, this.R));
    } catch (e) {
      throw new RangeError(`no LQR gain for Q=${JSON.stringify(this.Q)} at q_goal=${JSON.stringify(this.q_goal)}: ${e.message}`);
    }
    if (!isHurwitz4(add(A, matmul(B, K), -1)) || !K.flat().every(Number.isFinite)) {
      throw new RangeError(`no stabilising LQR gain for Q=${JSON.stringify(this.Q)} at q_goal=${JSON.stringify(this.q_goal)}: `
        + 'Q must weigh every mode of the arm there that does not decay by itself');
    }
    Object.assign(this, { A, B, P, K });
    this.tau_hold = model.gravity(this.q_goal);
    this._for = key;
    return K;
  }

  reset(arm) { this.design(arm); }

  torque(arm, t, q, qd) {
    const K = this.design(arm);
    const d0 = wrapAngle(q[0] - this.q_goal[0]), d1 = wrapAngle(q[1] - this.q_goal[1]);
    return [0, 1].map((i) => this.tau_hold[i] - (d0 * K[i][0] + d1 * K[i][1]) - (qd[0] * K[i][2] + qd[1] * K[i][3]));
  }
}
