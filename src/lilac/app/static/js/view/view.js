// The 3D view: the desk drawn in the browser (three.js, WebGL) from the scene the server sends
// once, posed from every tick's state, interpolated between ticks; the control space as arrows
// at the hand; camera presets and orbit; a close-up inset that follows the hand.
//
// The controlling page tells the server where its camera looks from (`view {yaw}`) whenever the
// person's view turns, so "left" in a correction is the screen's left (unless the server reads
// directions in the robot's frame, `--frame robot`). `window.lilacView` says what is drawn.

import * as THREE from "../../vendor/three/three.module.js";
import { link, on, send } from "../connection.js";
import { MORE_AXIS_KEYS } from "../input.js";
import { ControlArrows } from "./arrows.js";
import { applyPoses, buildScene, headlight } from "./build.js";
import { Cameras } from "./camera.js";
import { Fader } from "./fade.js";
import { PoseBuffer } from "./poses.js";
import { Quality } from "./quality.js";
import { visibility } from "./visibility.js";

const $ = (id) => document.getElementById(id);
const INSET_SHARE = 0.3; // of the view's width
const INSET_ASPECT = 4 / 3;
const YAW_EVERY_MS = 250; // at most this often while the person orbits
const YAW_STEP = 1; // degrees: a smaller turn is not worth a message
const TELEOP_LEGEND = ["forward (W)", "left (A)", "up (R)", "roll (L)", "pitch (I)", "yaw (Q)"];

export class View3D {
  // Throws if the browser has no WebGL.
  constructor(canvas) {
    this.canvas = canvas;
    // No multisampling: the resolution adapts instead (quality.js), supersampling where the
    // machine is fast and rendering fewer pixels where it is slow (a software renderer).
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: false, powerPreference: "high-performance" });
    this.renderer.outputColorSpace = THREE.SRGBColorSpace;
    this.quality = new Quality(window.devicePixelRatio || 1);
  }

  stop() {
    this.renderer.dispose();
  }

  // Build the scene (the server's export, view/payload.js) and draw from now on.
  start(parsed) {
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x262a31);
    const built = buildScene(parsed);
    this.bodies = built.bodies;
    this.scene.add(built.root);
    this.cameras = new Cameras(this.canvas, built.header);
    this.scene.add(this.cameras.main);
    headlight(built.header, this.cameras.main);
    this.arrows = new ControlArrows(this.scene);
    this.fader = new Fader(this.bodies, built.header.bodies, built.header.hand_bodies || []);
    // Compile every shader program now, the arrows' too (shown for the moment): a program first
    // compiled when the first control space arrives held a software renderer's page up for
    // seconds, past the server's ping.
    this.arrows.show([[0.1, 0, 0, 0, 0, 0.5]]);
    this.renderer.compile(this.scene, this.cameras.main);
    this.arrows.show([]);
    this.poses = new PoseBuffer();
    this.inset = { x: 0, y: 0, width: 1, height: 1 };
    this.hand = [0.5, 0, 0.3];
    this.z = [];
    this.drawn = 0;
    this.drawTimes = [];
    this.yawSent = { value: null, at: 0, timer: null };
    this.debug = {
      ready: false, frames: 0, fps: 0, renderer: this.rendererName(),
      visibility: (options) => visibility(this.renderer, this.scene, this.cameras.main, this.fader, options),
    };
    window.lilacView = this.debug;
    on("open", () => this.poses.clear()); // a new connection may be a new server with another clock
    on("state", (state) => this.onState(state));
    on("hello", () => this.sendYaw(true));
    on("role", () => this.sendYaw(true));
    this.cameras.onMove(() => this.sendYaw(false));
    const presets = [...document.querySelectorAll("#presets [data-view]")];
    // A chosen view gives the keys back to the stick: Space on a still-focused preset would press it
    // again instead of the gripper.
    presets.forEach((button) => button.addEventListener("click", () => {
      this.usePreset(button.dataset.view);
      button.blur();
    }));
    document.addEventListener("keydown", (event) => { // 1-5: the presets, unless typing
      const index = Number(event.key) - 1;
      if (!presets[index] || event.repeat || event.ctrlKey || event.altKey || event.metaKey) return;
      if (["INPUT", "TEXTAREA", "SELECT"].includes(document.activeElement?.tagName)) return;
      this.usePreset(presets[index].dataset.view);
      event.preventDefault();
    });
    // A press on the view leaves the text box, so the keys steer again.
    $("view").addEventListener("pointerdown", () => document.activeElement?.blur?.());
    new ResizeObserver(() => this.resize()).observe($("view"));
    this.resize();
    this.usePreset("operator");
    $("view-status").textContent = "";
    this.debug.ready = true;
    requestAnimationFrame((now) => this.frame(now));
  }

  rendererName() {
    const gl = this.renderer.getContext();
    const info = gl.getExtension("WEBGL_debug_renderer_info");
    return info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
  }

  usePreset(name) {
    this.cameras.use(name, this.hand);
  }

  onState(state) {
    if (state.poses) this.poses.push(state.poses, { axes: state.axes, z: state.z });
    const body = state.task_object?.body ?? null;
    if (body !== this.objectBody) Object.assign(this, { objectBody: body, fadeDue: true }); // another task's object
    this.fader.setObject(state.task_object);
    this.keys = state.axes.length ? { count: state.stick_axes, words: state.keys || [] } : null;
    this.legend();
  }

  // What each key does, in the person's words (the server's, from where this camera looks).
  legend() {
    const keys = this.keys;
    let lines = [];
    if (keys && keys.count === 6) lines = TELEOP_LEGEND;
    else if (keys) {
      lines = keys.words.map((w, i) => [
        `&larr; left arrow: ${w.minus} &middot; right arrow &rarr;: ${w.plus}`,
        `&uarr; up arrow: ${w.plus} &middot; down arrow &darr;: ${w.minus}`,
      ][i] ?? `${MORE_AXIS_KEYS[i - 2][0].toUpperCase()} key: ${w.plus} &middot; ` +
        `${MORE_AXIS_KEYS[i - 2][1].toUpperCase()} key: ${w.minus}`);
    }
    const plusKeys = ["&rarr;", "&uarr;", ...MORE_AXIS_KEYS.map(([plus]) => plus.toUpperCase())];
    const named = keys ? plusKeys.slice(0, keys.count) : [];
    const listed = named.length > 1 ? `${named.slice(0, -1).join(", ")} or ${named.at(-1)}` : named[0];
    const which = keys && keys.count === 6 ? "its key" : listed;
    const text = !keys ? "" : lines.map((t, i) => `<div><b class="swatch-${i}"></b>${t}</div>`).join("") +
      `<div class="muted">each arrow: where ${which} takes the hand in ${this.arrows.seconds} s of a full push</div>`;
    if ($("legend").dataset.html !== text) $("legend").innerHTML = $("legend").dataset.html = text;
  }

  // The camera's yaw to the server, if this page controls and directions follow the view.
  sendYaw(now) {
    if (link.role !== "controller" || link.hello?.frame !== "view") return;
    const sent = this.yawSent;
    clearTimeout(sent.timer);
    const yaw = Math.round(this.cameras.yaw() * 10) / 10;
    const turned = sent.value === null ? Infinity : Math.abs(((yaw - sent.value + 540) % 360) - 180);
    if (!now && turned < YAW_STEP) return;
    const wait = now ? 0 : sent.at + YAW_EVERY_MS - performance.now();
    if (wait > 0) {
      sent.timer = setTimeout(() => this.sendYaw(true), wait);
      return;
    }
    if (send({ type: "view", yaw })) Object.assign(sent, { value: yaw, at: performance.now() });
  }

  resize() {
    const box = $("view").getBoundingClientRect();
    const width = Math.max(1, Math.floor(box.width));
    const height = Math.max(1, Math.floor(box.height));
    this.renderer.setPixelRatio(this.quality.scale);
    this.renderer.setSize(width, height, false);
    const insetWidth = Math.round(width * INSET_SHARE);
    this.inset = { x: width - insetWidth - 8, y: 8, width: insetWidth, height: Math.round(insetWidth / INSET_ASPECT) };
    const frame = $("inset-frame");
    Object.assign(frame.style, {
      right: "8px", bottom: "8px", width: `${this.inset.width}px`, height: `${this.inset.height}px`,
    });
    this.size = { width, height };
    this.cameras.resize(width, height, this.inset);
  }

  frame(now) {
    requestAnimationFrame((next) => this.frame(next));
    const sample = this.poses.at(now / 1000);
    let moved = false;
    if (sample) {
      const rebuilt = this.arrows.show(sample.extra.axes); // a new control space
      moved = rebuilt || changed(sample.bodies, this.drawnPoses) || !sameList(sample.extra.z, this.z);
      if (moved) {
        this.drawnPoses = Float32Array.from(sample.bodies);
        applyPoses(this.bodies, sample.bodies);
        this.hand = Array.from(sample.tcp.subarray(0, 3));
        this.z = sample.extra.z;
        this.poseTime = sample.t;
      }
    }
    this.cameras.follow(this.hand);
    if (moved || this.cameras.changed) this.fadeDue = true;
    const judged = performance.now();
    const refaded = this.fadeDue ? this.fader.update(this.cameras.main, now) : null;
    if (refaded !== null) Object.assign(this, { fadeDue: false, fadeMs: performance.now() - judged });
    const drawing = moved || this.cameras.changed || refaded;
    if (this.quality.frame(now, drawing)) this.resize(); // the frame rate asked for another resolution
    if (!drawing) return; // nothing new to draw: spare the machine
    this.cameras.changed = false;
    this.arrows.place(this.hand, this.z);
    this.cameras.placeInset(this.hand);
    const began = performance.now();
    this.draw();
    this.drawMs = 0.9 * (this.drawMs || 0) + 0.1 * (performance.now() - began);
    this.count(now);
  }

  draw() {
    const { renderer, scene, cameras, inset, size } = this;
    renderer.setScissorTest(false);
    renderer.setViewport(0, 0, size.width, size.height);
    this.arrows.fit(cameras.main, size.height);
    renderer.render(scene, cameras.main);
    this.arrows.fit(cameras.inset, inset.height, false);
    renderer.setScissorTest(true);
    renderer.setScissor(inset.x, inset.y, inset.width, inset.height);
    renderer.setViewport(inset.x, inset.y, inset.width, inset.height);
    renderer.render(scene, cameras.inset);
    renderer.setScissorTest(false);
  }

  count(now) {
    this.drawTimes.push(now);
    while (this.drawTimes.length && this.drawTimes[0] < now - 1000) this.drawTimes.shift();
    const c = this.cameras;
    Object.assign(this.debug, {
      frames: this.debug.frames + 1,
      fps: this.drawTimes.length,
      preset: c.preset,
      yaw: c.yaw(),
      camera: { position: c.main.position.toArray(), target: c.controls.target.toArray(), fov: c.main.fov },
      inset: { target: c.insetTarget, position: c.inset.position.toArray(), rect: this.inset },
      hand: this.hand,
      arrows: this.arrows.report(),
      faded: this.fader.fadedNames(),
      poseTime: this.poseTime,
      scale: this.quality.scale,
      drawMs: this.drawMs,
      fadeMs: this.fadeMs,
    });
    if (c.preset !== this.shownPreset) {
      this.shownPreset = c.preset;
      document.querySelectorAll("#presets [data-view]").forEach((b) => b.classList.toggle("active", b.dataset.view === c.preset));
    }
  }
}

function changed(poses, drawn) {
  if (!drawn || drawn.length !== poses.length) return true;
  for (let k = 0; k < poses.length; k += 1) if (poses[k] !== drawn[k]) return true;
  return false;
}

function sameList(a, b) {
  return a.length === b.length && a.every((v, i) => v === b[i]);
}
