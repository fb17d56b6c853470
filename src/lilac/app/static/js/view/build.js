// The scene, built once from the server's export (app/scene.py, `/api/scene`): one group per
// MuJoCo body (posed every frame from the ticks' poses), its geoms as meshes in it, the lights.
// MuJoCo is z-up, and so is this scene (the cameras' `up` is +z).

import * as THREE from "../../vendor/three/three.module.js";
import { view } from "./payload.js";

const ROUND = 16; // segments of round primitives
// three.js lights a surface with intensity / pi (physical units); MuJoCo's lights, in display
// units, add up to more than white on a sunlit desk: this factor keeps the desk's colours.
const LIGHT = 0.7 * Math.PI;

// Ready to draw: the server welded the vertices and creased the normals (app/meshes.py).
function meshGeometry(scene, mesh) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(view(scene, Float32Array, mesh.positions), 3));
  geometry.setAttribute("normal", new THREE.BufferAttribute(view(scene, Int8Array, mesh.normals), 3, true));
  geometry.setIndex(new THREE.BufferAttribute(view(scene, mesh.index_type === "uint16" ? Uint16Array : Uint32Array, mesh.indices), 1));
  return geometry;
}

function primitive(geom) {
  const [a, b, c] = geom.size;
  switch (geom.type) {
    case "plane": return new THREE.PlaneGeometry(2 * (a || 10), 2 * (b || 10));
    case "sphere": return new THREE.SphereGeometry(a, ROUND, ROUND / 2);
    case "ellipsoid": return new THREE.SphereGeometry(1, ROUND, ROUND / 2); // scaled by the mesh
    case "capsule": return new THREE.CapsuleGeometry(a, 2 * b, 6, ROUND).rotateX(Math.PI / 2); // MuJoCo's along z
    case "cylinder": return new THREE.CylinderGeometry(a, a, 2 * b, ROUND).rotateX(Math.PI / 2);
    case "box": return new THREE.BoxGeometry(2 * a, 2 * b, 2 * c);
    default: return null;
  }
}

function texture(scene, spec) {
  const pixels = new Uint8Array(view(scene, Uint8Array, spec.rgba));
  const map = new THREE.DataTexture(pixels, spec.width, spec.height, THREE.RGBAFormat);
  map.colorSpace = THREE.SRGBColorSpace;
  map.wrapS = map.wrapT = THREE.RepeatWrapping;
  map.magFilter = THREE.NearestFilter;
  map.minFilter = THREE.LinearMipmapNearestFilter; // one mip level per pixel: half the lookups of trilinear
  map.needsUpdate = true;
  return map;
}

function material(geom, textures, cache) {
  const key = JSON.stringify([geom.rgba, geom.texture ?? -1, geom.texrepeat || null]);
  if (cache.has(key)) return cache.get(key);
  const [r, g, b, a] = geom.rgba;
  // Lambert (diffuse only): a software renderer draws it in half the time of Phong's highlights.
  const made = new THREE.MeshLambertMaterial({
    color: new THREE.Color().setRGB(r, g, b, THREE.SRGBColorSpace),
    transparent: a < 1,
    opacity: a,
    depthWrite: a >= 1,
  });
  if (geom.texture !== undefined) {
    made.map = textures[geom.texture].clone();
    made.map.repeat.set(...geom.texrepeat);
    made.map.needsUpdate = true;
  }
  cache.set(key, made);
  return made;
}

// The scene graph: {root, bodies: [THREE.Group per MuJoCo body], header}. A body's opaque,
// untextured geoms of one colour are merged into one mesh: every draw call costs, and the
// desk's fixed furniture alone is a hundred boxes.
export function buildScene(scene) {
  const { header } = scene;
  const root = new THREE.Group();
  const bodies = header.bodies.map((name) => {
    const group = new THREE.Group();
    group.name = name;
    root.add(group);
    return group;
  });
  const meshes = header.meshes.map((mesh) => meshGeometry(scene, mesh));
  const textures = header.textures.map((spec) => texture(scene, spec));
  const shapes = new Map();
  const materials = new Map();
  const batches = new Map(); // body and material -> geometries placed in the body's frame
  for (const geom of header.geoms) {
    const shape = JSON.stringify([geom.type, geom.size]);
    let geometry = geom.type === "mesh" ? meshes[geom.mesh] : shapes.get(shape);
    if (!geometry) {
      geometry = primitive(geom);
      if (!geometry) continue;
      shapes.set(shape, geometry);
    }
    const paint = material(geom, textures, materials);
    const mesh = new THREE.Mesh(geometry, paint);
    mesh.position.set(...geom.pos);
    mesh.quaternion.set(geom.quat[1], geom.quat[2], geom.quat[3], geom.quat[0]);
    if (geom.type === "ellipsoid") mesh.scale.set(...geom.size);
    if (paint.transparent || paint.map) {
      bodies[geom.body].add(mesh);
      continue;
    }
    mesh.updateMatrix();
    const key = `${geom.body} ${paint.uuid}`;
    if (!batches.has(key)) batches.set(key, { body: geom.body, paint, parts: [] });
    batches.get(key).parts.push(geometry.clone().applyMatrix4(mesh.matrix));
  }
  for (const { body, paint, parts } of batches.values()) bodies[body].add(new THREE.Mesh(merge(parts), paint));
  root.add(new THREE.AmbientLight(0xffffff, LIGHT * header.headlight.ambient[0]));
  for (const light of header.lights) {
    const sun = new THREE.DirectionalLight(0xffffff, LIGHT * light.diffuse[0]);
    sun.position.set(...light.pos);
    sun.target.position.set(light.pos[0] + light.dir[0], light.pos[1] + light.dir[1], light.pos[2] + light.dir[2]);
    root.add(sun, sun.target);
  }
  return { root, bodies, header };
}

// Indexed geometries as one: positions, normals and indices end to end (float normals).
function merge(parts) {
  if (parts.length === 1) return parts[0];
  let vertices = 0;
  let indices = 0;
  for (const part of parts) {
    vertices += part.attributes.position.count;
    indices += part.index ? part.index.count : part.attributes.position.count;
  }
  const position = new Float32Array(3 * vertices);
  const normal = new Float32Array(3 * vertices);
  const index = new (vertices > 65535 ? Uint32Array : Uint16Array)(indices);
  let v = 0;
  let i = 0;
  for (const part of parts) {
    const count = part.attributes.position.count;
    for (let k = 0; k < count; k += 1) {
      position.set([part.attributes.position.getX(k), part.attributes.position.getY(k), part.attributes.position.getZ(k)], 3 * (v + k));
      normal.set([part.attributes.normal.getX(k), part.attributes.normal.getY(k), part.attributes.normal.getZ(k)], 3 * (v + k));
    }
    if (part.index) for (let k = 0; k < part.index.count; k += 1) index[i + k] = v + part.index.getX(k);
    else for (let k = 0; k < count; k += 1) index[i + k] = v + k;
    i += part.index ? part.index.count : count;
    v += count;
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(position, 3));
  geometry.setAttribute("normal", new THREE.BufferAttribute(normal, 3));
  geometry.setIndex(new THREE.BufferAttribute(index, 1));
  return geometry;
}

// MuJoCo's headlight: a light from the eye, as bright as the model says; it rides on `camera`.
export function headlight(header, camera) {
  const light = new THREE.DirectionalLight(0xffffff, LIGHT * header.headlight.diffuse[0]);
  light.position.set(0, 0, 0);
  light.target.position.set(0, 0, -1);
  camera.add(light, light.target);
  return light;
}

// Every body posed from a run of 7 numbers each (x, y, z, qw, qx, qy, qz).
export function applyPoses(bodies, poses) {
  for (let i = 0; i < bodies.length; i += 1) {
    const k = 7 * i;
    bodies[i].position.set(poses[k], poses[k + 1], poses[k + 2]);
    bodies[i].quaternion.set(poses[k + 4], poses[k + 5], poses[k + 6], poses[k + 3]);
  }
}
