// What the lesson and system pages share about getting around them, whatever their
// content: the skip links (to the simulation, to the exercises), the "Simulation" button
// that a phone keeps at hand (the live column is thousands of pixels down a lesson; one
// tap goes there, the next tap comes back to where you were reading), the 3D view out of
// the Tab order, and display math that is too wide for its box marked as scrolling.
// Each page loads it beside its own module: <script type="module" src=".../layout.js">.

import { watchOverflow } from "./fit.js";

const live = document.getElementById("live");
const jump = /** @type {HTMLAnchorElement | null} */ (document.getElementById("sim-jump"));

/** Move focus (and the view) to `target`, which need not be focusable by itself. */
function focusOn(target) {
  if (!target.hasAttribute("tabindex")) target.setAttribute("tabindex", "-1");
  target.focus({ preventScroll: true });
  target.scrollIntoView({ block: "start" });
}

// The skip links name their target by data-skip: an id, or a selector whose first match
// exists only once the page has loaded (a lesson's first exercise).
for (const link of document.querySelectorAll("a[data-skip]")) {
  link.addEventListener("click", (event) => {
    const target = document.querySelector(/** @type {HTMLElement} */ (link).dataset.skip || "");
    if (!(target instanceof HTMLElement)) return; // the plain href still works
    event.preventDefault();
    focusOn(target);
  });
}

// The "Simulation" button (shown below 800 px wide by style.css): to the live column, and
// back to the reading position once there.
if (live && jump) {
  let back = /** @type {number | null} */ (null);
  let liveInView = false;
  const label = () => {
    const toLive = !liveInView || back === null;
    jump.textContent = toLive ? "Simulation ↓" : "Back to the text ↑";
    jump.setAttribute("href", toLive ? "#live" : "#main");
    jump.dataset.direction = toLive ? "live" : "back";
  };
  new IntersectionObserver(
    ([entry]) => {
      liveInView = entry.isIntersecting;
      label();
    },
    { threshold: 0 }, // the column is taller than a phone's screen: any part of it in view
  ).observe(live);
  jump.addEventListener("click", (event) => {
    event.preventDefault();
    if (jump.dataset.direction === "back" && back !== null) {
      scrollTo({ top: back });
      back = null;
    } else {
      back = scrollY;
      focusOn(live);
    }
    label();
  });
  label();
}

// The 3D view's iframe holds viser's own controls (5 Tab stops, no focus ring): out of the
// page's Tab order, so Tab goes from the playback buttons straight on to the sliders. The
// mouse and touch still work in it; keyboard users have the buttons and sliders.
if (live) {
  const untab = () => {
    for (const frame of live.querySelectorAll("iframe")) frame.setAttribute("tabindex", "-1");
  };
  new MutationObserver(untab).observe(live, { childList: true, subtree: true });
  untab();
}

watchOverflow(document.body);
