// The page's live parameters: one table for the panel, the scenes and the tests (as the pygame lab's
// settings.PARAMS). Values are SI with radians; angles are shown in degrees, converted here only.

export const DEG = Math.PI / 180;

/**
 * @typedef {object} Param
 * @property {string} name key in the settings object
 * @property {string} label panel label
 * @property {string} unit display unit
 * @property {number} [lo] smallest display value
 * @property {number} [hi] largest display value
 * @property {number} [step] panel step (display units)
 * @property {boolean} [degrees] stored in rad, shown in deg
 * @property {string[]} [choices] a choice instead of a number
 * @property {string[]|null} scenes where the panel shows it (null: every scene)
 * @property {(s: object) => boolean} [when] shown only while this holds for the settings
 */

const ARM_SCENES = ['follow', 'wall', 'spring', 'workspace'];

/** @type {Param[]} */
export const PARAMS = [
  { name: 'followMode', label: 'mode', unit: '', choices: ['dynamic', 'kinematic'], scenes: ['follow'] },
  { name: 'springMode', label: 'mode', unit: '', choices: ['drag', 'location'], scenes: ['spring'] },
  { name: 'tf', label: 'tf (motion time)', unit: 's', lo: 0.05, hi: 30, step: 0.05, scenes: ['follow', 'wall', 'spring'],
    when: (s) => s.followMode === 'dynamic' || s.scene !== 'follow' },
  { name: 'steps', label: 'N (kinematic steps)', unit: '', lo: 1, hi: 2000, step: 1, scenes: ['follow'],
    when: (s) => s.followMode === 'kinematic' },
  { name: 'force', label: 'F (push force)', unit: 'N', lo: 0.5, hi: 200, step: 0.5, scenes: ['wall'] },
  { name: 'k', label: 'k (stiffness)', unit: 'N/m', lo: 0, hi: 10000, step: 10, scenes: ['spring'] },
  { name: 'b', label: 'b (damping)', unit: 'N s/m', lo: 0, hi: 300, step: 1, scenes: ['spring'] },
  { name: 'restX', label: 'equilibrium x', unit: 'm', lo: -5, hi: 5, step: 0.05, scenes: ['spring'] },
  { name: 'restY', label: 'equilibrium y', unit: 'm', lo: -5, hi: 5, step: 0.05, scenes: ['spring'] },
  { name: 'q1lo', label: 'q1 from', unit: 'deg', lo: -360, hi: 360, step: 5, degrees: true, scenes: ['workspace'] },
  { name: 'q1hi', label: 'q1 to', unit: 'deg', lo: -360, hi: 360, step: 5, degrees: true, scenes: ['workspace'] },
  { name: 'q2lo', label: 'q2 from', unit: 'deg', lo: -360, hi: 360, step: 5, degrees: true, scenes: ['workspace'] },
  { name: 'q2hi', label: 'q2 to', unit: 'deg', lo: -360, hi: 360, step: 5, degrees: true, scenes: ['workspace'] },
  { name: 'swingSystem', label: 'system (Tab)', unit: '', choices: ['acrobot', 'pendubot'], scenes: ['swingup'] },
  { name: 'push', label: 'push (tip force for 0.1 s)', unit: 'N', lo: 0, hi: 20, step: 0.1, scenes: ['swingup'] },
  // The swing-up scene runs the benchmark's arm as it is: its gains and region of attraction are the package's.
  { name: 'l1', label: 'l1 (link 1)', unit: 'm', lo: 0.1, hi: 3, step: 0.05, scenes: ARM_SCENES },
  { name: 'l2', label: 'l2 (link 2)', unit: 'm', lo: 0.1, hi: 3, step: 0.05, scenes: ARM_SCENES },
  { name: 'm1', label: 'm1 (link 1)', unit: 'kg', lo: 0.1, hi: 20, step: 0.1, scenes: ARM_SCENES },
  { name: 'm2', label: 'm2 (link 2)', unit: 'kg', lo: 0.1, hi: 20, step: 0.1, scenes: ARM_SCENES },
  { name: 'g', label: 'g (gravity)', unit: 'm/s²', lo: 0, hi: 30, step: 0.01, scenes: ARM_SCENES },
];

export const PARAM_BY_NAME = Object.fromEntries(PARAMS.map((p) => [p.name, p]));

/** The defaults, SI (the pygame lab's Settings). */
export function defaultSettings() {
  return {
    followMode: 'dynamic', springMode: 'drag', tf: 1.0, steps: 60, force: 20.0, k: 1000.0, b: 30.0,
    restX: 1.0, restY: 0.6, q1lo: 35 * DEG, q1hi: 145 * DEG, q2lo: 35 * DEG, q2hi: 145 * DEG,
    l1: 1.0, l2: 0.7, m1: 1.0, m2: 1.0, g: 9.81, swingSystem: 'acrobot', push: 0.5,
  };
}

/** A display value -> SI, clamped into the row's range. @param {Param} p @param {number|string} shown */
export function fromDisplay(p, shown) {
  if (p.choices) return p.choices.includes(shown) ? shown : p.choices[0];
  let v = Number(shown);
  if (!Number.isFinite(v)) return null;
  v = Math.min(Math.max(v, p.lo), p.hi);
  if (p.name === 'steps') v = Math.round(v);
  return p.degrees ? v * DEG : v;
}

/** SI -> the display value. @param {Param} p @param {number|string} value */
export function toDisplay(p, value) {
  if (p.choices) return value;
  const v = p.degrees ? value / DEG : value;
  return Number(v.toFixed(6));
}
