// The view for a browser without WebGL: the server renders the desk (from the operator's view,
// with the control space's arrows) and streams JPEG frames to this page only, after it asks.

import { link, on, send } from "../connection.js";

export function startFallback(reason) {
  const img = document.getElementById("fallback");
  const status = document.getElementById("view-status");
  document.getElementById("scene-canvas").hidden = true;
  document.getElementById("presets").hidden = true;
  document.getElementById("inset-frame").hidden = true;
  img.hidden = false;
  status.textContent = `No 3D view (${reason}): showing the server's picture from the operator's side.`;
  let url = null;
  on("frame", (blob) => {
    const next = URL.createObjectURL(blob);
    img.src = next;
    if (url) URL.revokeObjectURL(url);
    url = next;
    status.textContent = "";
  });
  document.getElementById("legend").innerHTML = '<div><b class="swatch-0"></b>stick right</div>' +
    '<div><b class="swatch-1"></b>stick up</div><div class="muted">no WebGL here: the server\'s picture</div>';
  // The picture is the operator's view, so that is where directions are read from.
  const sendYaw = () => link.hello?.frame === "view" && link.role === "controller" && send({ type: "view", yaw: link.hello.default_yaw });
  on("hello", () => { // at once if the hello came before this module loaded
    send({ type: "frames", on: true }); // on every connection: the server forgets a page that left
    sendYaw();
  });
  on("role", sendYaw);
  window.lilacView = { ready: true, fallback: reason };
}
