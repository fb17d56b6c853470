// The view's resolution, adapted to the frame rate the machine manages while the scene moves:
// below MIN_FPS it draws fewer pixels, above GOOD_FPS more, up to twice the screen's own
// (supersampling, the view's antialiasing). A software renderer (headless Chromium's
// SwiftShader) spends most of a frame per pixel, so this is what keeps it at 30 fps or more.

const MIN_FPS = 32;
const GOOD_FPS = 55;
const LOWEST = 0.4; // of the CSS pixel size
const HIGHEST = 2;
const WINDOW_MS = 600; // frames drawn back to back for this long judge the rate

export class Quality {
  constructor(devicePixelRatio) {
    this.scale = Math.min(devicePixelRatio, HIGHEST);
    this.highest = Math.max(HIGHEST, devicePixelRatio);
    this.gaps = [];
    this.last = null;
    this.since = null;
  }

  // Every animation frame: whether it drew. True when the scale changed.
  frame(now, drew) {
    if (!drew) { // the scene stands still: nothing to judge, start afresh when it moves
      this.last = null;
      return false;
    }
    if (this.last === null) {
      this.last = this.since = now;
      this.gaps = [];
      return false;
    }
    this.gaps.push(now - this.last);
    this.last = now;
    if (now - this.since < WINDOW_MS) return false;
    const sorted = [...this.gaps].sort((a, b) => a - b);
    const fps = 1000 / sorted[Math.floor(sorted.length / 2)];
    this.gaps = [];
    this.since = now;
    const before = this.scale;
    if (fps < MIN_FPS) this.scale = Math.max(LOWEST, this.scale * Math.max(0.5, Math.sqrt(fps / MIN_FPS)));
    else if (fps > GOOD_FPS) this.scale = Math.min(this.highest, this.scale * 1.15);
    this.scale = Math.round(this.scale * 100) / 100;
    return this.scale !== before;
  }
}
