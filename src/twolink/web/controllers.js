// The controllers of twolink.control, law for law and with the Python option names (camelCase is not used
// for options, so that a Python call reads the same here: new ComputedTorque({target, tf, kp})).
// Each has reset(arm, t, q, qd) and torque(arm, t, q, qd, fContact, dt) -> tau (N m), and a phase.
import { quintic } from './trajectory.js';
import { Wall } from './env.js';

/** @typedef {import('./model.js').Vec2} Vec2 */
/** @typedef {import('./model.js').Arm} Arm */

const vec = (x) => (typeof x === 'number' ? [x, x] : [x[0], x[1]]);
const gain = (name, x, allowZero = true) => {
  const v = vec(x);
  for (const g of v) {
    if (!Number.isFinite(g) || g < 0 || (!allowZero && g === 0)) {
      throw new RangeError(`${name} must be finite and ${allowZero ? '>= 0' : '> 0'}, got ${x}`);
    }
  }
  return v;
};
const positive = (name, x) => {
  if (!Number.isFinite(x) || !(x > 0)) throw new RangeError(`${name} must be a finite number > 0, got ${x}`);
  return x;
};
const nonneg = (name, x) => {
  if (!Number.isFinite(x) || !(x >= 0)) throw new RangeError(`${name} must be a finite number >= 0, got ${x}`);
  return x;
};
/** A Cartesian gain: a scalar k -> k I, or a symmetric 2x2 matrix. */
const cartesian = (name, x) => {
  if (typeof x === 'number') return [[nonneg(name, x), 0], [0, x]];
  if (x[0][1] !== x[1][0]) throw new RangeError(`${name} as a 2x2 matrix must be symmetric, got ${JSON.stringify(x)}`);
  return [[x[0][0], x[0][1]], [x[1][0], x[1][1]]];
};
const mul = (K, v) => [K[0][0] * v[0] + K[0][1] * v[1], K[1][0] * v[0] + K[1][1] * v[1]];

/** The reachable point closest to target and the IK branch nearest qRef (twolink.control.base.goal_from_target). */
export function goalFromTarget(model, target, qRef) {
  const reached = model.closestReachable(target);
  return [reached, model.ikNear(reached, qRef)];
}

/** Base class: the interface the simulator drives. */
export class Controller {
  /** @param {Arm|null} [model] the controller's model of the arm (default: the simulated arm) */
  constructor(model = null) {
    this.model = model;
    /** @type {string} */
    this.phase = 'run';
  }

  _model(arm) { return this.model ?? arm; }

  /** Start at time t (s) from (q, qd). */
  reset(arm, t, q, qd) {}  // eslint-disable-line no-unused-vars

  /** Motor torque (N m). @returns {Vec2} */
  torque(arm, t, q, qd, fContact, dt) { throw new Error('not implemented'); }  // eslint-disable-line no-unused-vars
}

/**
 * Computed torque along a quintic to a Cartesian target (or a joint goal):
 * tau = M (qdd_d + kd (qd_d - qd) + kp (q_d - q) + ki int e) + C qd + G.
 */
export class ComputedTorque extends Controller {
  /**
   * @param {{target?: Vec2, tf?: number, kp?: number|Vec2, kd?: number|Vec2, ki?: number|Vec2, model?: Arm,
   *          q_goal?: Vec2}} [opts]
   */
  constructor({ target = null, tf = 1.0, kp = 400.0, kd = null, ki = 0.0, model = null, q_goal = null } = {}) {
    super(model);
    this.tf = positive('tf', tf);
    this.kp = gain('kp', kp, false);
    this.kd = kd === null ? this.kp.map((k) => 2.0 * Math.sqrt(k)) : gain('kd', kd);
    this.ki = gain('ki', ki);
    this.target = target ? vec(target) : null;
    this.qGoalGiven = q_goal ? vec(q_goal) : null;
    this.reached = null;
    this.plan = null;
    this.integral = [0, 0];
    this.phase = 'hold';
  }

  reset(arm, t, q, qd) {
    this.integral = [0, 0];
    this._replan(arm, t, q, qd, null);
  }

  /** Aim at a new Cartesian target, replanning from the measured state at t. */
  setTarget(arm, target, t, q, qd, tf = null) {
    this.target = vec(target);
    this.qGoalGiven = null;
    if (tf !== null) this.tf = positive('tf', tf);
    this._replan(arm, t, q, qd, this.plan);
  }

  _replan(arm, t, q, qd, old) {
    const model = this._model(arm);
    let qGoal;
    if (this.qGoalGiven) {
      qGoal = this.qGoalGiven;
      this.reached = model.fk(qGoal);
    } else if (this.target) {
      [this.reached, qGoal] = goalFromTarget(model, this.target, q);
    } else {
      qGoal = q;
      this.reached = model.fk(q);
    }
    this.qGoal = [qGoal[0], qGoal[1]];
    const a0 = old === null ? 0.0 : old.eval(t)[2];
    this.plan = quintic(q, this.qGoal, this.tf, t, qd, a0);
    this.phase = 'move';
  }

  get tEnd() { return this.plan.tEnd; }

  torque(arm, t, q, qd, fContact, dt) {
    const model = this._model(arm);
    const [qD, qdD, qddD] = this.plan.eval(t);
    const e = [qD[0] - q[0], qD[1] - q[1]];
    const { kp, kd, ki } = this;
    let v = [0, 1].map((j) => qddD[j] + kd[j] * (qdD[j] - qd[j]) + kp[j] * e[j]);
    if (ki[0] !== 0 || ki[1] !== 0) {
      v = [v[0] + ki[0] * this.integral[0], v[1] + ki[1] * this.integral[1]];
      this.integral = [this.integral[0] + e[0] * dt, this.integral[1] + e[1] * dt];
    }
    if (t >= this.tEnd) this.phase = 'hold';
    return model.inverseDynamics(q, qd, v);
  }
}

/** Joint PD with gravity compensation: tau = kp (q_d - q) + kd (qd_d - qd) + G(q). */
export class PDGravity extends Controller {
  /**
   * @param {{q_goal?: Vec2, target?: Vec2, kp?: number|Vec2, kd?: number|Vec2, tf?: number, model?: Arm}} [opts]
   */
  constructor({ q_goal = null, target = null, kp = 50.0, kd = null, tf = null, model = null } = {}) {
    super(model);
    if (q_goal && target) throw new RangeError('give either q_goal or target, not both');
    this.qGoalGiven = q_goal ? vec(q_goal) : null;
    this.target = target ? vec(target) : null;
    this.kp = gain('kp', kp, false);
    this.kdGiven = kd === null ? null : gain('kd', kd);
    this.kd = this.kdGiven;
    this.tf = tf === null ? null : positive('tf', tf);
    this.plan = null;
    this.phase = 'hold';
  }

  reset(arm, t, q, qd) {
    const model = this._model(arm);
    let qGoal;
    if (this.qGoalGiven) qGoal = this.qGoalGiven;
    else if (this.target) qGoal = goalFromTarget(model, this.target, q)[1];
    else qGoal = q;
    this.qGoal = [qGoal[0], qGoal[1]];
    if (this.kdGiven === null) {
      const M = model.massMatrix(this.qGoal);
      this.kd = [2.0 * Math.sqrt(this.kp[0] * M[0][0]), 2.0 * Math.sqrt(this.kp[1] * M[1][1])];
    }
    this.plan = this.tf === null ? null : quintic(q, this.qGoal, this.tf, t, qd);
    this.phase = this.plan ? 'move' : 'hold';
  }

  torque(arm, t, q, qd, fContact, dt) {  // eslint-disable-line no-unused-vars
    const model = this._model(arm);
    let qD, qdD;
    if (this.plan === null) {
      qD = this.qGoal; qdD = [0.0, 0.0];
    } else {
      [qD, qdD] = this.plan.eval(t);
      if (t >= this.plan.tEnd) this.phase = 'hold';
    }
    const G = model.gravity(q);
    return [0, 1].map((j) => this.kp[j] * (qD[j] - q[j]) + this.kd[j] * (qdD[j] - qd[j]) + G[j]);
  }
}

/**
 * A virtual spring and damper at the end effector: tau = J^T (K (rest - x) - B xd) + G(q), with a
 * location mode (move there with computed torque, hold, release) and a drag mode (a stiff spring to a point).
 */
export class Impedance extends Controller {
  /**
   * @param {{k: number|number[][], b: number|number[][], rest: Vec2, gravity_compensation?: boolean, model?: Arm,
   *          location?: Vec2, tf?: number, hold?: number, drag_k?: number, drag_b?: number, kp?: number, kd?: number}} opts
   */
  constructor({ k, b, rest, gravity_compensation = true, model = null, location = null, tf = 1.0, hold = 0.0,
    drag_k = 2000.0, drag_b = null, kp = 400.0, kd = null }) {
    super(model);
    this.K = cartesian('k', k);
    this.B = cartesian('b', b);
    this.rest = vec(rest);
    this.gravity_compensation = Boolean(gravity_compensation);
    this.location = location ? vec(location) : null;
    this.tf = positive('tf', tf);
    this.hold = nonneg('hold', hold);
    this.dragK = cartesian('drag_k', drag_k);
    this.dragB = cartesian('drag_b', drag_b === null ? 2.0 * Math.sqrt(drag_k) : drag_b);
    this.kp = gain('kp', kp, false);
    this.kd = kd === null ? this.kp.map((x) => 2.0 * Math.sqrt(x)) : gain('kd', kd);
    this.dragTarget = null;
    this.plan = null;
    this.releaseAt = null;
    this.phase = 'spring';
  }

  reset(arm, t, q, qd) {
    this.plan = null;
    this.phase = 'spring';
    if (this.location) this.moveTo(arm, this.location, t, q, qd);
  }

  /** Location mode: go to point in tf s from the state at t, hold, then release into the spring. */
  moveTo(arm, point, t, q, qd, tf = null, hold = null) {
    const model = this._model(arm);
    if (tf !== null) this.tf = positive('tf', tf);
    if (hold !== null) this.hold = nonneg('hold', hold);
    this.location = vec(point);
    let qGoal;
    [this.reached, qGoal] = goalFromTarget(model, this.location, q);
    const a0 = this.plan === null || this.phase !== 'move' ? 0.0 : this.plan.eval(t)[2];
    this.plan = quintic(q, qGoal, this.tf, t, qd, a0);
    this.releaseAt = this.plan.tEnd + this.hold;
    this.phase = 'move';
  }

  /** Drag mode: couple the end effector to point (m); call again as it moves. */
  drag(point) {
    this.dragTarget = vec(point);
    this.phase = 'drag';
  }

  /** Let go: the spring to rest takes over. */
  release() { this.phase = 'spring'; }

  /** Change the spring's stiffness and/or damping. */
  setGains(k = null, b = null) {
    if (k !== null) this.K = cartesian('k', k);
    if (b !== null) this.B = cartesian('b', b);
  }

  torque(arm, t, q, qd, fContact, dt) {  // eslint-disable-line no-unused-vars
    const model = this._model(arm);
    if (this.phase === 'move') {
      const [qD, qdD, qddD] = this.plan.eval(t);
      const tau = model.inverseDynamics(q, qd,
        [0, 1].map((j) => qddD[j] + this.kd[j] * (qdD[j] - qd[j]) + this.kp[j] * (qD[j] - q[j])));
      if (t >= this.releaseAt) this.phase = 'spring';
      return tau;
    }
    const ee = model.fk(q), v = model.eeVelocity(q, qd);
    const [K, B, x0] = this.phase === 'drag' ? [this.dragK, this.dragB, this.dragTarget] : [this.K, this.B, this.rest];
    const kx = mul(K, [x0[0] - ee[0], x0[1] - ee[1]]), bv = mul(B, v);
    let tau = model.jtForce(q, [kx[0] - bv[0], kx[1] - bv[1]]);
    if (this.gravity_compensation) {
      const G = model.gravity(q);
      tau = [tau[0] + G[0], tau[1] + G[1]];
    }
    return tau;
  }
}

/**
 * Approach a wall along its normal and press on it with a regulated force F
 * (phases move, approach, push; twolink.control.WallPush).
 */
export class WallPush extends Controller {
  /**
   * @param {{wall: Wall|[Vec2, Vec2], point: Vec2, force: number, tf?: number, standoff?: number,
   *          approach_speed?: number, kf?: number, ki?: number, bn?: number, kt?: number, bt?: number,
   *          kp?: number, kd?: number, contact_threshold?: number, model?: Arm}} opts
   */
  constructor({ wall, point, force, tf = 1.0, standoff = 0.05, approach_speed = 0.05, kf = 0.0, ki = 20.0, bn = 100.0,
    kt = 2000.0, bt = null, kp = 400.0, kd = null, contact_threshold = null, model = null }) {
    super(model);
    this.wall = wall instanceof Wall ? wall : new Wall(wall[0], wall[1]);
    this.point = vec(point);
    this.tf = positive('tf', tf);
    this.standoff = positive('standoff', standoff);
    this.approach_speed = positive('approach_speed', approach_speed);
    this.kf = nonneg('kf', kf);
    this.ki = nonneg('ki', ki);
    this.bn = positive('bn', bn);
    this.kt = nonneg('kt', kt);
    this.bt = bt === null ? 2.0 * Math.sqrt(this.kt) : nonneg('bt', bt);
    this.kp = positive('kp', kp);
    this.kd = kd === null ? 2.0 * Math.sqrt(this.kp) : nonneg('kd', kd);
    this.contact_threshold = contact_threshold === null ? null : positive('contact_threshold', contact_threshold);
    this.force = this._checkForce(force);
    this.phase = 'move';
    this.integral = 0.0;
  }

  /** Change the force to apply (N), > 0, live. */
  setForce(force) { this.force = this._checkForce(force); }

  _checkForce(force) {
    positive('force', force);
    const limit = 0.5 * this.wall.stiffness * this.wall.thickness;
    if (force > limit) throw new RangeError(`force must be at most ${limit} N for this wall, got ${force} N`);
    return force;
  }

  get approachForce() { return this.bn * this.approach_speed; }

  /** Normal force that counts as contact (N). */
  get threshold() {
    if (this.contact_threshold !== null) return this.contact_threshold;
    return Math.min(Math.max(0.1, 0.05 * this.force), 0.5 * this.approachForce);
  }

  reset(arm, t, q, qd) {
    const model = this._model(arm);
    const c = this.wall.project(this.point), n = this.wall.normal(model.base), u = this.wall.tangent;
    const base = model.base;
    const [lo, hi] = model.reach;
    const r = Math.hypot(c[0] - base[0], c[1] - base[1]);
    const tol = 1e-9 * hi;
    if (r > hi + tol || r < lo - tol) {
      throw new RangeError(`the wall point (${c[0]}, ${c[1]}) is out of reach: its distance ${r} m from the base is `
        + `outside [|l1-l2|, l1+l2] = [${lo}, ${hi}] m`);
    }
    let d = this.standoff, s = null;
    for (let i = 0; i < 12; i++) {
      const cand = [c[0] - d * n[0], c[1] - d * n[1]];
      const rs = Math.hypot(cand[0] - base[0], cand[1] - base[1]);
      if (lo + tol < rs && rs < hi - tol) { s = cand; break; }
      d *= 0.5;
    }
    if (s === null) throw new RangeError(`no reachable stand-off point in front of the wall point (${c[0]}, ${c[1]})`);
    this.contact = c; this.normal = n; this.tangent = u; this.startPoint = s;
    const ee = model.fk(q), a = this.wall.a;
    const along = (ee[0] - a[0]) * u[0] + (ee[1] - a[1]) * u[1];
    const depth = (ee[0] - a[0]) * n[0] + (ee[1] - a[1]) * n[1];
    if (along >= 0.0 && along <= this.wall.length && depth > 0.0) {
      throw new RangeError('the end effector starts behind the wall (on the side away from the base); start the arm on '
        + "the base's side of it");
    }
    this.plan = quintic(q, model.ikNear(s, q), this.tf, t, qd);
    this.integral = 0.0;
    this.phase = 'move';
  }

  torque(arm, t, q, qd, fContact, dt) {
    const model = this._model(arm);
    if (this.phase === 'move') {
      if (t < this.plan.tEnd) {
        const [qD, qdD, qddD] = this.plan.eval(t);
        return model.inverseDynamics(q, qd,
          [0, 1].map((j) => qddD[j] + this.kd * (qdD[j] - qd[j]) + this.kp * (qD[j] - q[j])));
      }
      this.phase = 'approach';
    }
    const n = this.normal, u = this.tangent, c = this.contact;
    const ee = model.fk(q), v = model.eeVelocity(q, qd);
    const fMeas = fContact[0] * n[0] + fContact[1] * n[1];
    const vn = v[0] * n[0] + v[1] * n[1], vt = v[0] * u[0] + v[1] * u[1];
    const ft = this.kt * ((c[0] - ee[0]) * u[0] + (c[1] - ee[1]) * u[1]) - this.bt * vt;
    let fn = 0.0;
    if (this.phase === 'approach') {
      if (fMeas > this.threshold) {
        this.phase = 'push';
        this.integral = 0.0;
      } else {
        fn = this.bn * (this.approach_speed - vn);
      }
    }
    if (this.phase === 'push') {
      const err = this.force - fMeas;
      fn = this.force + this.kf * err + this.ki * this.integral - this.bn * vn;
      const lim = this.ki > 0 ? this.force / this.ki : 0.0;
      this.integral = Math.min(Math.max(this.integral + err * dt, -lim), lim);
    }
    const f = [fn * n[0] + ft * u[0], fn * n[1] + ft * u[1]];
    const jtf = model.jtForce(q, f), G = model.gravity(q);
    return [jtf[0] + G[0], jtf[1] + G[1]];
  }
}

/**
 * Task 1 without dynamics: steps equal joint increments to the IK goal, one every step_time seconds
 * (twolink.control.KinematicFollower). Kinematic: the simulator calls advance() instead of integrating.
 */
export class KinematicFollower extends Controller {
  /** @param {{target?: Vec2, steps?: number, step_time?: number, q_goal?: Vec2}} [opts] */
  constructor({ target = null, steps = 50, step_time = 0.02, q_goal = null } = {}) {
    super(null);
    if (!Number.isInteger(steps) || steps < 1) throw new RangeError(`steps must be an integer >= 1, got ${steps}`);
    this.kinematic = true;
    this.steps = steps;
    this.step_time = positive('step_time', step_time);
    this.target = target ? vec(target) : null;
    this.qGoalGiven = q_goal ? vec(q_goal) : null;
    this.phase = 'hold';
  }

  reset(arm, t, q) { this._plan(arm, t, q); }

  setTarget(arm, target, t, q) {
    this.target = vec(target);
    this.qGoalGiven = null;
    this._plan(arm, t, q);
  }

  _plan(arm, t, q) {
    if (this.qGoalGiven) this.qGoal = [...this.qGoalGiven];
    else if (this.target) this.qGoal = goalFromTarget(arm, this.target, q)[1];
    else this.qGoal = [q[0], q[1]];
    this.reached = arm.fk(this.qGoal);
    this.qStart = [q[0], q[1]];
    this.tStart = t;
    this.phase = this.qGoal[0] !== q[0] || this.qGoal[1] !== q[1] ? 'move' : 'hold';
  }

  /** (q, qd) at t + dt. */
  advance(arm, t, q, qd, dt) {
    let k = Math.floor((t + dt - this.tStart) / this.step_time + 1e-9);
    k = Math.min(Math.max(k, 0), this.steps);
    const delta = [this.qGoal[0] - this.qStart[0], this.qGoal[1] - this.qStart[1]];
    if (k >= this.steps) {
      this.phase = 'hold';
      return [[...this.qGoal], [0, 0]];
    }
    const T = this.steps * this.step_time;
    return [[this.qStart[0] + delta[0] * (k / this.steps), this.qStart[1] + delta[1] * (k / this.steps)],
      [delta[0] / T, delta[1] / T]];
  }

  torque() { return [0, 0]; }
}
