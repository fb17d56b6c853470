// The person's eye: a main camera the mouse orbits (drag), pans (right-drag) and zooms (scroll),
// presets (operator, side, top, across from the server's scene; hand follows the hand), and the
// close-up inset's camera, which looks at the hand from the main camera's side, so "left" in the
// inset is the same as in the view.
//
// `yaw()` is where the person looks from in the language layer's convention (degrees, 0 = behind
// the robot facing the way it faces, counterclockwise seen from above): the horizontal way the
// screen's "up" points into the scene, which is defined even looking straight down.

import * as THREE from "../../vendor/three/three.module.js";
import { OrbitControls } from "../../vendor/three/OrbitControls.js";

const INSET = { back: 0.24, up: 0.05, fov: 45 }; // m behind the hand (from the view's side) and above it
const Z = new THREE.Vector3(0, 0, 1);

export class Cameras {
  constructor(canvas, header) {
    this.views = header.views;
    this.handOffset = new THREE.Vector3(...header.hand_offset);
    this.main = new THREE.PerspectiveCamera(50, 1, 0.01, 40);
    this.main.up.copy(Z);
    this.inset = new THREE.PerspectiveCamera(INSET.fov, 4 / 3, 0.01, 10);
    this.inset.up.copy(Z);
    this.controls = new OrbitControls(this.main, canvas);
    this.controls.screenSpacePanning = true;
    this.controls.minDistance = 0.05;
    this.controls.maxDistance = 8;
    this.controls.zoomToCursor = true;
    this.preset = null;
    this.following = false;
    this.changed = true; // the picture must be drawn again
    this.controls.addEventListener("change", () => { this.changed = true; });
    this.controls.addEventListener("start", () => {
      if (!this.following) this.preset = "custom"; // orbiting the hand preset keeps following it
    });
    this.listeners = [];
  }

  onMove(listener) {
    this.listeners.push(listener);
    this.controls.addEventListener("change", () => listener(this));
  }

  use(name, hand) {
    if (name === "hand") {
      const at = new THREE.Vector3(...hand);
      this.controls.target.copy(at);
      this.main.position.copy(at).add(this.handOffset);
      this.main.fov = 50;
    } else {
      const view = this.views[name];
      if (!view) return false;
      this.controls.target.set(...view.target);
      this.main.position.set(...view.position);
      this.main.fov = view.fov;
    }
    this.preset = name;
    this.following = name === "hand";
    this.main.updateProjectionMatrix();
    this.controls.update(); // fires "change"
    this.listeners.forEach((listener) => listener(this));
    return true;
  }

  // Per frame: the hand preset moves with the hand (the person may still orbit around it).
  follow(hand) {
    if (!this.following) return;
    const delta = new THREE.Vector3(hand[0], hand[1], hand[2]).sub(this.controls.target);
    if (delta.lengthSq() < 1e-12) return;
    this.controls.target.add(delta);
    this.main.position.add(delta);
    this.controls.update();
  }

  facing() {
    this.main.updateMatrixWorld();
    const forward = new THREE.Vector3();
    this.main.getWorldDirection(forward);
    const up = new THREE.Vector3(0, 1, 0).applyQuaternion(this.main.quaternion);
    const facing = forward.add(up).setZ(0); // both lean the way the person faces unless the view looks up
    return facing.lengthSq() > 1e-12 ? facing.normalize() : new THREE.Vector3(1, 0, 0);
  }

  yaw() {
    const facing = this.facing();
    return ((THREE.MathUtils.radToDeg(Math.atan2(facing.y, facing.x)) % 360) + 360) % 360;
  }

  // Per frame: the inset looks at the hand from behind it as the person sees it, a little above.
  placeInset(hand) {
    const at = new THREE.Vector3(hand[0], hand[1], hand[2]);
    this.inset.position.copy(at).addScaledVector(this.facing(), -INSET.back).addScaledVector(Z, INSET.up);
    this.inset.lookAt(at);
    this.insetTarget = at.toArray();
  }

  resize(width, height, inset) {
    this.main.aspect = width / Math.max(1, height);
    this.main.updateProjectionMatrix();
    this.inset.aspect = inset.width / Math.max(1, inset.height);
    this.inset.updateProjectionMatrix();
    this.changed = true;
  }
}
