// The port against the Python package's golden vectors (golden.json, written by golden.py).
// Run: node --test src/twolink/web/
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import * as T from './twolink.js';

const golden = JSON.parse(readFileSync(new URL('./golden.json', import.meta.url), 'utf8'));

/** Largest |a - b| / max(|b|, floor) over nested arrays. */
function relErr(a, b, floor) {
  if (Array.isArray(b)) return Math.max(...b.map((bi, i) => relErr(a[i], bi, floor)));
  if (typeof a !== 'number' || !Number.isFinite(a)) return Infinity;
  return Math.abs(a - b) / Math.max(Math.abs(b), floor);
}

function close(name, a, b, rtol, floor = 1.0) {
  const e = relErr(a, b, floor);
  assert.ok(e <= rtol, `${name}: relative error ${e} > ${rtol}\n  js ${JSON.stringify(a)}\n  py ${JSON.stringify(b)}`);
  return e;
}

test('model functions agree with the Python package to 1e-12 relative', () => {
  let worst = 0;
  for (const c of golden.model) {
    const arm = new T.Arm(c.arm);
    const checks = [
      ['fk', arm.fk(c.q), c.fk],
      ['elbow', arm.elbow(c.q), c.elbow],
      ['jacobian', arm.jacobian(c.q), c.jacobian],
      ['massMatrix', arm.massMatrix(c.q), c.mass_matrix],
      ['gravity', arm.gravity(c.q), c.gravity],
      ['coriolis', arm.coriolis(c.q, c.qd), c.coriolis],
      ['forwardDynamics', arm.forwardDynamics(c.q, c.qd, c.tau), c.forward_dynamics],
      ['forwardDynamics f_ext', arm.forwardDynamics(c.q, c.qd, c.tau, c.f_ext), c.forward_dynamics_f],
      ['inverseDynamics f_ext', arm.inverseDynamics(c.q, c.qd, c.qdd_in, c.f_ext), c.inverse_dynamics_f],
      ['energy', arm.energy(c.q, c.qd), c.energy],
      ['friction', arm.friction(c.qd), c.friction],
      ['linearize', arm.linearize(c.q, c.qd, c.tau), c.linearize],
      ['linearize (holding torque)', arm.linearize(c.q), c.linearize_hold],
      ['ik down', arm.ik(c.target, 'down'), c.ik_down],
      ['ik up', arm.ik(c.target, 'up'), c.ik_up],
      ['ikNear', arm.ikNear(c.target, c.q), c.ik_near],
    ];
    // Relative to the size of each quantity (a component that cancels to ~0 is compared to its siblings).
    for (const [name, js, py] of checks) {
      const scale = Math.max(1e-300, ...[py].flat(Infinity).map(Math.abs));
      worst = Math.max(worst, close(name, js, py, 1e-12, scale));
    }
  }
  const withFriction = golden.model.filter((c) => c.arm.b1 || c.arm.cf1).length;
  assert.ok(withFriction >= 6, `${withFriction} arms with friction`);
  console.log(`model: worst relative error ${worst.toExponential(2)} over ${golden.model.length} arms `
    + `(${withFriction} with joint friction)`);
});

test('LQR designs: the Riccati solution and gain solved in JS agree with scipy to 1e-9 relative', () => {
  for (const c of golden.lqr) {
    const arm = new T.Arm(c.arm);
    let K, P;
    if (c.kind === 'LQR') {
      const ctrl = new T.LQR({ q_goal: c.q_goal, Q: c.Q, R: c.R });
      K = ctrl.design(arm); P = ctrl.P;
      close('tau_hold', ctrl.tau_hold, c.tau_hold, 1e-12);
    } else {
      const ctrl = new T.EnergySwingUp({ system: c.system });
      ({ K, S: P } = ctrl.design(arm));
      assert.equal(ctrl.rho, c.rho);
      close('E_up', ctrl.E_up, c.E_up, 1e-14);
    }
    const sK = Math.max(...[c.K].flat(2).map(Math.abs)), sP = Math.max(...(c.P ?? c.S).flat().map(Math.abs));
    const eK = close(`${c.kind} K`, K, c.K, 1e-9, sK), eP = close(`${c.kind} P`, P, c.P ?? c.S, 1e-9, sP);
    console.log(`${c.kind} ${c.system ?? JSON.stringify(c.q_goal)}: K ${eK.toExponential(1)}, P ${eP.toExponential(1)}`);
  }
});

function controller(kind, opts) {
  if (kind === null) return null;
  const o = { ...opts };
  if (o.model) o.model = new T.Arm(o.model);
  return new T[kind](o);
}

for (const run of golden.runs) {
  test(`10 s run "${run.name}" agrees with the Python reference loop to 1e-9`, () => {
    const arm = new T.Arm(run.arm);
    const env = run.walls ? new T.Env({ walls: run.walls }) : null;
    const res = T.simulate(arm, controller(run.controller, run.options), {
      q0: run.q0, qd0: run.qd0, duration: run.duration, dt: run.dt, env, torqueLimits: run.torque_limits,
      controlDt: run.control_dt,
    });
    // (a chaotic run may be compared over a shorter horizon than its duration: golden.py's SWINGUP_HORIZON)
    const n = run.t.filter((t) => t <= run.horizon + 1e-9).length;
    const pick = (xs) => run.t.slice(0, n).map((_, i) => xs[i * run.every]);
    const upTo = (xs) => xs.slice(0, n);
    close('t', Array.from(pick(res.t)), upTo(run.t), 1e-12);
    const eq = close('q', pick(res.q), upTo(run.q), 1e-9);
    const eqd = close('qd', pick(res.qd), upTo(run.qd), 1e-9);
    const etau = close('tau', pick(res.tau), upTo(run.tau), 1e-9);
    close('fContact', pick(res.fContact), upTo(run.f_contact), 1e-9);
    if (run.phases) {   // the hand-over steps, as (step, phase) where the phase changes
      const changes = [];
      res.phase.forEach((ph, k) => { if (ph !== (k ? res.phase[k - 1] : 'swing')) changes.push([k + 1, ph]); });
      assert.deepEqual(changes, run.phases);
    }
    if (run.torque_limits && run.torque_limits.includes(0)) {   // the passive joint gets exactly no torque
      const j = run.torque_limits.indexOf(0);
      assert.ok(res.tau.every((tau) => tau[j] === 0), `${run.name}: torque on the passive joint ${j + 1}`);
    }
    console.log(`${run.name}: q ${eq.toExponential(1)}, qd ${eqd.toExponential(1)}, tau ${etau.toExponential(1)}`);
  });
}

test('wall run uses the substeps the Python guard chose', () => {
  const run = golden.runs.find((r) => r.walls);
  const arm = new T.Arm(run.arm);
  assert.equal(T.contactSubsteps(arm, new T.Env({ walls: run.walls }), run.dt), run.substeps);
});
