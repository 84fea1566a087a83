// What the arm can touch: wall segments with a unilateral penalty contact (a port of twolink/env.py).

/** @typedef {import('./model.js').Vec2} Vec2 */

/** Regularisation of Coulomb friction (m/s). */
export const V_EPS = 1e-2;

/** A straight wall segment the end effector can push against. */
export class Wall {
  /**
   * @param {Vec2} a end point (m)
   * @param {Vec2} b end point (m), distinct from a
   * @param {{stiffness?: number, damping?: number, friction?: number, thickness?: number}} [opts]
   *   stiffness (N/m) > 0, damping (N s/m) >= 0, friction coefficient >= 0, slab depth (m) > 0
   */
  constructor(a, b, { stiffness = 2e4, damping = 50.0, friction = 0.0, thickness = 0.05 } = {}) {
    const length = Math.hypot(b[0] - a[0], b[1] - a[1]);
    if (!(length >= 1e-9)) throw new RangeError(`wall must have a nonzero length: its end points A = ${a} and B = ${b} coincide`);
    if (!(stiffness > 0)) throw new RangeError(`wall stiffness must be > 0 N/m, got ${stiffness}`);
    if (!(damping >= 0)) throw new RangeError(`wall damping must be >= 0 N s/m, got ${damping}`);
    if (!(friction >= 0)) throw new RangeError(`wall friction must be >= 0, got ${friction}`);
    if (!(thickness > 0)) throw new RangeError(`wall thickness must be > 0 m, got ${thickness}`);
    this.a = [a[0], a[1]];
    this.b = [b[0], b[1]];
    this.stiffness = stiffness;
    this.damping = damping;
    this.friction = friction;
    this.thickness = thickness;
    this.length = length;
    /** @type {Vec2} unit vector from a to b */
    this.tangent = [(b[0] - a[0]) / length, (b[1] - a[1]) / length];
  }

  /** Unit normal pointing away from base, into the wall. @param {Vec2} base @returns {Vec2} */
  normal(base) {
    const u = this.tangent;
    let n = [u[1], -u[0]];
    const side = (base[0] - this.a[0]) * n[0] + (base[1] - this.a[1]) * n[1];
    if (Math.abs(side) < 1e-9) {
      throw new RangeError(`the arm's base (${base}) lies on the line of the wall; move the wall off the base`);
    }
    if (side > 0) n = [-n[0], -n[1]];
    return n;
  }

  /** The point of the segment closest to p. @param {Vec2} p @returns {Vec2} */
  project(p) {
    const u = this.tangent;
    const s = Math.min(Math.max((p[0] - this.a[0]) * u[0] + (p[1] - this.a[1]) * u[1], 0.0), this.length);
    return [this.a[0] + s * u[0], this.a[1] + s * u[1]];
  }

  /** Force (N) the wall applies to a point at p moving with v; n its normal from normal(base). */
  forceOn(n, p, v) {
    const u = this.tangent;
    const rx = p[0] - this.a[0], ry = p[1] - this.a[1];
    const s = rx * u[0] + ry * u[1];
    const d = rx * n[0] + ry * n[1];
    if (!(s >= 0.0 && s <= this.length && d > 0.0 && d < this.thickness)) return [0, 0];
    const vn = v[0] * n[0] + v[1] * n[1];
    const fn = Math.max(0.0, this.stiffness * d + this.damping * vn);
    let f = [-fn * n[0], -fn * n[1]];
    if (this.friction > 0.0) {
      const vt = v[0] * u[0] + v[1] * u[1];
      const ft = -this.friction * fn * vt / Math.sqrt(vt * vt + V_EPS * V_EPS);
      f = [f[0] + ft * u[0], f[1] + ft * u[1]];
    }
    return f;
  }
}

/** What the arm can touch: a list of walls. */
export class Env {
  /** @param {{walls?: (Wall|[Vec2, Vec2])[]}} [opts] */
  constructor({ walls = [] } = {}) {
    this.walls = walls.map((w) => (w instanceof Wall ? w : new Wall(w[0], w[1])));
  }

  /**
   * Total force (N) the walls apply to the end effector, or null without walls.
   * @param {import('./model.js').Arm} arm @param {Vec2} q @param {Vec2} qd @returns {Vec2|null}
   */
  contactForce(arm, q, qd) {
    if (this.walls.length === 0) return null;
    const ee = arm.fk(q), v = arm.eeVelocity(q, qd);
    let f = null;
    for (const w of this.walls) {
      const fw = w.forceOn(w.normal(arm.base), ee, v);
      f = f === null ? fw : [f[0] + fw[0], f[1] + fw[1]];
    }
    return f;
  }

  /** Squared contact frequency and damping-rate bounds for the stiffness guard. @returns {[number, number]} */
  rates(arm) {
    const invM = arm.massBounds()[1];
    let k = 0, c = 0;
    for (const w of this.walls) { k += w.stiffness; c += w.damping; }
    return [k * invM, c * invM];
  }

  get friction() { return this.walls.reduce((s, w) => s + w.friction, 0); }
}

/** contactForce of env, or null for no env. */
export function contactForce(arm, env, q, qd) {
  return env ? env.contactForce(arm, q, qd) : null;
}
