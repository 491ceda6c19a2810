// Runs inside the 3D view's iframe (viser's own page, served by the app), before viser's
// code: it tells the page around the view how the view's websocket is doing and when the
// scene has arrived, so the page can show the connection in its own control row and
// start a new session when the server has gone away (recovery.js). A classic script,
// not a module: it must run before viser opens its websocket.
(() => {
  if (window.parent === window) return;
  /** @param {string} event */
  const post = (event) =>
    window.parent.postMessage({ source: "lagrangelab-viewer", event }, location.origin);
  // viser keeps its websocket in a Web Worker, which tells the page {type: "connected"}
  // and {type: "closed", …} (viser's WebsocketClientWorker); a socket of the page itself
  // (a release without the worker) is watched too
  const NativeWorker = window.Worker;
  window.Worker = class extends NativeWorker {
    /** @param {ConstructorParameters<typeof Worker>} args */
    constructor(...args) {
      super(...args);
      this.addEventListener("message", (event) => {
        const type = event.data && event.data.type;
        if (type === "connected") post("open");
        else if (type === "closed") post("closed");
      });
    }
  };
  const NativeSocket = window.WebSocket;
  window.WebSocket = class extends NativeSocket {
    /** @param {ConstructorParameters<typeof WebSocket>} args */
    constructor(...args) {
      super(...args);
      this.addEventListener("open", () => post("open"));
      this.addEventListener("close", () => post("closed"));
    }
  };

  // viser's own panel (its connection status, settings, scene tree) and notices: the page
  // around the view has the controls and the connection state, and on a phone the panel
  // would cover the small view. Everything beside the canvas's chain of ancestors is
  // marked, and the viewer page's style hides what is marked (viser's layouts differ
  // between wide and narrow windows, and their class names between releases: the
  // canvas is the one thing both have).
  const HIDDEN = "data-ll-hidden";
  let queued = false;
  const hideBesideCanvas = () => {
    queued = false;
    // every canvas's chain of ancestors stays (the 3D view, and any small canvas of its
    // own, such as the axes gizmo); what holds no canvas beside those chains is hidden
    for (const canvas of document.querySelectorAll("canvas")) {
      /** @type {Element | null} */
      let e = canvas;
      for (; e && e !== document.body; e = e.parentElement) {
        const parent = e.parentElement;
        if (!parent) break;
        for (const sibling of parent.children) {
          if (
            sibling !== e &&
            !sibling.hasAttribute(HIDDEN) &&
            sibling.tagName !== "SCRIPT" &&
            !sibling.querySelector("canvas")
          ) {
            sibling.setAttribute(HIDDEN, "");
          }
        }
      }
    }
  };
  new MutationObserver(() => {
    if (!queued) {
      queued = true;
      setTimeout(hideBesideCanvas, 0);
    }
  }).observe(document.documentElement, { childList: true, subtree: true });

  // The scene is complete when the hub's marker node is in viser's scene graph (the hub
  // sends it after every other node; the poses follow it).
  const poll = () => {
    const m = /** @type {any} */ (window).__viserMutable;
    const names = m && m.nodeRefFromName ? Object.keys(m.nodeRefFromName) : [];
    if (names.some((n) => n.startsWith("/lagrangelab/ready/"))) post("scene");
    else setTimeout(poll, 50);
  };
  poll();
})();
