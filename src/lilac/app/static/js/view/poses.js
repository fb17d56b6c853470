// Motion between ticks: the server sends every body's pose once a tick (10 Hz); the page draws
// at its own rate, a little in the past, interpolating between the two ticks around that moment.
//
// Ticks are placed on the page's clock by the server's own time stamps: the offset between the
// clocks is the smallest (arrival - stamp) seen lately, i.e. the fastest delivery, so network
// jitter delays nothing but the arrival. Drawing `delay` seconds behind the newest tick keeps the
// next tick in hand (a tick period plus some jitter); a late tick holds the last pose, never
// guesses ahead.

const KEEP = 8; // ticks kept
const OFFSET_WINDOW = 50; // ticks over which the clock offset is the minimum

export class PoseBuffer {
  constructor(delay = 0.12) {
    this.delay = delay;
    this.samples = [];
    this.offsets = [];
    this.out = null;
  }

  clear() {
    this.samples = [];
    this.offsets = [];
  }

  // poses: {t, bodies: [7 numbers per body], tcp: [x, y, z, qw, qx, qy, qz]}; extra rides along
  push(poses, extra, now = performance.now() / 1000) {
    const last = this.samples[this.samples.length - 1];
    if (last && poses.t <= last.t) return; // a repeat (the same tick sent again) or out of order
    this.offsets.push(now - poses.t);
    if (this.offsets.length > OFFSET_WINDOW) this.offsets.shift();
    this.samples.push({ t: poses.t, bodies: Float32Array.from(poses.bodies), tcp: Float32Array.from(poses.tcp), extra });
    if (this.samples.length > KEEP) this.samples.shift();
    if (!this.out || this.out.bodies.length !== poses.bodies.length) {
      this.out = { bodies: new Float32Array(poses.bodies.length), tcp: new Float32Array(7), extra, t: 0 };
    }
  }

  // The poses to draw at page time `now` (seconds), or null before the first tick.
  at(now = performance.now() / 1000) {
    const samples = this.samples;
    if (!samples.length) return null;
    const when = now - Math.min(...this.offsets) - this.delay;
    let i = samples.length - 1;
    while (i > 0 && samples[i].t > when) i -= 1;
    const a = samples[i];
    const b = samples[Math.min(i + 1, samples.length - 1)];
    const alpha = b.t > a.t ? Math.min(1, Math.max(0, (when - a.t) / (b.t - a.t))) : 0;
    blend(a.bodies, b.bodies, alpha, this.out.bodies);
    blend(a.tcp, b.tcp, alpha, this.out.tcp);
    this.out.extra = alpha < 1 ? a.extra : b.extra;
    this.out.t = a.t + alpha * (b.t - a.t);
    return this.out;
  }
}

// Poses as runs of 7 (x, y, z, qw, qx, qy, qz): positions lerped, quaternions nlerped (the
// shorter way round): exact enough for what moves in a tenth of a second.
function blend(a, b, alpha, out) {
  for (let k = 0; k < a.length; k += 7) {
    for (let j = 0; j < 3; j += 1) out[k + j] = a[k + j] + alpha * (b[k + j] - a[k + j]);
    const dot = a[k + 3] * b[k + 3] + a[k + 4] * b[k + 4] + a[k + 5] * b[k + 5] + a[k + 6] * b[k + 6];
    const sign = dot < 0 ? -1 : 1;
    let norm = 0;
    for (let j = 3; j < 7; j += 1) {
      out[k + j] = a[k + j] + alpha * (sign * b[k + j] - a[k + j]);
      norm += out[k + j] * out[k + j];
    }
    norm = Math.sqrt(norm) || 1;
    for (let j = 3; j < 7; j += 1) out[k + j] /= norm;
  }
}
