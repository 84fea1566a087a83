// World <-> screen: metres, y up  <->  CSS pixels, y down. The one place that converts.

export class View {
  /** @param {number} width CSS px @param {number} height CSS px @param {number} reach metres to fit around the base */
  constructor(width, height, reach, base = [0, 0]) {
    this.width = width;
    this.height = height;
    this.scale = (0.46 * Math.min(width, height)) / reach;   // px per m
    this.ox = width / 2 - base[0] * this.scale;
    this.oy = height * 0.52 + base[1] * this.scale;
  }

  /** @param {[number, number]} p_world (m) @returns {[number, number]} p_screen (px) */
  toScreen(p) { return [this.ox + p[0] * this.scale, this.oy - p[1] * this.scale]; }

  /** @param {number} x (px) @param {number} y (px) @returns {[number, number]} p_world (m) */
  toWorld(x, y) { return [(x - this.ox) / this.scale, (this.oy - y) / this.scale]; }
}
