// The fixed-step clock: physics at a fixed dt, decoupled from the frame rate (twolink/app/loop.py).
// Real time accumulates; whole steps are taken out of it; a stall (a throttled tab, a debugger)
// is clamped to maxFrame seconds, so one slow frame never snowballs into ever more steps.

export class FixedClock {
  /** @param {number} dt physics step (s) @param {number} maxFrame largest real time (s) one frame may consume */
  constructor(dt = 1e-3, maxFrame = 0.25) {
    this.dt = dt;
    this.maxFrame = maxFrame;
    this.acc = 0;
    this.last = null;
    this.clamped = 0;   // seconds dropped by the clamp, for the HUD
  }

  /** Start (or restart after a pause) at real time nowMs (ms, performance.now()). */
  start(nowMs) { this.last = nowMs; this.acc = 0; }

  /** Physics steps to take for the real time since the last call. @param {number} nowMs @returns {number} */
  advance(nowMs) {
    if (this.last === null) this.last = nowMs;
    let frame = (nowMs - this.last) / 1000;
    this.last = nowMs;
    if (frame > this.maxFrame) { this.clamped += frame - this.maxFrame; frame = this.maxFrame; }
    if (frame < 0) frame = 0;
    this.acc += frame;
    // Round away the last bits so that 1/60 s per frame does not lose a step to 16.999999 ms.
    const n = Math.floor(this.acc / this.dt + 1e-9);
    this.acc -= n * this.dt;
    return n;
  }
}
