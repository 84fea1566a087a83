// The page: tabs, panel, pointer input, the fixed-step clock and the frame loop.
// Physics runs at 1 ms steps taken out of the real time that passed (FixedClock); drawing runs at
// whatever rate requestAnimationFrame gives, so a motion of tf seconds takes tf seconds at any frame rate.
import { FixedClock } from './clock.js';
import { wrapAngle } from './model.js';
import { View } from './view.js';
import { drawFrame } from './draw.js';
import { SCENES } from './scenes.js';
import { PARAMS, PARAM_BY_NAME, defaultSettings, fromDisplay, toDisplay } from './params.js';

const DT = 1e-3;
const canvas = /** @type {HTMLCanvasElement} */ (document.getElementById('canvas'));
const ctx = canvas.getContext('2d');
const hud = document.getElementById('hud');
const hintEl = document.getElementById('hint');
const statusEl = document.getElementById('status');
const form = document.getElementById('params');

const settings = defaultSettings();
const clock = new FixedClock(DT, 0.25);
let messageText = '', messageUntil = 0;
const message = (text) => { messageText = text; messageUntil = performance.now() + 4000; };

let sceneName = new URLSearchParams(location.search).get('scene') || location.hash.slice(1) || 'follow';
if (!(sceneName in SCENES)) sceneName = 'follow';
let scene = new SCENES[sceneName](settings, message);
let view = null, paused = false;
const stats = { frames: 0, steps: 0, fps: 0, lastFpsT: performance.now(), lastFpsFrames: 0 };

// ------------------------------------------------------------------ layout
function resize() {
  const rect = canvas.getBoundingClientRect();
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.round(rect.width * dpr);
  canvas.height = Math.round(rect.height * dpr);
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  const arm = scene.sim.arm;
  view = new View(rect.width, rect.height, 1.08 * (arm.l1 + arm.l2), arm.base);
}
window.addEventListener('resize', resize);

// ------------------------------------------------------------------ tabs and panel
const tabs = document.getElementById('tabs');
for (const name of Object.keys(SCENES)) {
  const b = document.createElement('button');
  b.type = 'button';
  b.textContent = SCENES[name].title;
  b.dataset.scene = name;
  b.addEventListener('click', () => setScene(name));
  tabs.appendChild(b);
}

function buildPanel() {
  form.replaceChildren();
  for (const p of PARAMS) {
    if (p.scenes && !p.scenes.includes(sceneName)) continue;
    if (p.when && !p.when({ ...settings, scene: sceneName })) continue;
    const id = `param-${p.name}`;
    const label = document.createElement('label');
    label.htmlFor = id;
    label.textContent = p.unit ? `${p.label} (${p.unit})` : p.label;
    let input;
    if (p.choices) {
      input = document.createElement('select');
      for (const c of p.choices) input.add(new Option(c, c));
    } else {
      input = document.createElement('input');
      input.type = 'number';
      input.step = String(p.step);
      input.min = String(p.lo);
      input.max = String(p.hi);
    }
    input.id = id;
    input.name = p.name;
    input.value = String(toDisplay(p, settings[p.name]));
    input.addEventListener('change', () => set(p.name, input.value, true));
    form.append(label, input);
  }
  for (const b of tabs.children) b.setAttribute('aria-pressed', String(b.dataset.scene === sceneName));
}

/** Set a live parameter from its display value (as the panel does); returns the SI value stored. */
function set(name, shown, fromPanel = false) {
  const p = PARAM_BY_NAME[name];
  if (!p) throw new RangeError(`no parameter ${name}; the parameters are ${PARAMS.map((q) => q.name).join(', ')}`);
  const v = fromDisplay(p, shown);
  if (v === null) { message(`${p.label}: not a number: ${shown}`); return settings[name]; }
  settings[name] = v;
  const input = form.elements.namedItem(name);
  if (input && (!fromPanel || String(toDisplay(p, v)) !== input.value)) input.value = String(toDisplay(p, v));
  try {
    scene.changed(new Set([name]));
  } catch (e) {
    message(e.message);
  }
  if (['l1', 'l2'].includes(name)) resize();
  if (PARAMS.some((q) => q.when) && p.choices) buildPanel();   // a mode shows and hides its rows
  return v;
}

function setScene(name) {
  if (!(name in SCENES)) throw new RangeError(`scene must be one of ${Object.keys(SCENES).join(', ')}, got ${name}`);
  sceneName = name;
  scene = new SCENES[name](settings, message);
  history.replaceState(null, '', `#${name}`);
  buildPanel();
  resize();
  clock.start(performance.now());
}

window.addEventListener('hashchange', () => {
  const name = location.hash.slice(1);
  if (name in SCENES && name !== sceneName) setScene(name);
});

// ------------------------------------------------------------------ input (mouse, pen and touch alike)
const world = (e) => {
  const r = canvas.getBoundingClientRect();
  return view.toWorld(e.clientX - r.left, e.clientY - r.top);
};
canvas.addEventListener('pointerdown', (e) => {
  if (e.button !== 0) return;
  try {
    canvas.setPointerCapture(e.pointerId);   // keep the drag when the pointer leaves the canvas
  } catch {
    // (a pointer the browser no longer tracks: nothing to capture)
  }
  scene.onDown(world(e));
  e.preventDefault();
});
canvas.addEventListener('pointermove', (e) => scene.onMove(world(e)));
canvas.addEventListener('pointerup', (e) => scene.onUp(world(e)));
canvas.addEventListener('pointercancel', () => scene.onCancel());
canvas.addEventListener('contextmenu', (e) => e.preventDefault());

// One table of keys; an action that returns false leaves the key to the browser (Tab moves the focus elsewhere).
const KEYS = {
  Escape: () => scene.onCancel(),
  r: () => setScene(sceneName),
  ' ': () => { paused = !paused; clock.start(performance.now()); },
  Tab: () => {
    if (!scene.toggle) return false;
    set('swingSystem', scene.toggle());
    return true;
  },
};
window.addEventListener('keydown', (e) => {
  if (e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
  const action = KEYS[e.key];
  if (action && action() !== false) e.preventDefault();
});

// ------------------------------------------------------------------ HUD
const deg = (x) => (x * 180 / Math.PI).toFixed(1).padStart(7);
const num = (x, d = 2) => x.toFixed(d).padStart(8);

function drawHud(s) {
  const [kin, pot] = s.arm.energy(s.q, s.qd);
  const tip = s.arm.fk(s.q);
  const f = s.fContact;
  const lines = [
    `t ${s.t.toFixed(2).padStart(8)} s   ${s.phase}${paused ? '  (paused)' : ''}`,
    `q1 ${deg(s.q[0])}°   q2 ${deg(s.q[1])}°`,
    `τ1 ${num(s.tau[0])} N m   τ2 ${num(s.tau[1])} N m`,
    `tip (${tip[0].toFixed(3)}, ${tip[1].toFixed(3)}) m`,
    `E ${num(kin + pot)} J (K ${kin.toFixed(2)}, P ${pot.toFixed(2)})`,
  ];
  if (s.swingup) {
    const sw = s.swingup;
    lines[1] = `q1 ${deg(wrapAngle(s.q[0]))}°   q2 ${deg(wrapAngle(s.q[1]))}°   (wrapped)`;
    lines[3] = `${sw.system}: joint ${sw.passive + 1} passive   tip ${sw.up ? 'above' : 'below'} the line`;
    lines[4] = `E ${num(sw.energy, 3)} J   E_up ${num(sw.eUp, 3)} J   (E - E_up ${(sw.energy - sw.eUp).toFixed(3)})`;
    lines.push(`motor τ${2 - sw.passive} ${num(sw.motor[1 - sw.passive])} N m${sw.push && sw.push.active ? '   (pushed)' : ''}`);
  }
  if (s.wall) lines.push(`F on wall ${num(Math.hypot(f[0], f[1]))} N`);
  if (s.wall && s.wall.measured !== undefined) lines.push(`F normal ${num(s.wall.measured)} N (set ${s.wall.force} N)`);
  hud.textContent = lines.join('\n');
  const now = performance.now();
  hintEl.textContent = now < messageUntil ? messageText : (s.error ?? scene.hint);
  const ctl = scene.sim.controlSteps > 1 ? `, control every ${(scene.sim.controlDt * 1e3).toFixed(0)} ms` : "";
  statusEl.textContent = `${stats.fps.toFixed(0)} fps · physics 1 ms RK4${ctl}`;
}

// ------------------------------------------------------------------ the loop
function frame(now) {
  const n = clock.advance(now);
  if (!paused) {
    scene.step(n);
    stats.steps += n;
  }
  render();
  stats.frames += 1;
  if (now - stats.lastFpsT > 500) {
    stats.fps = (1000 * (stats.frames - stats.lastFpsFrames)) / (now - stats.lastFpsT);
    stats.lastFpsT = now; stats.lastFpsFrames = stats.frames;
  }
  requestAnimationFrame(frame);
}

function render() {
  const snap = scene.snapshot();
  drawFrame(ctx, view, snap);
  drawHud(snap);
}

// For tests and the curious: the live state, and a timing of one frame's work.
window.twolinkLab = {
  get scene() { return scene; },
  get sceneName() { return sceneName; },
  settings,
  set,
  setScene,
  stats,
  get view() { return view; },
  /** Screen (client) coordinates of a world point, for scripted pointer events. */
  clientPoint(p) {
    const r = canvas.getBoundingClientRect(), [x, y] = view.toScreen(p);
    return [r.left + x, r.top + y];
  },
  /**
   * Milliseconds per frame (1/60 s of physics plus drawing) over n frames. Each frame reads one pixel back,
   * which makes the browser finish drawing it (canvas calls are otherwise deferred); the mean comes from the
   * total time, since performance.now() is coarsened to 0.1 ms in most browsers.
   */
  benchFrame(n = 300) {
    const times = [];
    const start = performance.now();
    for (let i = 0; i < n; i++) {
      const t0 = performance.now();
      scene.step(i % 3 === 2 ? 16 : 17);   // 16.67 steps of 1 ms per frame on average
      render();
      ctx.getImageData(0, 0, 1, 1);
      times.push(performance.now() - t0);
    }
    const mean = (performance.now() - start) / n;
    times.sort((a, b) => a - b);
    return { mean, median: times[n >> 1], p95: times[Math.floor(0.95 * n)],
      width: view.width, height: view.height };
  },
};

// The link to the documentation works where `make docs` puts the page, at lab/ of the site.
if (!/\/lab\/(index\.html)?$/.test(location.pathname)) document.getElementById('docs-link').hidden = true;

buildPanel();
resize();
clock.start(performance.now());
requestAnimationFrame(frame);
