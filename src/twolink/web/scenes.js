// The lab's tasks as scenes: state and input handling, no drawing (draw.js draws their snapshots).
// Each scene owns a Simulator and reacts to pointer input in world coordinates (m).
import { Arm } from './model.js';
import { Env, Wall } from './env.js';
import { Simulator } from './simulate.js';
import { ComputedTorque, Controller, Impedance, KinematicFollower, WallPush } from './controllers.js';
import { EnergySwingUp } from './swingup.js';
import { BENCHMARK } from './constants.js';
import { JointLimits, boundaryCurves, reachableInLimits } from './workspace.js';

/** @typedef {import('./model.js').Vec2} Vec2 */

export const Q_START = [30 * Math.PI / 180, 60 * Math.PI / 180];
const RETARGET_TOL = 1e-5;   // m; smaller pointer moves do not replan

/** The arm the settings describe. */
export function armFrom(s) {
  return new Arm({ l1: s.l1, l2: s.l2, m1: s.m1, m2: s.m2, g: s.g });
}

class Scene {
  /** @param {object} settings the live settings (SI) @param {(msg: string) => void} message */
  constructor(settings, message) {
    this.settings = settings;
    this.message = message;
    this.cursor = null;
    this.reset();
  }

  reset() {
    this.sim = new Simulator(armFrom(this.settings), null, { q0: Q_START, dt: 1e-3 });
    this.error = null;
  }

  /** Advance n physics steps of 1 ms; a diverging run stops the scene with a message instead of throwing. */
  step(n) {
    if (this.error || n <= 0) return;
    try {
      this.sim.step(n);
    } catch (e) {
      this.error = e.message;
      this.message(e.message);
    }
  }

  onMove(p) { this.cursor = p; }
  onDown(p) { this.cursor = p; }
  onUp(p) { this.cursor = p; }
  onCancel() {}

  /** The settings in names changed. @param {Set<string>} names */
  changed(names) {
    if (['l1', 'l2', 'm1', 'm2', 'g'].some((n) => names.has(n))) this.newArm();
  }

  newArm() {
    const sim = this.sim;
    sim.arm = armFrom(this.settings);
    if (sim.controller) sim.controller.reset(sim.arm, sim.t, sim.q, sim.qd);
  }

  /** What draw.js needs. */
  snapshot() {
    const sim = this.sim;
    return { arm: sim.arm, q: sim.q, qd: sim.qd, tau: sim.tau, t: sim.t, fContact: sim.fContact,
      phase: sim.controller ? sim.controller.phase : 'passive', cursor: this.cursor, error: this.error };
  }
}

/** Task 1: follow the pointer, with dynamics (computed torque along a quintic of tf s) or kinematically (N steps). */
export class FollowScene extends Scene {
  static title = 'follow';
  hint = 'move the pointer: the arm follows; out of reach it goes to the closest point';

  reset() {
    super.reset();
    this.aim = null;
    this.install();
  }

  install() {
    const s = this.settings, sim = this.sim;
    sim.controller = s.followMode === 'kinematic'
      ? new KinematicFollower({ target: this.aim, steps: s.steps })
      : new ComputedTorque({ target: this.aim, tf: s.tf });
    sim.controller.reset(sim.arm, sim.t, sim.q, sim.qd);
  }

  onMove(p) {
    super.onMove(p);
    if (this.aim === null || Math.hypot(p[0] - this.aim[0], p[1] - this.aim[1]) > RETARGET_TOL) {
      this.aim = [p[0], p[1]];
      const sim = this.sim;
      if (this.settings.followMode === 'kinematic') sim.controller.setTarget(sim.arm, this.aim, sim.t, sim.q);
      else sim.controller.setTarget(sim.arm, this.aim, sim.t, sim.q, sim.qd, this.settings.tf);
    }
  }

  onDown(p) { this.onMove(p); }

  onCancel() {
    const sim = this.sim;
    this.aim = sim.arm.fk(sim.q);
    this.install();
    this.message('follow: stopped; move the pointer to follow again');
  }

  changed(names) {
    if (['l1', 'l2', 'm1', 'm2', 'g', 'followMode'].some((n) => names.has(n))) {
      this.sim.arm = armFrom(this.settings);
      this.install();
    } else if (names.has('steps') && this.settings.followMode === 'kinematic') {
      this.sim.controller.steps = this.settings.steps;
    }
  }

  snapshot() {
    const snap = super.snapshot();
    const ctrl = this.sim.controller;
    snap.target = this.aim;
    snap.reached = this.aim ? ctrl.reached : null;
    return snap;
  }
}

/** Task 2: click a wall's two ends, then the point to push; the arm presses with F along the wall's normal. */
export class WallScene extends Scene {
  static title = 'wall';

  get hint() {
    return ['click the first end of the wall', 'click its second end', 'click the point to push on',
      `pushing with F = ${this.settings.force} N along the normal; click to start a new wall`][this.stage];
  }

  reset() {
    super.reset();
    this.stage = 0;
    this.a = this.b = this.point = null;
    this.hold();
  }

  hold() {
    const sim = this.sim;
    sim.env = null;
    sim.controller = new ComputedTorque({ q_goal: [...sim.q], tf: 0.2 });
    sim.controller.reset(sim.arm, sim.t, sim.q, sim.qd);
  }

  onDown(p) {
    super.onDown(p);
    if (this.stage === 3) { this.stage = 0; this.a = this.b = this.point = null; this.hold(); }
    if (this.stage === 0) { this.a = p; this.stage = 1; return; }
    if (this.stage === 1) {
      if (Math.hypot(p[0] - this.a[0], p[1] - this.a[1]) < 0.02) { this.message('wall: the two ends must differ'); return; }
      this.b = p; this.stage = 2; return;
    }
    this.point = p;
    this.startPush();
  }

  startPush() {
    const sim = this.sim;
    try {
      const wall = new Wall(this.a, this.b);
      wall.normal(sim.arm.base);   // throws when the base lies on the wall's line
      const ctrl = new WallPush({ wall, point: this.point, force: this.settings.force, tf: this.settings.tf });
      sim.env = new Env({ walls: [wall] });
      sim.controller = ctrl;
      ctrl.reset(sim.arm, sim.t, sim.q, sim.qd);
      this.point = wall.project(this.point);
      this.stage = 3;
    } catch (e) {
      this.message(`wall: ${e.message}`);
      this.stage = 0;
      this.a = this.b = this.point = null;
      this.hold();
    }
  }

  onCancel() {
    this.stage = 0;
    this.a = this.b = this.point = null;
    this.hold();
    this.message('wall: cleared');
  }

  changed(names) {
    if (names.has('force') && this.stage === 3) {
      try { this.sim.controller.setForce(this.settings.force); } catch (e) { this.message(e.message); }
    }
    if (['l1', 'l2', 'm1', 'm2', 'g'].some((n) => names.has(n))) {
      this.sim.arm = armFrom(this.settings);
      if (this.stage === 3) this.startPush(); else this.hold();
    }
  }

  snapshot() {
    const snap = super.snapshot();
    snap.wall = { a: this.a, b: this.b ?? (this.stage === 1 ? this.cursor : null), point: this.point, stage: this.stage };
    if (this.stage === 3) {
      const c = this.sim.controller;
      snap.wall.normal = c.normal;
      snap.wall.force = this.settings.force;
      snap.wall.measured = this.sim.fContact[0] * c.normal[0] + this.sim.fContact[1] * c.normal[1];
    }
    return snap;
  }
}

/** Task 3: a virtual spring at the end effector; drag and release it, or send it to a location. */
export class SpringScene extends Scene {
  static title = 'spring';

  get hint() {
    return this.settings.springMode === 'drag'
      ? 'press and drag the arm, then let go: it springs back to the equilibrium (the cross)'
      : 'click a location: the arm moves there in tf s, holds, then springs back';
  }

  get rest() { return [this.settings.restX, this.settings.restY]; }

  reset() {
    super.reset();
    this.install();
  }

  install() {
    const s = this.settings, sim = this.sim;
    sim.controller = new Impedance({ k: s.k, b: s.b, rest: this.rest, tf: s.tf, hold: 0.3 });
    sim.controller.reset(sim.arm, sim.t, sim.q, sim.qd);
  }

  onDown(p) {
    super.onDown(p);
    const sim = this.sim, ctrl = sim.controller;
    if (this.settings.springMode === 'location') ctrl.moveTo(sim.arm, p, sim.t, sim.q, sim.qd, this.settings.tf);
    else ctrl.drag(p);
  }

  onMove(p) {
    super.onMove(p);
    if (this.sim.controller.phase === 'drag') this.sim.controller.drag(p);
  }

  onUp(p) {
    super.onUp(p);
    if (this.sim.controller.phase === 'drag') this.sim.controller.release();
  }

  onCancel() { this.sim.controller.release(); }

  changed(names) {
    const ctrl = this.sim.controller;
    if (['l1', 'l2', 'm1', 'm2', 'g', 'springMode'].some((n) => names.has(n))) {
      this.sim.arm = armFrom(this.settings);
      this.install();
      return;
    }
    if (names.has('k') || names.has('b')) ctrl.setGains(this.settings.k, this.settings.b);
    if (names.has('restX') || names.has('restY')) ctrl.rest = this.rest;
    if (names.has('tf')) ctrl.tf = this.settings.tf;
  }

  snapshot() {
    const snap = super.snapshot();
    const ctrl = this.sim.controller;
    snap.rest = this.rest;
    snap.drag = ctrl.phase === 'drag' ? ctrl.dragTarget : null;
    snap.location = ctrl.phase === 'move' ? ctrl.reached : null;
    return snap;
  }
}

/** Task 4: the workspace under joint ranges and its exact boundary; the arm reaches for the pointer. */
export class WorkspaceScene extends Scene {
  static title = 'workspace';
  hint = 'set the joint ranges in the panel; move the pointer: green where the arm reaches it, red where not';

  reset() {
    super.reset();
    this.rebuild();
    this.reachable = null;
  }

  rebuild() {
    const s = this.settings;
    try {
      this.limits = new JointLimits([s.q1lo, s.q1hi], [s.q2lo, s.q2hi]);
    } catch (e) {
      this.message(e.message);
      this.limits = new JointLimits();
    }
    this.curves = boundaryCurves(this.sim.arm, this.limits);
    this.region = this.sampleRegion();
    const q = this.sim.q;
    this.sim.q = [JointLimits.fit(q[0], this.limits.q1) ?? this.limits.q1[0], JointLimits.fit(q[1], this.limits.q2) ?? this.limits.q2[0]];
  }

  /** Quadrilaterals of the joint-range box mapped to the plane (their union is the workspace). */
  sampleRegion(n = 36) {
    const [a1, b1] = this.limits.q1, [a2, b2] = this.limits.q2, quads = [];
    const arm = this.sim.arm;
    for (let i = 0; i < n; i++) {
      for (let j = 0; j < n; j++) {
        const q1 = a1 + (b1 - a1) * i / n, q1n = a1 + (b1 - a1) * (i + 1) / n;
        const q2 = a2 + (b2 - a2) * j / n, q2n = a2 + (b2 - a2) * (j + 1) / n;
        quads.push([arm.fk([q1, q2]), arm.fk([q1n, q2]), arm.fk([q1n, q2n]), arm.fk([q1, q2n])]);
      }
    }
    return quads;
  }

  step() {}   // kinematic: the pose is set by the pointer

  onMove(p) {
    super.onMove(p);
    const q = reachableInLimits(this.sim.arm, p, this.limits);
    this.reachable = q !== null;
    if (q) { this.sim.q = q; this.sim.qd = [0, 0]; }
  }

  onDown(p) { this.onMove(p); }

  changed(names) {
    if (['l1', 'l2', 'm1', 'm2', 'g'].some((n) => names.has(n))) this.sim.arm = armFrom(this.settings);
    this.rebuild();
  }

  snapshot() {
    const snap = super.snapshot();
    snap.phase = 'kinematic';
    snap.workspace = { curves: this.curves, region: this.region, reachable: this.reachable };
    return snap;
  }
}

/** Length of the swing-up scene's push (s): a pulse of horizontal force at the tip. */
export const PUSH_TIME = 0.1;
const PUSH_SHOWN = 0.6;

/**
 * A controller with the motor limits applied to its torque, plus the pushes of the swing-up scene: while a push
 * lasts, its horizontal tip force f adds J(q)^T f to the joints (on the passive joint too: the push is not a
 * motor). The simulator runs without limits of its own, so that the push is not clipped away.
 */
export class Pushed extends Controller {
  /** @param {Controller} inner @param {Vec2} limits motor torque limits (N m), 0 for a passive joint */
  constructor(inner, limits) {
    super(null);
    this.inner = inner;
    this.limits = [limits[0], limits[1]];
    /** @type {{t0: number, t1: number, f: Vec2}[]} */
    this.pushes = [];
    this.motor = [0, 0];
  }

  get phase() { return this.inner.phase; }
  set phase(v) {}  // eslint-disable-line no-unused-vars

  /** Push the tip with force f (N) from t for PUSH_TIME s. */
  push(t, f) {
    this.pushes = this.pushes.filter((p) => p.t1 > t);   // (the ones over)
    this.pushes.push({ t0: t, t1: t + PUSH_TIME - 1e-9, f: [f[0], f[1]] });
  }

  /** The push force at t (N). */
  force(t) {
    const f = [0, 0];
    for (const p of this.pushes) if (t >= p.t0 && t < p.t1) { f[0] += p.f[0]; f[1] += p.f[1]; }
    return f;
  }

  reset(arm, t, q, qd) { this.inner.reset(arm, t, q, qd); }

  torque(arm, t, q, qd, fContact, dt) {
    const tau = this.inner.torque(arm, t, q, qd, fContact, dt), lim = this.limits;
    this.motor = [Math.min(Math.max(tau[0], -lim[0]), lim[0]), Math.min(Math.max(tau[1], -lim[1]), lim[1])];
    const f = this.force(t);
    if (f[0] === 0 && f[1] === 0) return [...this.motor];
    const jtf = arm.jtForce(q, f);
    return [this.motor[0] + jtf[0], this.motor[1] + jtf[1]];
  }
}

/** The swing-up of the benchmark's acrobot or pendubot from hanging, an LQR balance on top; a click pushes. */
export class SwingUpScene extends Scene {
  static title = 'swing-up';

  get hint() {
    const other = this.settings.swingSystem === 'acrobot' ? 'pendubot' : 'acrobot';
    return `${this.settings.swingSystem}: it swings up past the dashed line and balances; click or tap to push it `
      + `(away from the pointer); Tab: the ${other}`;
  }

  reset() {
    const s = this.settings;
    this.arm = new Arm(BENCHMARK.arm);
    this.ctrl = new EnergySwingUp({ system: s.swingSystem });
    this.limits = BENCHMARK.systems[s.swingSystem];
    this.sim = new Simulator(this.arm, new Pushed(this.ctrl, this.limits),
      { q0: BENCHMARK.q0, dt: 1e-3, controlDt: BENCHMARK.dt });
    this.error = null;
    this.lastPush = null;
  }

  /** The goal line's height above the shoulder (m). */
  get lineHeight() { return BENCHMARK.height * (this.arm.l1 + this.arm.l2); }

  /** Is the tip above the line? */
  get up() { return this.arm.fk(this.sim.q)[1] - this.arm.base[1] > this.lineHeight; }

  onDown(p) {
    super.onDown(p);
    const sim = this.sim, tip = this.arm.fk(sim.q);
    const dir = p[0] <= tip[0] ? 1 : -1;   // away from the pointer
    const f = [dir * this.settings.push, 0];
    sim.controller.push(sim.t, f);
    this.lastPush = { t: sim.t, f, at: tip };
  }

  /** Tab: the other system, from hanging again. */
  toggle() { return this.settings.swingSystem === 'acrobot' ? 'pendubot' : 'acrobot'; }

  changed(names) {
    if (names.has('swingSystem')) this.reset();
  }

  newArm() {}

  snapshot() {
    const snap = super.snapshot();
    const sim = this.sim, ctrl = this.ctrl;
    const [kin, pot] = this.arm.energy(sim.q, sim.qd);
    // The push is drawn for PUSH_SHOWN s (it lasts PUSH_TIME, too short to see), at the tip as it moves.
    const last = this.lastPush, shown = last && sim.t - last.t < PUSH_SHOWN;
    snap.swingup = {
      system: this.settings.swingSystem, passive: this.limits[0] === 0 ? 0 : 1, line: this.lineHeight,
      energy: kin + pot, eUp: ctrl.E_up, up: this.up, motor: sim.controller.motor,
      push: shown ? { f: last.f, at: this.arm.fk(sim.q), active: sim.t - last.t < PUSH_TIME } : null,
      costToGo: ctrl.costToGo(sim.q, sim.qd), rho: ctrl.rho,
    };
    return snap;
  }
}

/** The scenes, in tab order (one table for the tabs, the keys and the tests). */
export const SCENES = { follow: FollowScene, wall: WallScene, spring: SpringScene, workspace: WorkspaceScene,
  swingup: SwingUpScene };
