// The fixed-step simulator: the step order of twolink.sim.Simulator's reference loop
// (tick: guard and torque, clip; RK4 substeps with the torque held; sense the contact).
import { rk4, contactSubsteps } from './integrator.js';
import { contactForce } from './env.js';

/** @typedef {import('./model.js').Vec2} Vec2 */

/** Joint rate (rad/s) beyond which a run counts as diverged (twolink.guard.QD_LIMIT). */
export const QD_LIMIT = 1e4;

/** A stepping simulation of one arm: arm, controller, environment and state (q, qd, tau, fContact). */
export class Simulator {
  /**
   * @param {import('./model.js').Arm} arm
   * @param {import('./controllers.js').Controller|null} controller null: zero torque
   * @param {{q0?: Vec2, qd0?: Vec2, dt?: number, env?: import('./env.js').Env|null, torqueLimits?: number|Vec2|null,
   *          substeps?: number|null, t0?: number, controlDt?: number|null}} [opts] controlDt: the controller's period
   *          (s), a whole multiple of dt (default dt); the torque is held in between, as twolink.Simulator's control_dt
   */
  constructor(arm, controller, { q0 = [0, 0], qd0 = [0, 0], dt = 1e-3, env = null, torqueLimits = null,
    substeps = null, t0 = 0.0, controlDt = null } = {}) {
    if (!(dt > 0)) throw new RangeError(`dt must be > 0 s, got ${dt}`);
    this.controlSteps = 1;
    if (controlDt !== null) {
      const m = Math.round(controlDt / dt);
      if (!(m >= 1) || Math.abs(m * dt - controlDt) > 1e-9 * controlDt) {
        throw new RangeError(`controlDt must be a whole multiple of dt = ${dt} s, got ${controlDt} s`);
      }
      this.controlSteps = m;
    }
    this.arm = arm;
    this.controller = controller;
    this.dt = dt;
    this.env = env;
    this.torqueLimits = torqueLimits;
    this.fixedSubsteps = substeps;
    this.reset(q0, qd0, t0);
  }

  set torqueLimits(v) {
    if (v === null || v === undefined) { this._limits = null; return; }
    const lim = typeof v === 'number' ? [v, v] : [v[0], v[1]];
    if (!lim.every((x) => Number.isFinite(x) && x >= 0)) {
      throw new RangeError(`torqueLimits must be one or two finite numbers >= 0 (N m; 0 makes a joint passive), got ${v}`);
    }
    if (lim[0] === 0 && lim[1] === 0) {
      throw new RangeError(`torqueLimits: at least one joint must be actuated (a limit > 0 N m), got ${v}`);
    }
    this._limits = lim;
  }

  get torqueLimits() { return this._limits; }

  /** The controller's period (s). */
  get controlDt() { return this.controlSteps * this.dt; }

  /** Simulated time (s). */
  get t() { return this.t0 + this.k * this.dt; }

  /** Put the arm at (q0, qd0) at time t0 and restart the controller there. */
  reset(q0, qd0 = [0, 0], t0 = 0.0) {
    this.q = [q0[0], q0[1]];
    this.qd = [qd0[0], qd0[1]];
    this.t0 = t0;
    this.k = 0;
    this.tau = [0, 0];
    this.saturated = [false, false];
    this.substeps = 1;
    this.fContact = this._sense();
    if (this.controller) this.controller.reset(this.arm, this.t, this.q, this.qd);
  }

  /** The force the arm exerts on the environment (N): minus the contact force. */
  _sense() {
    const f = contactForce(this.arm, this.env, this.q, this.qd);
    return f === null ? [0, 0] : [-f[0], -f[1]];
  }

  /** Ask the controller for a torque at the current state, clip and latch it. */
  command() {
    let tau = this.controller ? this.controller.torque(this.arm, this.t, this.q, this.qd, this.fContact, this.controlDt) : [0, 0];
    const lim = this._limits;
    if (lim) {
      this.saturated = [Math.abs(tau[0]) > lim[0], Math.abs(tau[1]) > lim[1]];
      tau = [Math.min(Math.max(tau[0], -lim[0]), lim[0]), Math.min(Math.max(tau[1], -lim[1]), lim[1])];
    } else {
      this.saturated = [false, false];
    }
    this.tau = [tau[0], tau[1]];
    return this.tau;
  }

  /** Advance n physics steps of dt; throws Error when the state diverges. */
  step(n = 1) {
    const ctrl = this.controller;
    for (let i = 0; i < n; i++) {
      let q = this.q, qd = this.qd;
      if (ctrl && ctrl.kinematic) {
        this.tau = [0, 0];
        [q, qd] = ctrl.advance(this.arm, this.t, q, qd, this.dt);
      } else {
        if (this.k % this.controlSteps === 0) {
          this.substeps = this.fixedSubsteps ?? contactSubsteps(this.arm, this.env, this.dt);
          this.command();
        }
        const h = this.dt / this.substeps;
        for (let s = 0; s < this.substeps; s++) [q, qd] = rk4(this.arm, this.env, q, qd, this.tau, h);
      }
      this.k += 1;
      if (!(Number.isFinite(q[0]) && Number.isFinite(q[1]) && Math.abs(qd[0]) <= QD_LIMIT && Math.abs(qd[1]) <= QD_LIMIT)) {
        throw new Error(`the simulation diverged at t = ${this.t.toPrecision(6)} s; lower dt, the gains or the stiffness`);
      }
      this.q = q; this.qd = qd;
      this.fContact = this._sense();
    }
    return this;
  }
}

/**
 * @typedef {object} SimResult
 * @property {Float64Array} t times (s), N + 1
 * @property {Vec2[]} q joint angles (rad) at t
 * @property {Vec2[]} qd joint rates (rad/s) at t
 * @property {Vec2[]} tau torque applied from t on (N m)
 * @property {Vec2[]} fContact force the arm exerts on the walls at t (N)
 * @property {string[]} phase controller phase after each step's tick
 */

/**
 * Simulate the arm under a controller for a fixed time, recording every step (as twolink.simulate, record="all").
 * @param {import('./model.js').Arm} arm
 * @param {import('./controllers.js').Controller|null} controller
 * @param {{q0?: Vec2, qd0?: Vec2, duration?: number, dt?: number, torqueLimits?: number|Vec2|null,
 *          env?: import('./env.js').Env|null, substeps?: number|null, controlDt?: number|null}} [opts]
 * @returns {SimResult}
 */
export function simulate(arm, controller, { q0 = [0, 0], qd0 = [0, 0], duration = 1.0, dt = 1e-3, torqueLimits = null,
  env = null, substeps = null, controlDt = null } = {}) {
  if (!(duration > 0)) throw new RangeError(`duration must be > 0 s, got ${duration}`);
  const sim = new Simulator(arm, controller, { q0, qd0, dt, env, torqueLimits, substeps, controlDt });
  const n = Math.round(duration / dt);
  const t = new Float64Array(n + 1);
  const q = [], qd = [], tau = [], fContact = [], phase = [];
  for (let k = 0; k < n; k++) {
    t[k] = k * dt;
    q.push(sim.q); qd.push(sim.qd); fContact.push(sim.fContact);
    sim.step();
    tau.push(sim.tau);
    phase.push(controller ? controller.phase : 'passive');
  }
  t[n] = n * dt;
  q.push(sim.q); qd.push(sim.qd); fContact.push(sim.fContact);
  if (!(controller && controller.kinematic) && n % sim.controlSteps === 0) sim.command();
  tau.push(sim.tau);
  phase.push(controller ? controller.phase : 'passive');
  return { t, q, qd, tau, fContact, phase };
}
