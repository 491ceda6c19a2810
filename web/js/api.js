// The one module that talks to the Lagrange Lab API (DESIGN.md, "HTTP API contract"). Pages
// and widgets import these functions; nothing else builds an /api/... URL or calls fetch.
// Every call checks the HTTP status: an answer outside 200–299 throws an ApiError with the
// status and the server's `detail` sentence.
//
// The bodies are typed from the app's OpenAPI schema: api-types.d.ts is written by
// `make api-types` (openapi-typescript) and kept current by tests/test_api_types.py, and
// `make jscheck` (tsc) checks the pages against it.

/**
 * @typedef {import("./api-types").components["schemas"]} Schemas
 * @typedef {Schemas["SystemOut"]} System
 * @typedef {Schemas["DerivationOut"]} Derivation
 * @typedef {Schemas["DynamicsIn"]} DynamicsRequest
 * @typedef {Schemas["DynamicsOut"]} Dynamics
 * @typedef {Schemas["SubstituteIn"]} SubstituteRequest
 * @typedef {Schemas["SubstituteOut"]} Substituted
 * @typedef {Schemas["SimulateIn"]} SimulateRequest
 * @typedef {Schemas["SimulateOut"]} Trajectory
 * @typedef {Schemas["SessionIn"]} SessionRequest
 * @typedef {Schemas["SessionCreated"]} SessionCreated
 * @typedef {Schemas["SessionState"]} SessionState
 * @typedef {Schemas["SessionPatch"]} SessionPatch
 * @typedef {Schemas["PlaybackIn"]} PlaybackRequest
 * @typedef {Schemas["PlaybackPatch"]} PlaybackPatch
 * @typedef {Schemas["PlaybackOut"]} Playback
 * @typedef {Schemas["LessonSummaryOut"]} LessonSummary
 * @typedef {Schemas["LessonOut"]} Lesson
 * @typedef {Schemas["ExerciseOut"]} Exercise
 * @typedef {Schemas["InterpretIn"]} InterpretRequest
 * @typedef {Schemas["InterpretOut"]} Interpreted
 * @typedef {Schemas["CheckIn"]} CheckRequest
 * @typedef {Schemas["CheckOut"]} CheckReply
 * @typedef {Schemas["MotionIn"]} MotionRequest
 * @typedef {Schemas["MotionOut"]} MotionReply
 * @typedef {Schemas["SummaryOut"]} InstructorSummary
 * @typedef {Schemas["ReseedIn"]} ReseedRequest
 * @typedef {Schemas["ReseedOut"]} ReseedReply
 * @typedef {Schemas["ActionIn"]} ActionRequest
 * @typedef {Schemas["ActionOut"]} ActionReply
 * @typedef {Schemas["FormsOut"]} IdentifyForms
 * @typedef {Schemas["IdentifyIn"]} IdentifyRequest
 * @typedef {Schemas["IdentifyOut"]} IdentifyReply
 * @typedef {Schemas["ConstantsOut"]} PumaConstants
 * @typedef {Schemas["GravityIn"]} PumaGravityRequest
 * @typedef {Schemas["GravityOut"]} PumaGravity
 * @typedef {Schemas["GraspModelOut"]} GraspModel
 * @typedef {Schemas["GraspIn"]} GraspRequest
 * @typedef {Schemas["GraspOut"]} GraspReply
 * @typedef {{signal?: AbortSignal}} CallOptions
 */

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
   * @param {number} status  the HTTP status; 0 when the server could not be reached
   * @param {string} [detail]  the server's own sentence (e.g. "lessons/x.md:3: …")
   */
  constructor(message, status, detail) {
    super(message);
    this.name = "ApiError";
    this.status = status;
    this.detail = detail ?? message;
  }
}

/**
 * What to tell the user about a failed call: the server's own sentence for an ApiError,
 * the message of any other error.
 * @param {any} err
 * @returns {string}
 */
export function errorText(err) {
  if (err instanceof ApiError) return err.detail;
  return String(err?.message || err);
}

/** URL of one system's page (derivation, 3D view, sliders, plots). */
export function systemPageUrl(id) {
  return `/systems/${encodeURIComponent(id)}`;
}

function sessionUrl(id) {
  return `${API}/sessions/${encodeURIComponent(id)}`;
}

/**
 * The server's sentence in an error answer: `detail` as text, or the `msg` of each item
 * of a 422's list; the status text when the body is not JSON.
 * @param {Response} response
 */
async function detailOf(response) {
  try {
    const body = await response.json();
    if (typeof body.detail === "string") return body.detail;
    if (Array.isArray(body.detail)) {
      return body.detail.map((/** @type {{msg: string}} */ d) => d.msg).join("; ");
    }
  } catch {
    // not JSON: keep the status text
  }
  return response.statusText;
}

/**
 * One request to the API, the way every function of this module sends it. Resolves with
 * the JSON answer (`null` for 204), or the body as a Blob when `blob` is set; throws an
 * ApiError for any status outside 200–299 (and status 0 when the server is unreachable);
 * an aborted request rejects with the AbortError.
 * @param {string} url
 * @param {{signal?: AbortSignal, method?: string, body?: unknown, token?: string,
 *   keepalive?: boolean, blob?: boolean}} [options]  `token`: the instructor's token, sent
 *   in the Authorization header (never in the URL: docs/security.md)
 * @returns {Promise<any>}
 */
async function request(url, { signal, method = "GET", body, token, keepalive, blob } = {}) {
  /** @type {Record<string, string>} */
  const headers = { Accept: blob ? "*/*" : "application/json" };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  if (token !== undefined) headers.Authorization = `Bearer ${token}`;
  let response;
  try {
    response = await fetch(url, {
      method,
      headers,
      signal,
      keepalive,
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (err) {
    if (err.name === "AbortError") throw err;
    throw new ApiError(`cannot reach the server (${err.message})`, 0);
  }
  if (!response.ok) {
    const detail = await detailOf(response);
    throw new ApiError(`${url} answered ${response.status}: ${detail}`, response.status, detail);
  }
  if (blob) return response.blob();
  if (response.status === 204) return null;
  return response.json();
}

/**
 * A POST with a JSON body.
 * @param {string} url @param {unknown} body @param {CallOptions} [options]
 */
function post(url, body, options) {
  return request(url, { ...options, method: "POST", body });
}

/**
 * All built-in systems, in the order of the course.
 * @param {CallOptions} [options] @returns {Promise<System[]>}
 */
export function listSystems(options) {
  return request(`${API}/systems`, options);
}

/**
 * One system's description.
 * @param {string} id @param {CallOptions} [options] @returns {Promise<System>}
 */
export function getSystem(id, options) {
  return request(systemUrl(id), options);
}

/**
 * One system's derivation (may take a few seconds the first time for large systems).
 * @param {string} id @param {CallOptions} [options] @returns {Promise<Derivation>}
 */
export function getDerivation(id, options) {
  return request(derivationUrl(id), options);
}

/**
 * Numbers at one state: `{mass_matrix, coriolis_matrix, gravity, bias, kinetic_energy, …}`.
 * @param {string} id @param {DynamicsRequest} body @param {CallOptions} [options]
 * @returns {Promise<Dynamics>}
 */
export function postDynamics(id, body, options) {
  return post(`${systemUrl(id)}/dynamics`, body, options);
}

/**
 * The parameter values put into D, C, g, B and the equations (LaTeX), and θ evaluated:
 * `{params, results: {mass_matrix: {latex, …}, …}, parameter_vector, base_parameters, notes}`.
 * @param {string} id @param {SubstituteRequest} body @param {CallOptions} [options]
 * @returns {Promise<Substituted>}
 */
export function postSubstitute(id, body, options) {
  return post(`${systemUrl(id)}/substitute`, body, options);
}

/**
 * A computed trajectory: `{t, q, qd, kinetic_energy, potential_energy, power, work, …}`.
 * @param {string} id @param {SimulateRequest} body @param {CallOptions} [options]
 * @returns {Promise<Trajectory>}
 */
export function postSimulate(id, body, options) {
  return post(`${systemUrl(id)}/simulate`, body, options);
}

/**
 * Start a live session: `{id, viewer_url, stream_url, …state}`.
 * @param {SessionRequest} body @param {CallOptions} [options]
 * @returns {Promise<SessionCreated>}
 */
export function createSession(body, options) {
  return post(`${API}/sessions`, body, options);
}

/**
 * A live session's state and settings (404 once it has ended or the server restarted).
 * @param {string} id @param {CallOptions} [options] @returns {Promise<SessionState>}
 */
export function getSession(id, options) {
  return request(sessionUrl(id), options);
}

/**
 * Point the session's 3D views at the whole system again (the page's Frame button).
 * @param {string} id @param {CallOptions} [options]
 */
export function frameViewer(id, options) {
  return request(`/viewer/${encodeURIComponent(id)}/frame`, { ...options, method: "POST" });
}

/**
 * Change a live session (`{params, input, q0, qd0, running, reset, speed}`, any subset).
 * @param {string} id @param {SessionPatch} body @param {CallOptions} [options]
 * @returns {Promise<SessionState>}
 */
export function patchSession(id, body, options) {
  return request(sessionUrl(id), { ...options, method: "PATCH", body });
}

/**
 * Have the session's 3D view play back two motions — the true system along `expected`,
 * a translucent ghost along `answer` — instead of the live one (which waits, paused).
 * @param {string} id @param {PlaybackRequest} body @param {CallOptions} [options]
 * @returns {Promise<Playback>}
 */
export function startPlayback(id, body, options) {
  return request(`${sessionUrl(id)}/playback`, { ...options, method: "PUT", body });
}

/**
 * Play, pause or go to a time of the session's playback (`{time?, playing?}`).
 * @param {string} id @param {PlaybackPatch} body @param {CallOptions} [options]
 * @returns {Promise<Playback>}
 */
export function seekPlayback(id, body, options) {
  return request(`${sessionUrl(id)}/playback`, { ...options, method: "PATCH", body });
}

/**
 * End the session's playback: the live motion resumes (a 404 — none, or no session —
 * is nothing to report).
 * @param {string} id
 */
export function endPlayback(id) {
  return request(`${sessionUrl(id)}/playback`, { method: "DELETE" }).catch(() => null);
}

/**
 * End a session when the page goes away; `keepalive` lets the request outlive the page,
 * and no one is left to tell if it fails.
 * @param {string} id
 */
export function endSession(id) {
  return request(sessionUrl(id), { method: "DELETE", keepalive: true }).catch(() => null);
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

/**
 * All lessons, sorted by (chapter, order); a broken one carries its error in `broken`.
 * @param {CallOptions} [options] @returns {Promise<LessonSummary[]>}
 */
export function listLessons(options) {
  return request(`${API}/lessons`, options);
}

/**
 * One lesson: text, objectives and exercises as HTML, parameters, steps, prev / next;
 * with `student`, its exercises with `variants:` at that student's numbers (and the
 * sliders' `params` there too).
 * @param {string} slug @param {CallOptions & {student?: string}} [options]
 * @returns {Promise<Lesson>}
 */
export function getLesson(slug, options = {}) {
  const { student, ...rest } = options;
  const query = student ? `?student=${encodeURIComponent(student)}` : "";
  return request(`${API}/lessons/${encodeURIComponent(slug)}${query}`, rest);
}

function exerciseUrl(id) {
  return `${API}/exercises/${encodeURIComponent(id)}`;
}

/**
 * How the server reads an answer (`{answer, format, student?}`): `{ok: true, latex}` or
 * `{ok: false, error, column}`.
 * @param {string} id @param {InterpretRequest} body @param {CallOptions} [options]
 * @returns {Promise<Interpreted>}
 */
export function interpretAnswer(id, body, options) {
  return post(`${exerciseUrl(id)}/interpret`, body, options);
}

/**
 * Check an answer: `{status, score, feedback, interpreted_latex, diagnosis}` (429: wait).
 * @param {string} id @param {CheckRequest} body @param {CallOptions} [options]
 * @returns {Promise<CheckReply>}
 */
export function checkAnswer(id, body, options) {
  return post(`${exerciseUrl(id)}/check`, body, options);
}

/**
 * The model an answer implies, simulated beside the true one: `{t, expected: {q, energy},
 * answer: {q, energy}, diagnoses: [{kind, message, message_html}], diverges_at, …}`
 * (422: the answer makes no model, and why).
 * @param {string} id @param {MotionRequest} body @param {CallOptions} [options]
 * @returns {Promise<MotionReply>}
 */
export function postMotion(id, body, options) {
  return post(`${exerciseUrl(id)}/motion`, body, options);
}

// --- the lessons' widgets (web/js/widgets/) ---------------------------------------------

/**
 * The action S[q + εδ] around the true motion (the "action" widget).
 * @param {string} id @param {ActionRequest} body @param {CallOptions} [options]
 * @returns {Promise<ActionReply>}
 */
export function postAction(id, body, options) {
  return post(`${systemUrl(id)}/action`, body, options);
}

/**
 * The parametrizations of θ the identification offers for a system (the "identify" widget).
 * @param {string} id @param {CallOptions} [options] @returns {Promise<IdentifyForms>}
 */
export function getIdentifyForms(id, options) {
  return request(`${systemUrl(id)}/identify`, options);
}

/**
 * Least-squares θ from a simulated, noisy experiment.
 * @param {string} id @param {IdentifyRequest} body @param {CallOptions} [options]
 * @returns {Promise<IdentifyReply>}
 */
export function postIdentify(id, body, options) {
  return post(`${systemUrl(id)}/identify`, body, options);
}

/**
 * The PUMA 560's abbreviated constants beside the printed table (the "puma-constants" widget).
 * @param {string} id @param {CallOptions} [options] @returns {Promise<PumaConstants>}
 */
export function getPumaConstants(id, options) {
  return request(`${systemUrl(id)}/puma-constants`, options);
}

/**
 * The gravity torques of the engine and of the printed formulas, swept over one joint.
 * @param {string} id @param {PumaGravityRequest} body @param {CallOptions} [options]
 * @returns {Promise<PumaGravity>}
 */
export function postPumaGravity(id, body, options) {
  return post(`${systemUrl(id)}/puma-gravity`, body, options);
}

/**
 * The fingertip Jacobians of a hand's fingers as LaTeX (the "grasp" widget).
 * @param {string} id @param {CallOptions} [options] @returns {Promise<GraspModel>}
 */
export function getGraspModel(id, options) {
  return request(`${systemUrl(id)}/grasp`, options);
}

/**
 * Fingertip forces from joint torques, and the balance of the held box.
 * @param {string} id @param {GraspRequest} body @param {CallOptions} [options]
 * @returns {Promise<GraspReply>}
 */
export function postGrasp(id, body, options) {
  return post(`${systemUrl(id)}/grasp`, body, options);
}

// --- the instructor's page and the development mode ------------------------------------

/**
 * The attempts per exercise (the instructor page); 401 when `token` is not accepted.
 * @param {string} token @returns {Promise<InstructorSummary>}
 */
export function getInstructorSummary(token) {
  return request(`${API}/instructor/summary`, { token });
}

/**
 * New variants for one student (`{student}`) or, with `{}`, for the whole course.
 * @param {string} token @param {ReseedRequest} body @returns {Promise<ReseedReply>}
 */
export function postReseed(token, body) {
  return request(`${API}/instructor/reseed`, { token, method: "POST", body });
}

/**
 * Every attempt as a CSV file (a Blob, for the page to save).
 * @param {string} token @returns {Promise<Blob>}
 */
export function getAttemptsCsv(token) {
  return request(`${API}/instructor/attempts.csv`, { token, blob: true });
}

/**
 * Whether the server runs in development mode (`lagrangelab serve --reload-content`).
 * @returns {Promise<{reload_content: boolean}>}
 */
export function getDevMode() {
  return request(`${API}/dev/mode`);
}

/** URL of the server-sent events that name the lesson and system files saved. */
export const CONTENT_EVENTS_URL = `${API}/dev/content-events`;
