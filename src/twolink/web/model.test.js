// Checks of the port that need no golden vectors: joint friction, derivatives, the clock, validation.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import * as T from './twolink.js';
import { FixedClock } from './clock.js';

const arm = new T.Arm({ l1: 1.0, l2: 0.7, m1: 1.0, m2: 1.0 });

test('joint friction F = b qd + cf atan(100 qd) enters the dynamics as a torque against the motion', () => {
  // The Python Arm has no friction yet: this checks the term against the frictionless dynamics it extends.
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
