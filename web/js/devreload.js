// Development mode (`lagrangelab serve --reload-content`): this page reloads itself when
// its lesson file, or the YAML file of its system, is saved — the instructor's edit loop
// without restarts. GET /api/dev/mode says whether the mode is on; only then does the page
// open the stream of changes, GET /api/dev/content-events (server-sent events).
// Progress lives in localStorage already; the scroll position is kept across the reload.

import { CONTENT_EVENTS_URL, getDevMode } from "./api.js";

const SCROLL_KEY = `lagrangelab-devreload-scroll:${location.pathname}`;

/** What this page shows: `{lesson}` on /lessons/{slug}, `{system}` on /systems/{id}. */
function shown() {
  const m = location.pathname.match(/^\/(lessons|systems)\/([^/]+)/);
  if (!m) return {};
  const id = decodeURIComponent(m[2]);
  return m[1] === "lessons" ? { lesson: id } : { system: id };
}

/** Scroll back to where the page was before the reload, once it is tall enough. */
function restoreScroll() {
  const saved = sessionStorage.getItem(SCROLL_KEY);
  if (saved === null) return;
  sessionStorage.removeItem(SCROLL_KEY);
  const y = Number(saved);
  const start = performance.now();
  const tryScroll = () => {
    const tall = document.documentElement.scrollHeight >= y + window.innerHeight;
    if (tall || performance.now() - start > 5000) {
      window.scrollTo(0, y);
      return;
    }
    setTimeout(tryScroll, 100); // the lesson body arrives after the first paint
  };
  tryScroll();
}

async function watch() {
  const page = shown();
  if (!page.lesson && !page.system) return;
  try {
    const mode = await getDevMode();
    if (!mode.reload_content) return;
  } catch {
    return; // no server, or an old one: no development mode
  }
  const events = new EventSource(CONTENT_EVENTS_URL);
  events.addEventListener("change", (event) => {
    const data = JSON.parse(/** @type {MessageEvent} */ (event).data);
    const mine = page.lesson
      ? data.lessons.includes(page.lesson)
      : data.systems.includes(page.system);
    if (!mine) return;
    events.close();
    sessionStorage.setItem(SCROLL_KEY, String(window.scrollY));
    location.reload();
  });
  events.addEventListener("open", () => {
    /** @type {any} */ (window).__devreloadWatching = true; // for the tests: the stream is open
  });
  // the server stopped: EventSource retries by itself (every second, see `retry:`)
}

restoreScroll();
watch();
