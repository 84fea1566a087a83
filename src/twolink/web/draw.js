// Draws a scene's snapshot on a 2D canvas. Reads the snapshot only; all conversions through View.

const COLORS = {
  bg: '#f7f7f4', grid: '#e3e3dc', annulus: 'rgba(60, 110, 200, 0.07)', link1: '#2b5d9c', link2: '#3f86c9',
  joint: '#1d2b3a', tip: '#d9480f', target: '#2f9e44', dash: '#868e96', wall: '#495057', force: '#c92a2a',
  spring: '#7048e8', torque: 'rgba(230, 119, 0, 0.85)', region: 'rgba(47, 158, 68, 0.16)', boundary: '#2f9e44',
  bad: '#e03131', line: '#2f9e44', energy: '#f08c00', push: '#c2255c', passive: '#ffffff',
};

function line(ctx, view, a, b) {
  const [x0, y0] = view.toScreen(a), [x1, y1] = view.toScreen(b);
  ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
}

function dot(ctx, view, p, r, fill) {
  const [x, y] = view.toScreen(p);
  ctx.beginPath(); ctx.arc(x, y, r, 0, 2 * Math.PI); ctx.fillStyle = fill; ctx.fill();
}

function arrow(ctx, view, from, vec, pxPerUnit, color, label) {
  const [x0, y0] = view.toScreen(from);
  const x1 = x0 + vec[0] * pxPerUnit, y1 = y0 - vec[1] * pxPerUnit;
  const len = Math.hypot(x1 - x0, y1 - y0);
  if (len < 2) return;
  ctx.strokeStyle = color; ctx.fillStyle = color; ctx.lineWidth = 3;
  ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
  const ux = (x1 - x0) / len, uy = (y1 - y0) / len;
  ctx.beginPath(); ctx.moveTo(x1, y1);
  ctx.lineTo(x1 - 12 * ux + 6 * uy, y1 - 12 * uy - 6 * ux); ctx.lineTo(x1 - 12 * ux - 6 * uy, y1 - 12 * uy + 6 * ux);
  ctx.closePath(); ctx.fill();
  if (label) { ctx.font = '14px system-ui, sans-serif'; ctx.fillText(label, x1 + 6, y1 - 6); }
}

/** A torque as an arc around a joint: its angle grows with |tau|, its arrow head shows the sign. */
function torqueArc(ctx, view, p, tau, scale) {
  const [x, y] = view.toScreen(p);
  const sweep = Math.max(-1.8 * Math.PI, Math.min(1.8 * Math.PI, tau * scale));
  if (Math.abs(sweep) < 0.05) return;
  ctx.strokeStyle = COLORS.torque; ctx.lineWidth = 3;
  ctx.beginPath(); ctx.arc(x, y, 26, -Math.PI / 2, -Math.PI / 2 - sweep, sweep > 0); ctx.stroke();
  const end = -Math.PI / 2 - sweep, hx = x + 26 * Math.cos(end), hy = y + 26 * Math.sin(end);
  const dir = sweep > 0 ? -1 : 1;   // counter-clockwise on screen for a positive torque
  const tx = -Math.sin(end) * dir, ty = Math.cos(end) * dir;
  ctx.fillStyle = COLORS.torque;
  ctx.beginPath(); ctx.moveTo(hx + 9 * tx, hy + 9 * ty);
  ctx.lineTo(hx - 5 * Math.cos(end), hy - 5 * Math.sin(end)); ctx.lineTo(hx + 5 * Math.cos(end), hy + 5 * Math.sin(end));
  ctx.closePath(); ctx.fill();
}

function grid(ctx, view, w, h) {
  ctx.fillStyle = COLORS.bg; ctx.fillRect(0, 0, w, h);
  ctx.strokeStyle = COLORS.grid; ctx.lineWidth = 1;
  const [xa, ya] = view.toWorld(0, h), [xb, yb] = view.toWorld(w, 0);
  const stepM = view.scale > 150 ? 0.1 : 0.5;
  ctx.beginPath();
  for (let x = Math.ceil(xa / stepM) * stepM; x <= xb; x += stepM) { const [sx] = view.toScreen([x, 0]); ctx.moveTo(sx, 0); ctx.lineTo(sx, h); }
  for (let y = Math.ceil(ya / stepM) * stepM; y <= yb; y += stepM) { const [, sy] = view.toScreen([0, y]); ctx.moveTo(0, sy); ctx.lineTo(w, sy); }
  ctx.stroke();
}

function annulus(ctx, view, arm) {
  const [lo, hi] = arm.reach, [x, y] = view.toScreen(arm.base);
  ctx.fillStyle = COLORS.annulus;
  ctx.beginPath(); ctx.arc(x, y, hi * view.scale, 0, 2 * Math.PI); ctx.arc(x, y, lo * view.scale, 0, 2 * Math.PI, true); ctx.fill();
}

function polyline(ctx, view, pts) {
  ctx.beginPath();
  pts.forEach((p, i) => { const [x, y] = view.toScreen(p); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
  ctx.stroke();
}

/** The swing-up's goal: a dashed line at 0.9 (l1 + l2) above the shoulder, green while the tip is above it. */
function goalLine(ctx, view, arm, sw, w) {
  const [, y] = view.toScreen([0, arm.base[1] + sw.line]);
  ctx.strokeStyle = COLORS.line; ctx.lineWidth = sw.up ? 3 : 1.5; ctx.setLineDash([10, 7]);
  ctx.beginPath(); ctx.moveTo(0, y); ctx.lineTo(w, y); ctx.stroke(); ctx.setLineDash([]);
  ctx.fillStyle = COLORS.line; ctx.font = '14px system-ui, sans-serif'; ctx.textAlign = 'right';
  ctx.fillText(`0.9 (l1 + l2) = ${sw.line.toFixed(2)} m above the shoulder${sw.up ? ': up' : ''}`, w - 12, y - 8);
  ctx.textAlign = 'left';
}

/** The swing-up's arm marks: the passive joint as an open ring, the motor's torque arc, the push, the energy bar. */
function swingupArm(ctx, view, arm, s, pts) {
  const sw = s.swingup, joint = pts[sw.passive];
  const [jx, jy] = view.toScreen(joint);
  ctx.fillStyle = COLORS.passive; ctx.strokeStyle = COLORS.joint; ctx.lineWidth = 3;
  ctx.beginPath(); ctx.arc(jx, jy, 9, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
  ctx.fillStyle = COLORS.joint; ctx.font = '13px system-ui, sans-serif';
  ctx.fillText('passive', jx + 14, jy + 18);
  const active = 1 - sw.passive;
  torqueArc(ctx, view, pts[active], sw.motor[active], 1.5 / 6);
  if (sw.push) {
    const f = sw.push.f, n = Math.max(Math.hypot(f[0], f[1]), 1e-9), px = 90 / view.scale;
    ctx.globalAlpha = sw.push.active ? 1 : 0.45;
    arrow(ctx, view, [sw.push.at[0] - (f[0] / n) * (px + 8 / view.scale), sw.push.at[1] - (f[1] / n) * px], f, 90 / n,
      COLORS.push, `push ${n.toFixed(1)} N`);
    ctx.globalAlpha = 1;
  }
  // Energy against the upright energy: a bar at the right, the upright energy a line across it.
  const x = view.width - 150, top = 220, h = 220, full = 1.5 * sw.eUp;
  const frac = Math.min(Math.max(sw.energy / full, 0), 1);
  ctx.fillStyle = 'rgba(240, 140, 0, 0.12)'; ctx.fillRect(x, top, 22, h);
  ctx.fillStyle = COLORS.energy; ctx.fillRect(x, top + h * (1 - frac), 22, h * frac);
  const yUp = top + h * (1 - sw.eUp / full);
  ctx.strokeStyle = COLORS.joint; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(x - 6, yUp); ctx.lineTo(x + 28, yUp); ctx.stroke();
  ctx.fillStyle = COLORS.joint; ctx.font = '13px system-ui, sans-serif';
  ctx.fillText(`E_up ${sw.eUp.toFixed(2)} J`, x + 32, yUp + 4);
  ctx.textAlign = 'right';
  ctx.fillText(`E ${sw.energy.toFixed(2)} J`, x - 8, top + h * (1 - frac) + 4);
  ctx.textAlign = 'left';
  ctx.fillText('energy', x - 4, top + h + 18);
}

/**
 * Draw one frame.
 * @param {CanvasRenderingContext2D} ctx @param {import('./view.js').View} view @param {object} s a scene snapshot
 */
export function drawFrame(ctx, view, s) {
  const w = view.width, h = view.height, arm = s.arm;
  grid(ctx, view, w, h);
  if (s.workspace) {
    ctx.fillStyle = COLORS.region;
    for (const quad of s.workspace.region) {
      ctx.beginPath();
      quad.forEach((p, i) => { const [x, y] = view.toScreen(p); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
      ctx.closePath(); ctx.fill();
    }
    ctx.strokeStyle = COLORS.boundary; ctx.lineWidth = 2.5;
    for (const c of s.workspace.curves) polyline(ctx, view, c);
  } else {
    annulus(ctx, view, arm);
  }
  if (s.swingup) goalLine(ctx, view, arm, s.swingup, w);
  if (s.wall && s.wall.a) {
    const { a, b } = s.wall;
    if (b) {
      ctx.strokeStyle = COLORS.wall; ctx.lineWidth = 6; line(ctx, view, a, b);
      if (s.wall.normal) {   // hatching on the wall's far side
        const n = s.wall.normal, len = Math.hypot(b[0] - a[0], b[1] - a[1]);
        ctx.lineWidth = 1.5;
        for (let i = 0; i <= len / 0.05; i++) {
          const f = (i * 0.05) / len, p = [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f];
          line(ctx, view, p, [p[0] + 0.04 * n[0] + 0.02 * (b[0] - a[0]) / len, p[1] + 0.04 * n[1] + 0.02 * (b[1] - a[1]) / len]);
        }
      }
    }
    dot(ctx, view, a, 5, COLORS.wall);
  }
  if (s.rest) {   // the spring: a zigzag from the tip to the equilibrium
    const [rx, ry] = view.toScreen(s.rest);
    ctx.strokeStyle = COLORS.spring; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(rx - 9, ry - 9); ctx.lineTo(rx + 9, ry + 9); ctx.moveTo(rx - 9, ry + 9); ctx.lineTo(rx + 9, ry - 9); ctx.stroke();
    const tip = arm.fk(s.q), [tx, ty] = view.toScreen(tip), dx = rx - tx, dy = ry - ty, L = Math.hypot(dx, dy);
    if (L > 4) {
      ctx.beginPath(); ctx.moveTo(tx, ty);
      for (let i = 1; i < 16; i++) {
        const f = i / 16, side = (i % 2 ? 1 : -1) * 7;
        ctx.lineTo(tx + dx * f - (dy / L) * side, ty + dy * f + (dx / L) * side);
      }
      ctx.lineTo(rx, ry); ctx.globalAlpha = 0.7; ctx.stroke(); ctx.globalAlpha = 1;
    }
    if (s.drag) { ctx.setLineDash([6, 5]); ctx.strokeStyle = COLORS.dash; line(ctx, view, tip, s.drag); ctx.setLineDash([]); dot(ctx, view, s.drag, 5, COLORS.spring); }
    if (s.location) dot(ctx, view, s.location, 6, COLORS.target);
  }
  // The arm.
  const [p0, p1, p2] = arm.jointPositions(s.q);
  ctx.lineCap = 'round';
  ctx.strokeStyle = COLORS.link1; ctx.lineWidth = 12; line(ctx, view, p0, p1);
  ctx.strokeStyle = COLORS.link2; ctx.lineWidth = 9; line(ctx, view, p1, p2);
  ctx.lineCap = 'butt';
  dot(ctx, view, p0, 9, COLORS.joint); dot(ctx, view, p1, 7, COLORS.joint); dot(ctx, view, p2, 6, COLORS.tip);
  if (s.swingup) {
    swingupArm(ctx, view, arm, s, [p0, p1, p2]);
  } else if (!s.workspace) {
    const tauScale = 1.5 / Math.max(1, 0.5 * (arm.g1 + arm.g2 + 1));
    torqueArc(ctx, view, p0, s.tau[0], tauScale);
    torqueArc(ctx, view, p1, s.tau[1], tauScale);
  }
  if (s.wall && s.wall.point) {
    dot(ctx, view, s.wall.point, 5, COLORS.force);
    const f = s.fContact;   // the force the arm exerts on the wall
    arrow(ctx, view, p2, f, 60 / Math.max(s.wall.force, 1), COLORS.force, `${Math.hypot(f[0], f[1]).toFixed(2)} N`);
  }
  if (s.target) {
    const [x, y] = view.toScreen(s.target);
    ctx.strokeStyle = COLORS.target; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.arc(x, y, 8, 0, 2 * Math.PI); ctx.stroke();
    if (s.reached && Math.hypot(s.reached[0] - s.target[0], s.reached[1] - s.target[1]) > 1e-6) {
      ctx.setLineDash([6, 5]); ctx.strokeStyle = COLORS.dash; line(ctx, view, s.target, s.reached); ctx.setLineDash([]);
      dot(ctx, view, s.reached, 4, COLORS.target);
    }
  }
  if (s.workspace && s.cursor) dot(ctx, view, s.cursor, 6, s.workspace.reachable ? COLORS.target : COLORS.bad);
}
