// The arm's equations, a port of twolink/_model.py (each term written once, in the same order).
// Conventions as in Python: SI units, radians, q2 relative to link 1, world y up, gravity (0, -g).

/** @typedef {[number, number]} Vec2 */
/** @typedef {[[number, number], [number, number]]} Mat2 */

/**
 * @typedef {object} ArmParams
 * @property {number} l1 link 1 length (m)
 * @property {number} l2 link 2 length (m)
 * @property {number} m1 link 1 mass (kg)
 * @property {number} m2 link 2 mass (kg)
 * @property {number} [lc1] joint 1 to link 1's centre of mass (m), default l1 / 2
 * @property {number} [lc2] joint 2 to link 2's centre of mass (m), default l2 / 2
 * @property {number} [I1] link 1's inertia about its centre of mass (kg m^2), default m1 l1^2 / 12
 * @property {number} [I2] link 2's inertia about its centre of mass (kg m^2), default m2 l2^2 / 12
 * @property {number} [g] gravity (m/s^2), default 9.81
 * @property {number} [b1] viscous friction of joint 1 (N m s/rad), default 0
 * @property {number} [b2] viscous friction of joint 2 (N m s/rad), default 0
 * @property {number} [cf1] Coulomb friction of joint 1 (N m), default 0
 * @property {number} [cf2] Coulomb friction of joint 2 (N m), default 0
 * @property {Vec2} [base] shoulder position (m), default (0, 0)
 */

const TWO_PI = 2.0 * Math.PI;

/** numpy's float remainder (the sign of the divisor), as np.remainder computes it. @param {number} a @param {number} b */
export function pyMod(a, b) {
  let m = a % b;
  if (m !== 0 && (b < 0) !== (m < 0)) m += b;
  return m;
}

/** Angles wrapped to [-pi, pi), as twolink.angles.wrap_angle. @param {number} a */
export function wrapAngle(a) {
  return pyMod(a + Math.PI, TWO_PI) - Math.PI;
}

function check(name, value, lo, hi, unit) {
  if (typeof value !== 'number' || !Number.isFinite(value) || value < lo || value > hi) {
    throw new RangeError(`${name} must be a finite number in [${lo}, ${hi}] ${unit}, got ${value}`);
  }
  return value;
}

/** A planar 2R arm: kinematics and dynamics with the Python Arm's parameters and joint friction. */
export class Arm {
  /** @param {ArmParams} p */
  constructor({ l1, l2, m1, m2, lc1, lc2, I1, I2, g = 9.81, b1 = 0, b2 = 0, cf1 = 0, cf2 = 0, base = [0, 0] }) {
    this.l1 = check('l1', l1, 1e-3, 1e3, 'm');
    this.l2 = check('l2', l2, 1e-3, 1e3, 'm');
    this.m1 = check('m1', m1, 1e-6, 1e6, 'kg');
    this.m2 = check('m2', m2, 1e-6, 1e6, 'kg');
    this.lc1 = lc1 === undefined ? l1 / 2 : check('lc1', lc1, -1e3, 1e3, 'm');
    this.lc2 = lc2 === undefined ? l2 / 2 : check('lc2', lc2, -1e3, 1e3, 'm');
    this.I1 = I1 === undefined ? m1 * l1 ** 2 / 12 : check('I1', I1, 0, 1e12, 'kg m^2');
    this.I2 = I2 === undefined ? m2 * l2 ** 2 / 12 : check('I2', I2, 0, 1e12, 'kg m^2');
    this.g = check('g', g, 0, 1e3, 'm/s^2');
    this.b1 = check('b1', b1, 0, 1e6, 'N m s/rad');
    this.b2 = check('b2', b2, 0, 1e6, 'N m s/rad');
    this.cf1 = check('cf1', cf1, 0, 1e6, 'N m');
    this.cf2 = check('cf2', cf2, 0, 1e6, 'N m');
    this.base = [check('base x', base[0], -1e6, 1e6, 'm'), check('base y', base[1], -1e6, 1e6, 'm')];
    /** @type {Record<string, boolean>} which of lc/I were left to the uniform-rod defaults */
    this.defaulted = { lc1: lc1 === undefined, lc2: lc2 === undefined, I1: I1 === undefined, I2: I2 === undefined };
    // Lumped parameters (docs/theory.md), as _model.lumped.
    this.a = this.I1 + this.I2 + this.m1 * this.lc1 ** 2 + this.m2 * (this.l1 ** 2 + this.lc2 ** 2);
    this.b = this.m2 * this.l1 * this.lc2;
    this.d = this.I2 + this.m2 * this.lc2 ** 2;
    this.g1 = (this.m1 * this.lc1 + this.m2 * this.l1) * this.g;
    this.g2 = this.m2 * this.lc2 * this.g;
    this._bounds = null;
  }

  /** A copy with some parameters changed; defaulted lc/I follow new lengths and masses. @param {Partial<ArmParams>} changes */
  replace(changes) {
    const p = { l1: this.l1, l2: this.l2, m1: this.m1, m2: this.m2, lc1: this.lc1, lc2: this.lc2, I1: this.I1,
      I2: this.I2, g: this.g, b1: this.b1, b2: this.b2, cf1: this.cf1, cf2: this.cf2, base: this.base };
    for (const k of Object.keys(this.defaulted)) if (this.defaulted[k]) p[k] = undefined;
    return new Arm({ ...p, ...changes });
  }

  /** Inner and outer radius of the reachable annulus (m). @returns {Vec2} */
  get reach() { return [Math.abs(this.l1 - this.l2), this.l1 + this.l2]; }

  /** Elbow position (m). @param {Vec2} q @returns {Vec2} */
  elbow(q) {
    return [this.base[0] + this.l1 * Math.cos(q[0]), this.base[1] + this.l1 * Math.sin(q[0])];
  }

  /** End-effector position (m). @param {Vec2} q @returns {Vec2} */
  fk(q) {
    const q12 = q[0] + q[1];
    const ex = this.base[0] + this.l1 * Math.cos(q[0]);
    const ey = this.base[1] + this.l1 * Math.sin(q[0]);
    return [ex + this.l2 * Math.cos(q12), ey + this.l2 * Math.sin(q12)];
  }

  /** Base, elbow and end effector (m). @param {Vec2} q @returns {Vec2[]} */
  jointPositions(q) { return [[this.base[0], this.base[1]], this.elbow(q), this.fk(q)]; }

  /** d ee / d q (m/rad). @param {Vec2} q @returns {Mat2} */
  jacobian(q) {
    const q12 = q[0] + q[1];
    const j01 = -this.l2 * Math.sin(q12);
    const j11 = this.l2 * Math.cos(q12);
    return [[-this.l1 * Math.sin(q[0]) + j01, j01], [this.l1 * Math.cos(q[0]) + j11, j11]];
  }

  /** End-effector velocity J qd (m/s). @param {Vec2} q @param {Vec2} qd @returns {Vec2} */
  eeVelocity(q, qd) {
    const J = this.jacobian(q);
    return [J[0][0] * qd[0] + J[0][1] * qd[1], J[1][0] * qd[0] + J[1][1] * qd[1]];
  }

  /** J^T f: joint torques (N m) of an end-effector force f (N). @param {Vec2} q @param {Vec2} f @returns {Vec2} */
  jtForce(q, f) {
    const J = this.jacobian(q);
    return [J[0][0] * f[0] + J[1][0] * f[1], J[0][1] * f[0] + J[1][1] * f[1]];
  }

  /** (M11, M12, M22) (kg m^2). @param {Vec2} q @returns {[number, number, number]} */
  massTerms(q) {
    const bc = this.b * Math.cos(q[1]);
    return [this.a + 2.0 * bc, this.d + bc, this.d];
  }

  /** M(q) (kg m^2). @param {Vec2} q @returns {Mat2} */
  massMatrix(q) {
    const [m11, m12, m22] = this.massTerms(q);
    return [[m11, m12], [m12, m22]];
  }

  /** C(q, qd) qd (N m). @param {Vec2} q @param {Vec2} qd @returns {Vec2} */
  coriolis(q, qd) {
    const h = this.b * Math.sin(q[1]);
    const w1 = qd[0], w2 = qd[1];
    return [-h * (2.0 * w1 * w2 + w2 * w2), h * w1 * w1];
  }

  /** G(q) (N m). @param {Vec2} q @returns {Vec2} */
  gravity(q) {
    const c12 = this.g2 * Math.cos(q[0] + q[1]);
    return [this.g1 * Math.cos(q[0]) + c12, c12];
  }

  /** Joint friction F_i = b_i qd_i + cf_i atan(100 qd_i) (N m). @param {Vec2} qd @returns {Vec2} */
  friction(qd) {
    return [this.b1 * qd[0] + this.cf1 * Math.atan(100.0 * qd[0]), this.b2 * qd[1] + this.cf2 * Math.atan(100.0 * qd[1])];
  }

  get hasFriction() { return this.b1 !== 0 || this.b2 !== 0 || this.cf1 !== 0 || this.cf2 !== 0; }

  /** M qdd + C qd + G + F - J^T fExt (N m). @param {Vec2} q @param {Vec2} qd @param {Vec2} qdd @param {Vec2} [fExt] @returns {Vec2} */
  inverseDynamics(q, qd, qdd, fExt) {
    const [m11, m12, m22] = this.massTerms(q);
    const [c1, c2] = this.coriolis(q, qd);
    const [g1, g2] = this.gravity(q);
    let t1 = m11 * qdd[0] + m12 * qdd[1] + c1 + g1;
    let t2 = m12 * qdd[0] + m22 * qdd[1] + c2 + g2;
    if (this.hasFriction) {
      const F = this.friction(qd);
      t1 += F[0]; t2 += F[1];
    }
    if (fExt) {
      const jtf = this.jtForce(q, fExt);
      t1 -= jtf[0]; t2 -= jtf[1];
    }
    return [t1, t2];
  }

  /** qdd (rad/s^2) solving M qdd = tau + J^T fExt - C qd - G - F, closed form. @param {Vec2} q @param {Vec2} qd @param {Vec2} tau @param {Vec2|null} [fExt] @returns {Vec2} */
  forwardDynamics(q, qd, tau, fExt) {
    const [m11, m12, m22] = this.massTerms(q);
    const [c1, c2] = this.coriolis(q, qd);
    const [g1, g2] = this.gravity(q);
    let r1 = tau[0] - c1 - g1;
    let r2 = tau[1] - c2 - g2;
    if (this.hasFriction) {
      const F = this.friction(qd);
      r1 -= F[0]; r2 -= F[1];
    }
    if (fExt) {
      const jtf = this.jtForce(q, fExt);
      r1 = r1 + jtf[0];
      r2 = r2 + jtf[1];
    }
    const det = m11 * m22 - m12 * m12;
    return [(m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det];
  }

  /** Kinetic and potential energy (J); potential from the pose hanging straight down. @param {Vec2} q @param {Vec2} qd @returns {[number, number]} */
  energy(q, qd) {
    const [m11, m12, m22] = this.massTerms(q);
    const w1 = qd[0], w2 = qd[1];
    const kinetic = 0.5 * (m11 * w1 * w1 + 2.0 * m12 * w1 * w2 + m22 * w2 * w2);
    const potential = this.g1 * (Math.sin(q[0]) + 1.0) + this.g2 * (Math.sin(q[0] + q[1]) + 1.0);
    return [kinetic, potential];
  }

  /** dF_i/dqd_i = b_i + 100 cf_i / (1 + (100 qd_i)^2) (N m s/rad). @param {Vec2} qd @returns {Vec2} */
  frictionSlopes(qd) {
    const w1 = 100.0 * qd[0], w2 = 100.0 * qd[1];
    return [this.b1 + 100.0 * this.cf1 / (1.0 + w1 * w1), this.b2 + 100.0 * this.cf2 / (1.0 + w2 * w2)];
  }

  /**
   * The dynamics linearised at (q, qd, tau): A = d xdot/d x (4x4) and B = d xdot/d tau (4x2), x = (q1, q2, qd1, qd2),
   * closed form as _model.linearize. tau defaults to the torque that holds the point (inverseDynamics(q, qd, 0)).
   * @param {Vec2} q @param {Vec2} [qd] @param {Vec2} [tau] @returns {[number[][], number[][]]}
   */
  linearize(q, qd = [0, 0], tau = null) {
    if (tau === null) tau = this.inverseDynamics(q, qd, [0, 0]);
    const [m11, m12, m22] = this.massTerms(q);
    const det = m11 * m22 - m12 * m12;
    const i11 = m22 / det, i12 = -m12 / det, i22 = m11 / det;
    const [c1, c2] = this.coriolis(q, qd);
    const [g1, g2] = this.gravity(q);
    let r1 = tau[0] - c1 - g1, r2 = tau[1] - c2 - g2;
    if (this.hasFriction) {
      const F = this.friction(qd);
      r1 -= F[0]; r2 -= F[1];
    }
    const a1 = i11 * r1 + i12 * r2, a2 = i12 * r1 + i22 * r2;
    const w1 = qd[0], w2 = qd[1];
    const h = this.b * Math.sin(q[1]), hc = this.b * Math.cos(q[1]);
    const gs1 = this.g1 * Math.sin(q[0]);
    const gs12 = this.g2 * Math.sin(q[0] + q[1]);
    const rq1 = [-gs1 - gs12, -gs12];
    const rq2 = [-h * (2.0 * a1 + a2) - hc * (2.0 * w1 * w2 + w2 * w2) - gs12, -h * a1 + hc * w1 * w1 - gs12];
    const rw1 = [-2.0 * h * w2, 2.0 * h * w1];
    const rw2 = [-2.0 * h * (w1 + w2), 0.0];
    if (this.hasFriction) {
      const [k1, k2] = this.frictionSlopes(qd);
      rw1[0] += k1; rw2[1] += k2;
    }
    const A = [[0, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0], [0, 0, 0, 0]];
    [rq1, rq2, rw1, rw2].forEach(([s1, s2], k) => {
      A[2][k] = -(i11 * s1 + i12 * s2);
      A[3][k] = -(i12 * s1 + i22 * s2);
    });
    const B = [[0, 0], [0, 0], [i11, i12], [i12, i22]];
    return [A, B];
  }

  /** Largest eigenvalues of M^-1 (1/(kg m^2)) and of J M^-1 J^T (1/kg) over q2, as _model.mass_bounds. @returns {Vec2} */
  massBounds() {
    if (this._bounds) return this._bounds;
    let invJ = 0, invC = 0;
    for (let i = 0; i <= 720; i++) {
      const q = [0, -Math.PI + (2 * Math.PI * i) / 720];
      const [m11, m12, m22] = this.massTerms(q);
      const tr = m11 + m22, det = m11 * m22 - m12 * m12;
      const lamMin = 0.5 * (tr - Math.sqrt(Math.max(tr * tr - 4.0 * det, 0.0)));
      invJ = Math.max(invJ, 1.0 / lamMin);
      const J = this.jacobian(q);
      // W = J M^-1 J^T, then its largest eigenvalue (closed form, symmetric 2x2).
      const X = [[0, 0], [0, 0]];
      for (let j = 0; j < 2; j++) {
        const b1 = J[j][0], b2 = J[j][1];
        X[0][j] = (m22 * b1 - m12 * b2) / det;
        X[1][j] = (m11 * b2 - m12 * b1) / det;
      }
      const w00 = J[0][0] * X[0][0] + J[0][1] * X[1][0];
      const w11 = J[1][0] * X[0][1] + J[1][1] * X[1][1];
      const w01 = 0.5 * (J[0][0] * X[0][1] + J[0][1] * X[1][1] + J[1][0] * X[0][0] + J[1][1] * X[1][0]);
      const mean = 0.5 * (w00 + w11), dev = Math.hypot(0.5 * (w00 - w11), w01);
      invC = Math.max(invC, mean + dev);
    }
    this._bounds = [invJ, invC];
    return this._bounds;
  }

  /**
   * Joint angles putting the end effector at p (closed form); throws RangeError out of reach.
   * @param {Vec2} p target (m) @param {'down'|'up'} [elbow] 'down': sin q2 >= 0 @returns {Vec2}
   */
  ik(p, elbow = 'down') {
    if (elbow !== 'down' && elbow !== 'up') throw new RangeError(`elbow must be 'down' or 'up', got ${elbow}`);
    const t = this._elbowTerms(p);
    return this._ikFrom(t.c2, elbow === 'up' ? -t.s2 : t.s2, t.k1, t.dx, t.dy);
  }

  /** The IK branch nearest qRef, unwrapped next to it. @param {Vec2} p @param {Vec2} qRef @returns {Vec2} */
  ikNear(p, qRef) {
    const t = this._elbowTerms(p);
    return nearestBranch([this._ikFrom(t.c2, t.s2, t.k1, t.dx, t.dy), this._ikFrom(t.c2, -t.s2, t.k1, t.dx, t.dy)], qRef);
  }

  _elbowTerms(p) {
    const dx = p[0] - this.base[0], dy = p[1] - this.base[1];
    const [lo, hi] = this.reach;
    const r = Math.hypot(dx, dy);
    const tol = 1e-9 * hi;
    if (!(r <= hi + tol && r >= lo - tol)) {
      throw new RangeError(`point (${p[0]}, ${p[1]}) is out of reach: its distance ${r} m from the base is outside `
        + `the reachable annulus [|l1-l2|, l1+l2] = [${lo}, ${hi}] m`);
    }
    const [c2, s2, k1] = ikTerms(this.l1, this.l2, r);
    return { c2, s2, k1, dx, dy };
  }

  _ikFrom(c2, s2, k1, dx, dy) {
    return [Math.atan2(dy, dx) - Math.atan2(this.l2 * s2, k1), Math.atan2(s2, c2)];
  }

  /** The reachable point closest to p (m): p itself, or its projection onto the annulus. @param {Vec2} p @returns {Vec2} */
  closestReachable(p) {
    const dx = p[0] - this.base[0], dy = p[1] - this.base[1];
    const [lo, hi] = this.reach;
    const r = Math.hypot(dx, dy);
    if (r <= hi && r >= lo) return [p[0], p[1]];
    if (r === 0) return [this.base[0] + lo, this.base[1]];
    // R times the unit direction, formed as twolink.workspace's _unit forms it (so that a point projected onto
    // the outer circle rounds the same way, and its IK gives q2 = 0 there as in Python, not sqrt(eps)).
    const m = Math.max(Math.abs(dx), Math.abs(dy)), a = dx / m, b = dy / m, h = Math.hypot(a, b);
    const R = r > hi ? hi : lo;
    return [this.base[0] + R * (a / h), this.base[1] + R * (b / h)];
  }
}

/** (1 + cos q2, 1 - cos q2) for a tip at distance r, from factored differences of squares (not clipped). */
export function elbowCosines(l1, l2, r) {
  const lo = Math.abs(l1 - l2), hi = l1 + l2, two = 2.0 * l1 * l2;
  return [(r - lo) * (r + lo) / two, (hi - r) * (hi + r) / two];
}

/** (cos q2, |sin q2|, l1 + l2 cos q2) for a tip at distance r, clamped onto the annulus. */
export function ikTerms(l1, l2, r) {
  let [a, b] = elbowCosines(l1, l2, r);
  a = Math.min(Math.max(a, 0.0), 2.0);
  b = Math.min(Math.max(b, 0.0), 2.0);
  return [Math.min(Math.max(0.5 * (a - b), -1.0), 1.0), Math.sqrt(a * b), (l1 - l2) + l2 * a];
}

/** The candidate nearest qRef, each joint unwrapped to within half a turn of it (first wins ties). */
export function nearestBranch(branches, qRef) {
  let best = null, bestCost = Infinity;
  for (const q of branches) {
    const d0 = wrapAngle(q[0] - qRef[0]), d1 = wrapAngle(q[1] - qRef[1]);
    const cost = d0 * d0 + d1 * d1;
    if (best === null || cost < bestCost) {
      best = [qRef[0] + d0, qRef[1] + d1];
      bestCost = cost;
    }
  }
  return best;
}
