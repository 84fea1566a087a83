// Fixed-step RK4, stage for stage the Python twolink.integrators._rk4 (zero-order hold on tau,
// contacts evaluated at every stage).
import { contactForce } from './env.js';

/** @typedef {import('./model.js').Vec2} Vec2 */

/** qdd with the contact force at (q, qd). */
export function accel(arm, env, q, qd, tau) {
  return arm.forwardDynamics(q, qd, tau, contactForce(arm, env, q, qd));
}

/**
 * One RK4 step of h seconds with tau held.
 * @param {import('./model.js').Arm} arm @param {import('./env.js').Env|null} env
 * @param {Vec2} q @param {Vec2} qd @param {Vec2} tau @param {number} h
 * @returns {[Vec2, Vec2]} (q, qd) after h
 */
export function rk4(arm, env, q, qd, tau, h) {
  const a1 = accel(arm, env, q, qd, tau);
  const q2 = [q[0] + 0.5 * h * qd[0], q[1] + 0.5 * h * qd[1]];
  const v2 = [qd[0] + 0.5 * h * a1[0], qd[1] + 0.5 * h * a1[1]];
  const a2 = accel(arm, env, q2, v2, tau);
  const q3 = [q[0] + 0.5 * h * v2[0], q[1] + 0.5 * h * v2[1]];
  const v3 = [qd[0] + 0.5 * h * a2[0], qd[1] + 0.5 * h * a2[1]];
  const a3 = accel(arm, env, q3, v3, tau);
  const q4 = [q[0] + h * v3[0], q[1] + h * v3[1]];
  const v4 = [qd[0] + h * a3[0], qd[1] + h * a3[1]];
  const a4 = accel(arm, env, q4, v4, tau);
  const k = h / 6.0;
  return [
    [q[0] + k * (qd[0] + 2.0 * v2[0] + 2.0 * v3[0] + v4[0]), q[1] + k * (qd[1] + 2.0 * v2[1] + 2.0 * v3[1] + v4[1])],
    [qd[0] + k * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0]), qd[1] + k * (a1[1] + 2.0 * a2[1] + 2.0 * a3[1] + a4[1])],
  ];
}

/** Largest rate * h per RK4 substep before the guard subdivides (twolink.guard.STEP_LIMIT). */
export const STEP_LIMIT = 1.0;
export const MAX_SUBSTEPS = 64;

/** Substeps per dt for the walls' stiffness and damping (twolink.guard.contact_substeps, smooth walls). */
export function contactSubsteps(arm, env, dt) {
  if (!env || env.walls.length === 0) return 1;
  const [w2, gam] = env.rates(arm);
  const rate = Math.max(Math.sqrt(w2), gam);
  if (rate * dt <= STEP_LIMIT) return 1;
  const ratio = rate * dt / STEP_LIMIT;
  if (!(ratio <= MAX_SUBSTEPS)) throw new RangeError(`the run is too stiff for dt = ${dt} s (${Math.ceil(ratio)} substeps needed)`);
  return Math.ceil(ratio);
}
