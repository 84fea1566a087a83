// The page's scenes (scenes.js) played with the scripted pointer events of golden.json, against the Python
// controllers driven the same way (golden.py's scene scripts), and against what each scene is for.
// Run: node --test src/twolink/web/
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { SCENES, Q_START, PUSH_TIME } from './scenes.js';
import { defaultSettings } from './params.js';

const golden = JSON.parse(readFileSync(new URL('./golden.json', import.meta.url), 'utf8'));

function maxRel(a, b) {
  const flatA = [a].flat(Infinity), flatB = [b].flat(Infinity);
  assert.equal(flatA.length, flatB.length);
  const scale = Math.max(1, ...flatB.map(Math.abs));
  return Math.max(0, ...flatB.map((x, i) => Math.abs(flatA[i] - x) / scale));
}

test('the scripts start from the page\'s own settings and start pose', () => {
  const s = defaultSettings(), g = golden.scenes[0].scene_settings;
  assert.deepEqual([s.tf, s.force, s.k, s.b, [s.restX, s.restY], s.push], [g.tf, g.force, g.k, g.b, g.rest, g.push]);
  assert.deepEqual(Q_START, golden.scenes.find((r) => r.scene === 'follow').q0);
  assert.equal(PUSH_TIME, golden.scenes[0].push_time);
});

for (const run of golden.scenes) {
  const label = `${run.scene}${run.settings.swingSystem ? ` (${run.settings.swingSystem})` : ''}`;
  test(`scene ${label}: the scripted pointer events give the Python run to 1e-9, and the scene's outcome`, () => {
    const settings = { ...defaultSettings(), ...run.settings };
    const scene = new SCENES[run.scene](settings, () => {});
    const events = new Map();
    for (const [k, kind, p] of run.events) events.set(k, [...(events.get(k) ?? []), [kind, p]]);
    const rows = [];
    for (let k = 0; k <= run.steps; k++) {
      for (const [kind, p] of events.get(k) ?? []) {
        if (kind === 'move') scene.onMove(p);
        else if (kind === 'down') scene.onDown(p);
        else scene.onUp(p);
      }
      if (k % run.every === 0) {
        const snap = scene.snapshot();
        rows.push({ t: snap.t, q: snap.q, qd: snap.qd, tau: snap.tau, f: snap.fContact, phase: snap.phase });
      }
      if (k < run.steps) scene.step(1);
    }
    assert.equal(scene.error, null);
    assert.deepEqual(rows.map((r) => r.phase), run.phase);
    const eq = maxRel(rows.map((r) => r.q), run.q), eqd = maxRel(rows.map((r) => r.qd), run.qd);
    const etau = maxRel(rows.map((r) => r.tau), run.tau), ef = maxRel(rows.map((r) => r.f), run.f_contact);
    for (const [name, e] of [['q', eq], ['qd', eqd], ['tau', etau], ['f', ef]]) assert.ok(e <= 1e-9, `${label} ${name}: ${e}`);
    // What the scene is for, measured on the port's run.
    const sim = scene.sim, tip = sim.arm.fk(sim.q);
    if (run.scene === 'follow') {
      const last = run.events.at(-1)[2], goal = sim.arm.closestReachable(last);
      assert.ok(Math.hypot(tip[0] - goal[0], tip[1] - goal[1]) < 1e-3, `tip ${tip}, closest point ${goal}`);
    } else if (run.scene === 'wall') {
      const n = sim.controller.normal, fn = rows.slice(-5).map((r) => r.f[0] * n[0] + r.f[1] * n[1]);
      assert.ok(fn.every((f) => Math.abs(f - settings.force) < 0.02 * settings.force), `normal force ${fn}`);
    } else if (run.scene === 'spring') {
      const rest = [settings.restX, settings.restY];
      assert.ok(Math.hypot(tip[0] - rest[0], tip[1] - rest[1]) < 1e-3, `tip ${tip}, rest ${rest}`);
    } else {
      // pushed at 4 s while balancing: knocked visibly off the top, caught again, and above the line at the end
      const k0 = run.events[0][0] / run.every, up = rows.slice(k0).map((r) => sim.arm.fk(r.q));
      const top = up[0], away = Math.max(...up.map((p) => Math.hypot(p[0] - top[0], p[1] - top[1])));
      assert.equal(rows[k0 - 1].phase, 'balance');
      assert.ok(away > 0.01, `the push moved the tip ${away} m`);
      assert.ok(scene.up && sim.controller.phase === 'balance' && Math.hypot(tip[0] - top[0], tip[1] - top[1]) < 1e-3);
    }
    console.log(`${label}: q ${eq.toExponential(1)}, qd ${eqd.toExponential(1)}, tau ${etau.toExponential(1)}, `
      + `f ${ef.toExponential(1)}`);
  });
}
