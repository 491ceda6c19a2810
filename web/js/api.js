// The one module that knows the URLs of the Lagrange Lab API (DESIGN.md, "HTTP API contract").
// Pages and widgets import these functions; nothing else builds an /api/... URL.

const API = "/api";

/** URL of the interactive OpenAPI documentation. */
export const DOCS_URL = "/docs";

/** URL of one system's description: `{id, title, coordinates, parameters, inputs, …}`. */
export function systemUrl(id) {
  return `${API}/systems/${encodeURIComponent(id)}`;
}

/** URL of one system's derivation: `{system, steps, results, checks}`. */
export function derivationUrl(id) {
  return `${systemUrl(id)}/derivation`;
}

/** An error answered by the API, with the server's `detail` sentence when there is one. */
export class ApiError extends Error {
  /**
   * @param {string} message
   * @param {number} status
   * @param {string} [detail]  the server's own sentence (e.g. "lessons/x.md:3: …")
   */
  constructor(message, status, detail) {
    super(message);
    this.name = "ApiError";
    this.status = status;
    this.detail = detail ?? message;
  }
}

/** URL of one system's page (derivation, 3D view, sliders, plots). */
export function systemPageUrl(id) {
  return `/systems/${encodeURIComponent(id)}`;
}

function sessionUrl(id) {
  return `${API}/sessions/${encodeURIComponent(id)}`;
}

/**
 * @param {string} url
 * @param {{signal?: AbortSignal, method?: string, body?: unknown}} [options]
 */
async function getJson(url, { signal, method = "GET", body } = {}) {
  let response;
  /** @type {Record<string, string>} */
  const headers = { Accept: "application/json" };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  try {
    response = await fetch(url, {
      method,
      headers,
      signal,
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (err) {
    if (err.name === "AbortError") throw err;
    throw new ApiError(`cannot reach the server (${err.message})`, 0);
  }
  if (!response.ok) {
    let detail = response.statusText;
    try {
      const body = await response.json();
      if (typeof body.detail === "string") detail = body.detail;
      else if (Array.isArray(body.detail)) {
        detail = body.detail.map((/** @type {{msg: string}} */ d) => d.msg).join("; ");
      }
    } catch {
      // not JSON: keep the status text
    }
    throw new ApiError(`${url} answered ${response.status}: ${detail}`, response.status, detail);
  }
  if (response.status === 204) return null;
  return response.json();
}

/** All built-in systems, in the order of the course. */
export function listSystems(options) {
  return getJson(`${API}/systems`, options);
}

/** One system's description. */
export function getSystem(id, options) {
  return getJson(systemUrl(id), options);
}

/** One system's derivation (may take a few seconds the first time for large systems). */
export function getDerivation(id, options) {
  return getJson(derivationUrl(id), options);
}

/** Numbers at one state: `{mass_matrix, coriolis_matrix, gravity, bias, kinetic_energy, …}`. */
export function postDynamics(id, body, options) {
  return getJson(`${systemUrl(id)}/dynamics`, { ...options, method: "POST", body });
}

/**
 * The parameter values put into D, C, g, B and the equations (LaTeX), and θ evaluated:
 * `{params, results: {mass_matrix: {latex, …}, …}, parameter_vector, base_parameters, notes}`.
 */
export function postSubstitute(id, body, options) {
  return getJson(`${systemUrl(id)}/substitute`, { ...options, method: "POST", body });
}

/** A computed trajectory: `{t, q, qd, kinetic_energy, potential_energy, power, work, …}`. */
export function postSimulate(id, body, options) {
  return getJson(`${systemUrl(id)}/simulate`, { ...options, method: "POST", body });
}

/** Start a live session: `{id, viewer_url, stream_url, …state}`. */
export function createSession(body, options) {
  return getJson(`${API}/sessions`, { ...options, method: "POST", body });
}

/** A live session's state and settings (404 once it has ended or the server restarted). */
export function getSession(id, options) {
  return getJson(sessionUrl(id), options);
}

/** Point the session's 3D views at the whole system again (the page's Frame button). */
export function frameViewer(id, options) {
  return getJson(`/viewer/${encodeURIComponent(id)}/frame`, { ...options, method: "POST" });
}

/** Change a live session (`{params, input, q0, qd0, running, reset, speed}`, any subset). */
export function patchSession(id, body, options) {
  return getJson(sessionUrl(id), { ...options, method: "PATCH", body });
}

/** End a session when the page goes away; `keepalive` lets the request outlive the page. */
export function endSession(id) {
  return fetch(sessionUrl(id), { method: "DELETE", keepalive: true }).catch(() => null);
}

/**
 * The session's state stream (the server sends `stream_url`; only this module opens it).
 * `onState` gets each parsed message; `onClose` the close event.
 */
export function openStream(streamUrl, onState, onClose) {
  const ws = new WebSocket(streamUrl);
  ws.addEventListener("message", (event) => onState(JSON.parse(event.data)));
  if (onClose) ws.addEventListener("close", onClose);
  return ws;
}

/** URL of one lesson's page (text, derivation steps, exercises beside the live view). */
export function lessonPageUrl(slug) {
  return `/lessons/${encodeURIComponent(slug)}`;
}

/** All lessons, sorted by (chapter, order); a broken one carries its error in `broken`. */
export function listLessons(options) {
  return getJson(`${API}/lessons`, options);
}

/** One lesson: text, objectives and exercises as HTML, parameters, steps, prev / next. */
export function getLesson(slug, options) {
  return getJson(`${API}/lessons/${encodeURIComponent(slug)}`, options);
}

function exerciseUrl(id) {
  return `${API}/exercises/${encodeURIComponent(id)}`;
}

/** How the server reads an answer (`{answer, format, student?}`): `{ok: true, latex}` or
 * `{ok: false, error, column}`. */
export function interpretAnswer(id, body, options) {
  return getJson(`${exerciseUrl(id)}/interpret`, { ...options, method: "POST", body });
}

/** Check an answer: `{status, score, feedback, interpreted_latex, diagnosis}` (429: wait). */
export function checkAnswer(id, body, options) {
  return getJson(`${exerciseUrl(id)}/check`, { ...options, method: "POST", body });
}

/** The model an answer implies, simulated beside the true one: `{t, expected: {q, energy},
 * answer: {q, energy}, diagnoses: [{kind, message, message_html}], diverges_at, …}`
 * (422: the answer makes no model, and why). */
export function postMotion(id, body, options) {
  return getJson(`${exerciseUrl(id)}/motion`, { ...options, method: "POST", body });
}
