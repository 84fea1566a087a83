// Quintic point-to-point plans (a port of twolink.trajectory.quintic and Polynomial.eval).

/** @typedef {import('./model.js').Vec2} Vec2 */

const vec = (x) => (typeof x === 'number' ? [x, x] : x);

/** A quintic in normalised time s = (t - t0) / T with Horner evaluation, holding its end after t0 + T. */
export class Quintic {
  /**
   * @param {Vec2} start @param {Vec2} goal @param {number} tf duration (s) > 0 @param {number} [t0] start time (s)
   * @param {Vec2|number} [v0] start velocity (per s) @param {Vec2|number} [a0] start acceleration (per s^2)
   */
  constructor(start, goal, tf, t0 = 0.0, v0 = 0.0, a0 = 0.0) {
    if (!(tf > 0) || !Number.isFinite(tf)) throw new RangeError(`tf must be a finite duration > 0 s, got ${tf}`);
    const T = tf, V0 = vec(v0), A0 = vec(a0);
    this.t0 = t0;
    this.duration = T;
    /** @type {number[][]} coefficients c0..c5 per coordinate: coeffs[k] = [cx, cy] */
    this.coeffs = [];
    const c = [[], [], [], [], [], []];
    for (let j = 0; j < 2; j++) {
      const v = V0[j] * T, a = A0[j] * T * T, vf = 0.0 * T, af = 0.0 * T * T;
      const h = goal[j] - start[j];
      c[0][j] = start[j];
      c[1][j] = v;
      c[2][j] = a / 2.0;
      c[3][j] = 10.0 * h - 6.0 * v - 4.0 * vf - (3.0 * a - af) / 2.0;
      c[4][j] = -15.0 * h + 8.0 * v + 7.0 * vf + (3.0 * a - 2.0 * af) / 2.0;
      c[5][j] = 6.0 * h - 3.0 * v - 3.0 * vf - (a - af) / 2.0;
    }
    this.coeffs = c;
    this.end = [0, 1].map((j) => c.reduce((s, ck) => s + ck[j], 0));
    this.endRate = [0, 1].map((j) => c.reduce((s, ck, i) => s + ck[j] * i, 0));
  }

  get tEnd() { return this.t0 + this.duration; }

  /** Position, velocity and acceleration at absolute time t (s). @param {number} t @returns {[Vec2, Vec2, Vec2]} */
  eval(t) {
    const T = this.duration;
    const sRaw = (t - this.t0) / T;
    const s = Math.min(Math.max(sRaw, 0.0), 1.0);
    const c = this.coeffs, n = c.length;
    const pos = [c[n - 1][0], c[n - 1][1]], vel = [0, 0], acc = [0, 0];
    for (let k = n - 2; k >= 0; k--) {
      for (let j = 0; j < 2; j++) {
        acc[j] = acc[j] * s + 2.0 * vel[j];
        vel[j] = vel[j] * s + pos[j];
        pos[j] = pos[j] * s + c[k][j];
      }
    }
    for (let j = 0; j < 2; j++) { vel[j] = vel[j] / T; acc[j] = acc[j] / (T * T); }
    if (sRaw > 1.0) {
      const extra = t - this.tEnd;
      for (let j = 0; j < 2; j++) {
        const vend = this.endRate[j] / T;
        pos[j] = this.end[j] + vend * extra;
        vel[j] = vend;
        acc[j] = 0.0;
      }
    }
    return [pos, vel, acc];
  }
}

/** quintic(start, goal, tf, t0, v0, a0): the rest-to-rest minimum-jerk plan by default. */
export function quintic(start, goal, tf, t0 = 0.0, v0 = 0.0, a0 = 0.0) {
  return new Quintic(start, goal, tf, t0, v0, a0);
}
