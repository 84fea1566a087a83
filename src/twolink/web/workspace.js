// The workspace under joint ranges: which points are reachable and the exact boundary, made of the
// arcs where a joint sits at a limit or the arm is stretched or folded (twolink.workspace.boundary).
import { wrapAngle } from './model.js';

/** @typedef {import('./model.js').Vec2} Vec2 */

/** Joint ranges (rad), q2 relative. */
export class JointLimits {
  /** @param {Vec2} q1 [lo, hi] @param {Vec2} q2 [lo, hi] */
  constructor(q1 = [-Math.PI, Math.PI], q2 = [-Math.PI, Math.PI]) {
    for (const [name, r] of [['q1', q1], ['q2', q2]]) {
      if (!(r[0] < r[1]) || r[1] - r[0] > 2 * Math.PI + 1e-12) {
        throw new RangeError(`${name} range must have lo < hi and span at most 2 pi, got [${r}]`);
      }
    }
    this.q1 = [q1[0], q1[1]];
    this.q2 = [q2[0], q2[1]];
  }

  /** The angle a, shifted by whole turns into [lo, hi] if it fits, else null. */
  static fit(a, [lo, hi]) {
    const x = lo + wrapAngle(a - lo + Math.PI) + Math.PI;  // in [lo, lo + 2 pi)
    return x <= hi + 1e-12 ? x : null;
  }
}

/** Joint angles reaching p inside the limits, or null. @param {import('./model.js').Arm} arm @param {Vec2} p */
export function reachableInLimits(arm, p, limits) {
  let t;
  try { t = arm._elbowTerms(p); } catch { return null; }
  for (const s of [t.s2, -t.s2]) {
    const q = arm._ikFrom(t.c2, s, t.k1, t.dx, t.dy);
    const q1 = JointLimits.fit(q[0], limits.q1), q2 = JointLimits.fit(q[1], limits.q2);
    if (q1 !== null && q2 !== null) return [q1, q2];
  }
  return null;
}

/**
 * The boundary of the workspace as polylines (m): every candidate arc (a joint at a limit, the stretched
 * and folded poses) cut down to the pieces that have reachable points on one side only.
 * @param {import('./model.js').Arm} arm @param {JointLimits} limits @param {number} [n] samples per arc
 * @returns {Vec2[][]}
 */
export function boundaryCurves(arm, limits, n = 240) {
  const arcs = [];
  const [a1, b1] = limits.q1, [a2, b2] = limits.q2;
  const sweepQ1 = (q2) => (s) => [a1 + (b1 - a1) * s, q2];
  const sweepQ2 = (q1) => (s) => [q1, a2 + (b2 - a2) * s];
  arcs.push(sweepQ1(a2), sweepQ1(b2), sweepQ2(a1), sweepQ2(b1));
  for (const q2 of [0, Math.PI, -Math.PI]) if (q2 > a2 && q2 < b2) arcs.push(sweepQ1(q2));
  const eps = 1e-4 * (arm.l1 + arm.l2);
  const out = [];
  for (const arc of arcs) {
    let piece = [];
    for (let i = 0; i <= n; i++) {
      const q = arc(i / n);
      const p = arm.fk(q);
      const qa = arc(Math.min(i + 0.5, n) / n), qb = arc(Math.max(i - 0.5, 0) / n);
      const pa = arm.fk(qa), pb = arm.fk(qb);
      let tx = pa[0] - pb[0], ty = pa[1] - pb[1];
      const tl = Math.hypot(tx, ty);
      let onBoundary = true;
      if (tl > 0) {
        tx /= tl; ty /= tl;
        const left = reachableInLimits(arm, [p[0] - ty * eps, p[1] + tx * eps], limits);
        const right = reachableInLimits(arm, [p[0] + ty * eps, p[1] - tx * eps], limits);
        onBoundary = !(left && right);
      }
      if (onBoundary) piece.push(p);
      else if (piece.length) { if (piece.length > 1) out.push(piece); piece = []; }
    }
    if (piece.length > 1) out.push(piece);
  }
  return out;
}
