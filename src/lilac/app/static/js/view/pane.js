// The view's markup, shared by every page that shows the desk (index.html, the human study's
// participant.html): the 3D canvas, the fallback picture, the overlays (status, gripper, subtasks
// and a real robot's camera pictures, camera presets, the inset's frame, the legend). Built into the
// page's #view-pane before any module looks for them.

const MARKUP = `
  <div id="view">
    <canvas id="scene-canvas" aria-label="the desk in 3D: drag to orbit, right-drag to pan, scroll to zoom"></canvas>
    <img id="fallback" alt="the desk, drawn by the server" hidden>
    <div id="view-status" class="overlay" role="status">loading the 3D view</div>
    <div id="scene-info" class="overlay">
      <div id="gripper-state" class="chip"></div>
      <div id="subtasks"></div>
      <div id="camera-insets"></div>
    </div>
    <div id="presets" class="overlay" role="group" aria-label="camera">
      <button data-view="operator" id="view-operator" title="from behind the robot, where you stand to operate it (key 1)"><kbd>1</kbd> Operator</button>
      <button data-view="side" id="view-side" title="from the robot's right (key 2)"><kbd>2</kbd> Side</button>
      <button data-view="top" id="view-top" title="from above (key 3)"><kbd>3</kbd> Top</button>
      <button data-view="across" id="view-across" title="across the desk, facing the robot (key 4)"><kbd>4</kbd> Across</button>
      <button data-view="hand" id="view-hand" title="close behind the hand, following it (key 5)"><kbd>5</kbd> Hand</button>
    </div>
    <div id="announce" class="overlay" role="status"></div>
    <div id="inset-frame" class="overlay"><span>hand close-up</span></div>
    <div id="legend" class="overlay"></div>
  </div>
`;

export function buildViewPane() {
  document.getElementById("view-pane").innerHTML = MARKUP;
}
