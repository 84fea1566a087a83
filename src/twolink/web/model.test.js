// Checks of the port that need no golden vectors: joint friction, derivatives, the clock, validation.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import * as T from './twolink.js';
import { FixedClock } from './clock.js';

const arm = new T.Arm({ l1: 1.0, l2: 0.7, m1: 1.0, m2: 1.0 });

test('joint friction F = b qd + cf atan(100 qd) enters the dynamics as a torque against the motion', () => {
  // The term against the frictionless dynamics it extends (golden.json holds the Python values too).
  const f = new T.Arm({ l1: 1.0, l2: 0.7, m1: 1.0, m2: 1.0, b1: 0.3, b2: 0.1, cf1: 0.5, cf2: 0.2 });
  const q = [0.3, -1.1], qd = [0.7, -2.0], tau = [1.5, -0.4];
  const F = [0.3 * 0.7 + 0.5 * Math.atan(70), 0.1 * -2.0 + 0.2 * Math.atan(-200)];
  const want = arm.forwardDynamics(q, qd, [tau[0] - F[0], tau[1] - F[1]]);
  const got = f.forwardDynamics(q, qd, tau);
  for (let j = 0; j < 2; j++) assert.ok(Math.abs(got[j] - want[j]) < 1e-12, `${got} vs ${want}`);
  const back = f.inverseDynamics(q, qd, got);
  for (let j = 0; j < 2; j++) assert.ok(Math.abs(back[j] - tau[j]) < 1e-12);
  // Passive and spinning down: the energy falls.
  const r = T.simulate(f.replace({ g: 0 }), null, { q0: [0, 1], qd0: [3, -2], duration: 1 });
  const e0 = f.replace({ g: 0 }).energy(r.q[0], r.qd[0])[0], e1 = f.replace({ g: 0 }).energy(r.q.at(-1), r.qd.at(-1))[0];
  assert.ok(e1 < 0.5 * e0, `${e1} vs ${e0}`);
});

test('jacobian is the derivative of fk (central differences)', () => {
  const q = [0.4, 1.3], h = 1e-6, J = arm.jacobian(q);
  for (let j = 0; j < 2; j++) {
    const qp = [...q], qm = [...q];
    qp[j] += h; qm[j] -= h;
    const a = arm.fk(qp), b = arm.fk(qm);
    for (let i = 0; i < 2; i++) assert.ok(Math.abs((a[i] - b[i]) / (2 * h) - J[i][j]) < 1e-8);
  }
});

test('a passive frictionless arm keeps its energy under RK4 at 1 ms', () => {
  const r = T.simulate(arm, null, { q0: [0.3, 0.5], qd0: [0, 1], duration: 2 });
  const E = (i) => arm.energy(r.q[i], r.qd[i]).reduce((a, b) => a + b);
  assert.ok(Math.abs(E(r.q.length - 1) - E(0)) < 1e-6 * Math.abs(E(0)));
});

test('bad parameters raise RangeError naming them', () => {
  assert.throws(() => new T.Arm({ l1: -1, l2: 1, m1: 1, m2: 1 }), /l1 must be/);
  assert.throws(() => new T.ComputedTorque({ tf: 0 }), /tf must be/);
  assert.throws(() => arm.ik([5, 0]), /out of reach/);
});

test('the fixed-step clock: simulated time follows real time at any frame rate, clamped after a stall', () => {
  for (const fps of [30, 60, 144, 5]) {
    const clock = new FixedClock(1e-3, 0.25);
    let steps = 0;
    clock.start(0);
    for (let frame = 1; frame <= 2 * fps; frame++) steps += clock.advance((frame * 1000) / fps);
    assert.ok(Math.abs(steps * 1e-3 - 2.0) <= 1e-3 + 1e-9, `${fps} fps: ${steps} steps`);
  }
  const clock = new FixedClock(1e-3, 0.1);
  clock.start(0);
  assert.equal(clock.advance(5000), 100);   // a 5 s stall runs 0.1 s, not 5 s
});

test('workspace boundary: without limits it is the two circles of the annulus', () => {
  const lim = new T.JointLimits([-Math.PI, Math.PI], [-Math.PI, Math.PI]);
  const curves = T.boundaryCurves(arm, lim, 90);
  for (const c of curves) {
    for (const p of c) {
      const r = Math.hypot(...p);
      assert.ok(Math.abs(r - 1.7) < 1e-9 || Math.abs(r - 0.3) < 1e-9, `r = ${r}`);
    }
  }
  const q = T.reachableInLimits(arm, arm.fk([0.5, 1.0]), new T.JointLimits([0, 1], [0, 2]));
  assert.ok(q && q[0] >= 0 && q[0] <= 1 && q[1] >= 0 && q[1] <= 2);
  assert.equal(T.reachableInLimits(arm, [-1.0, -0.5], new T.JointLimits([0, 1], [0, 2])), null);
});

test('the Riccati solution solves the Riccati equation and its closed loop is stable', () => {
  const up = [Math.PI / 2, 0];
  const [A, B] = arm.linearize(up);
  const Q = [[100, 0, 0, 0], [0, 100, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], R = [[1, 0], [0, 1]];
  const { P, K } = T.care(A, B, Q, R);
  // A^T P + P A - P B R^-1 B^T P + Q = 0
  const mm = (X, Y) => X.map((r) => Y[0].map((_, j) => r.reduce((s, x, k) => s + x * Y[k][j], 0)));
  const tr = (X) => X[0].map((_, j) => X.map((r) => r[j]));
  const PB = mm(P, B), res = mm(tr(A), P).map((r, i) => r.map((x, j) => x + mm(P, A)[i][j] - mm(PB, tr(PB))[i][j] + Q[i][j]));
  const scale = Math.max(...P.flat().map(Math.abs));
  assert.ok(Math.max(...res.flat().map(Math.abs)) < 1e-10 * scale * 100, JSON.stringify(res));
  // K = R^-1 B^T P, and a run from near the top converges
  for (let i = 0; i < 2; i++) for (let j = 0; j < 4; j++) assert.ok(Math.abs(K[i][j] - PB[j][i]) < 1e-12 * scale);
  const r = T.simulate(arm, new T.LQR({ q_goal: up, Q: [100, 100, 1, 1], R: [1, 1] }), { q0: [1.5, 0.1], duration: 5 });
  assert.ok(Math.abs(r.q.at(-1)[0] - up[0]) < 1e-6 && Math.abs(r.q.at(-1)[1]) < 1e-6);
});

test('the swing-up law linearises the active joint: qdd_active = v while unclipped, and the passive joint gets 0', () => {
  const bench = new T.Arm(T.BENCHMARK.arm);
  for (const system of ['acrobot', 'pendubot']) {
    const c = new T.EnergySwingUp({ system, torque_limit: 1e6 });
    c.E_up = bench.energy(T.Q_UP, [0, 0])[1];
    const q = [-1.2, 0.4], qd = [0.8, -1.1];
    const tau = c.swingTorque(bench, q, qd);
    const a = c.active, p = 1 - a;
    assert.equal(tau[p], 0);
    const qdd = bench.forwardDynamics(q, qd, tau);
    const [kin, pot] = bench.energy(q, qd), Et = kin + pot - c.E_up;
    const v = a === 1 ? -c.kp * T.wrapAngle(q[1]) - c.kd * qd[1] + c.ke * Et * qd[0]
      : -c.kp * T.wrapAngle(q[0] - Math.PI / 2) - c.kd * qd[0] - c.ke * Et * qd[0];
    assert.ok(Math.abs(qdd[a] - v) < 1e-9 * Math.max(1, Math.abs(v)), `${system}: ${qdd[a]} vs ${v}`);
  }
});

test('passive joint and control period: validation and a zero torque on the passive joint', () => {
  assert.throws(() => T.simulate(arm, null, { torqueLimits: [0, 0] }), /at least one joint must be actuated/);
  assert.throws(() => T.simulate(arm, null, { torqueLimits: [-1, 2] }), /torqueLimits must be/);
  assert.throws(() => T.simulate(arm, null, { controlDt: 1.5e-3 }), /controlDt must be a whole multiple/);
  const r = T.simulate(arm, new T.PDGravity({ q_goal: [1, 0.5] }), { torqueLimits: [0, 50], duration: 0.5, controlDt: 2e-3 });
  assert.ok(r.tau.every((t) => t[0] === 0) && r.tau.some((t) => t[1] !== 0));
  for (let k = 1; k < r.tau.length - 1; k += 2) assert.deepEqual(r.tau[k], r.tau[k - 1]);   // held for 2 steps
  assert.throws(() => new T.EnergySwingUp({ system: 'cartpole' }), /system must be one of acrobot, pendubot/);
  assert.throws(() => new T.EnergySwingUp({ fallback: 0.5 }), /fallback must be >= 1/);
  assert.throws(() => new T.EnergySwingUp().design(arm), /rho must be given/);
  assert.doesNotThrow(() => new T.EnergySwingUp({ rho: 1.0 }).design(arm));
  assert.throws(() => new T.LQR({ q_goal: [0, 0], Q: [1, 1, 1], R: [1, 1] }), /Q must be/);
  assert.throws(() => new T.LQR({ q_goal: [0, 0], Q: [1, 1, 1, 1], R: [1, 0] }), /R must be/);
});
