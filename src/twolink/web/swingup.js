// Energy swing-up of the acrobot and the pendubot with an upright LQR balance (twolink.control.EnergySwingUp),
// law for law. The default gains, weights and the regions of attraction come from the Python package through
// constants.js, which golden.py writes: they are never typed here.
import { Controller } from './controllers.js';
import { Arm, wrapAngle } from './model.js';
import { care, isHurwitz4 } from './riccati.js';
import { armKey, weight } from './lqr.js';
import { SWINGUP } from './constants.js';

/** @typedef {import('./model.js').Vec2} Vec2 */
/** @typedef {import('./model.js').Arm} Arm */

/** system -> index of the active joint. */
export const SWINGUP_SYSTEMS = { acrobot: 1, pendubot: 0 };
/** The upright equilibrium (rad). */
export const Q_UP = [Math.PI / 2, 0.0];

const nonneg = (name, x, allowZero = true) => {
  if (typeof x !== 'number' || !Number.isFinite(x) || x < 0 || (x === 0 && !allowZero)) {
    throw new RangeError(`${name} must be a finite number ${allowZero ? '>= 0' : '> 0'}, got ${x}`);
  }
  return x;
};

/** The region-of-attraction level the Python package estimated for this design, or null when it has none. */
export function knownRho(system, model, Q, R, torqueLimit) {
  const key = armKey(model), q = JSON.stringify(Q);
  for (const r of SWINGUP.rho) {
    if (r.system === system && armKey(new Arm(r.arm)) === key
        && JSON.stringify(r.Q) === q && r.R === R && r.torque_limit === torqueLimit) return r.rho;
  }
  return null;
}

/** Energy-pumping swing-up with an LQR balance at the top (phases 'swing' and 'balance'). */
export class EnergySwingUp extends Controller {
  /**
   * @param {{system?: 'acrobot'|'pendubot', kp?: number, kd?: number, ke?: number, Q?: number[]|number[][], R?: number,
   *          rho?: number, smoothing?: number, fallback?: number, torque_limit?: number, model?: Arm|null}} [opts]
   */
  constructor({ system = 'acrobot', kp = null, kd = null, ke = null, Q = SWINGUP.Q, R = SWINGUP.R, rho = null,
    smoothing = null, fallback = SWINGUP.fallback, torque_limit = SWINGUP.torque_limit, model = null } = {}) {
    super(model);
    if (!(system in SWINGUP_SYSTEMS)) {
      throw new RangeError(`system must be one of ${Object.keys(SWINGUP_SYSTEMS).sort().join(', ')}, got ${system}`);
    }
    this.system = system;
    this.active = SWINGUP_SYSTEMS[system];
    const d = SWINGUP.defaults[system];
    this.kp = nonneg('kp', kp ?? d.kp);
    this.kd = nonneg('kd', kd ?? d.kd);
    this.ke = nonneg('ke', ke ?? d.ke);
    this.Q = weight('Q', Q, 4, false);
    this.R = nonneg('R', R, false);
    this._rhoGiven = rho === null ? null : nonneg('rho', rho, false);
    this.smoothing = nonneg('smoothing', smoothing ?? d.smoothing);
    this.fallback = nonneg('fallback', fallback, false);
    if (this.fallback < 1) throw new RangeError(`fallback must be >= 1, got ${fallback}`);
    this.torque_limit = nonneg('torque_limit', torque_limit, false);
    this.K = this.S = null;
    this.rho = this._rhoGiven;
    this.E_up = null;
    this._for = null;
    this._tau = null;
    this.phase = 'swing';
  }

  /** Design the upright LQR (only the active joint's input) and take its region of attraction; returns {K, S, rho}. */
  design(arm) {
    const model = this._model(arm), key = armKey(model);
    if (this._for === key) return { K: this.K, S: this.S, rho: this.rho };
    const [A, B] = model.linearize(Q_UP);
    const b = B.map((row) => [row[this.active]]);
    const { P, K } = care(A, b, this.Q, [[this.R]]);
    const k = K[0];
    if (!isHurwitz4(A.map((row, i) => row.map((a, j) => a - b[i][0] * k[j])))) {
      throw new RangeError('the upright LQR does not stabilise the linearisation; check Q and R');
    }
    let rho = this._rhoGiven;
    if (rho === null) {
      rho = knownRho(this.system, model, this.Q, this.R, this.torque_limit);
      if (rho === null) {
        throw new RangeError('rho must be given for this arm, Q, R and torque limit: the page knows the Python '
          + "package's estimates (twolink.control.swingup.estimate_rho) for the benchmark arm's defaults only");
      }
    }
    this.K = k; this.S = P; this.rho = rho;
    this.E_up = model.energy(Q_UP, [0, 0])[1];
    this._for = key;
    return { K: this.K, S: this.S, rho };
  }

  /** dx^T S dx at the state (after design). */
  costToGo(q, qd) {
    const dx = [wrapAngle(q[0] - Q_UP[0]), wrapAngle(q[1] - Q_UP[1]), qd[0], qd[1]], S = this.S;
    let v = 0;
    for (let i = 0; i < 4; i++) for (let j = 0; j < 4; j++) v += dx[i] * S[i][j] * dx[j];
    return v;
  }

  /** The saturated upright LQR's torque (N m), 0 on the passive joint. */
  balanceTorque(q, qd) {
    const dx = [wrapAngle(q[0] - Q_UP[0]), wrapAngle(q[1] - Q_UP[1]), qd[0], qd[1]], K = this.K;
    const u = -(dx[0] * K[0] + dx[1] * K[1] + dx[2] * K[2] + dx[3] * K[3]);
    const tau = [0, 0];
    tau[this.active] = Math.min(Math.max(u, -this.torque_limit), this.torque_limit);
    return tau;
  }

  /** Total energy T + V (J) of the model at the state, from the hanging pose. */
  energy(arm, q, qd) {
    const [kin, pot] = this._model(arm).energy(q, qd);
    return kin + pot;
  }

  /** The energy-pumping law's torque (N m), clipped; 0 on the passive joint. */
  swingTorque(arm, q, qd) {
    const model = this._model(arm);
    const [m11, m12, m22] = model.massTerms(q);
    const [c1, c2] = model.coriolis(q, qd);
    const [g1, g2] = model.gravity(q);
    const h1 = c1 + g1, h2 = c2 + g2;
    const [kin, pot] = model.energy(q, qd);
    const Et = kin + pot - this.E_up;
    let u;
    if (this.active === 1) {   // acrobot: joint 1 passive
      const v = -this.kp * wrapAngle(q[1]) - this.kd * qd[1] + this.ke * Et * qd[0];
      u = (m22 - m12 * m12 / m11) * v + h2 - m12 * h1 / m11;
    } else {                   // pendubot: joint 2 passive
      const v = -this.kp * wrapAngle(q[0] - Q_UP[0]) - this.kd * qd[0] - this.ke * Et * qd[0];
      u = (m11 - m12 * m12 / m22) * v + h1 - m12 * h2 / m22;
    }
    const tau = [0, 0];
    tau[this.active] = Math.min(Math.max(u, -this.torque_limit), this.torque_limit);
    return tau;
  }

  reset(arm) {
    this.design(arm);
    this.phase = 'swing';
    this._tau = null;
  }

  torque(arm, t, q, qd, fContact, dt) {
    const { rho } = this.design(arm);
    const v = this.costToGo(q, qd);
    if (this.phase === 'swing' && v < rho) this.phase = 'balance';
    else if (this.phase === 'balance' && v > this.fallback * rho) this.phase = 'swing';
    let tau = this.phase === 'balance' ? this.balanceTorque(q, qd) : this.swingTorque(arm, q, qd);
    if (this.smoothing > 0 && this._tau !== null) {
      const a = dt / (this.smoothing + dt);
      tau = [this._tau[0] + a * (tau[0] - this._tau[0]), this._tau[1] + a * (tau[1] - this._tau[1])];
    }
    this._tau = tau;
    return tau;
  }
}
