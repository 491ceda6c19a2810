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
  constructor(message, status) {
    super(message);
    this.name = "ApiError";
    this.status = status;
  }
}

async function getJson(url, { signal } = {}) {
  let response;
  try {
    response = await fetch(url, { headers: { Accept: "application/json" }, signal });
  } catch (err) {
    if (err.name === "AbortError") throw err;
    throw new ApiError(`cannot reach the server (${err.message})`, 0);
  }
  if (!response.ok) {
    let detail = response.statusText;
    try {
      const body = await response.json();
      if (typeof body.detail === "string") detail = body.detail;
      else if (Array.isArray(body.detail)) detail = body.detail.map((d) => d.msg).join("; ");
    } catch {
      // not JSON: keep the status text
    }
    throw new ApiError(`${url} answered ${response.status}: ${detail}`, response.status);
  }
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
