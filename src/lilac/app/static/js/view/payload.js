// The scene as the server exports it (app/scene.py, `/api/scene`), fetched and split into its
// header and data; needs nothing of three.js, so the page fetches it while three.js loads.

const FORMAT = 1;

export async function loadScene(token) {
  const response = await fetch(`/api/scene?token=${encodeURIComponent(token)}`);
  if (!response.ok) throw new Error(`the scene did not load (HTTP ${response.status})`);
  return parseScene(await response.arrayBuffer());
}

// b"LSCN" | uint32 version | uint32 header bytes | header JSON | data (offsets from its start)
export function parseScene(buffer) {
  const bytes = new Uint8Array(buffer);
  if (String.fromCharCode(...bytes.subarray(0, 4)) !== "LSCN") throw new Error("not a lilac scene");
  const words = new DataView(buffer);
  const version = words.getUint32(4, true);
  if (version !== FORMAT) throw new Error(`scene format ${version}, this page reads ${FORMAT}`);
  const size = words.getUint32(8, true);
  const header = JSON.parse(new TextDecoder().decode(bytes.subarray(12, 12 + size)));
  return { header, buffer, base: 12 + size };
}

export function view(scene, Type, [offset, count]) {
  return new Type(scene.buffer, scene.base + offset, count);
}
