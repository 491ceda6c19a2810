// The share link: the system is the path, parameters and initial state the query
// (`?m2=1.2&q0=0.1,0.2`), so a pasted link reopens the same view.

/** Parameter values and initial state from the page's own URL (unknown names ignored). */
export function readShared(search, parameters, n) {
  const query = new URLSearchParams(search);
  /** @type {Record<string, number>} */
  const params = {};
  for (const p of parameters) {
    const raw = query.get(p.name);
    const value = raw === null ? NaN : Number(raw);
    if (Number.isFinite(value)) params[p.name] = value;
  }
  return { params, q0: vector(query.get("q0"), n), qd0: vector(query.get("qd0"), n) };
}

function vector(raw, n) {
  if (!raw) return null;
  const v = raw.split(",").map(Number);
  return v.length === n && v.every(Number.isFinite) ? v : null;
}

/**
 * The link to this view: only parameters that differ from their defaults, to keep it short.
 * @param {string} base  the page's address without a query (origin + path)
 */
export function shareUrl(base, parameters, params, q0, qd0) {
  const query = new URLSearchParams();
  for (const p of parameters) {
    if (params[p.name] !== undefined && params[p.name] !== p.default) {
      query.set(p.name, String(params[p.name]));
    }
  }
  if (q0 && q0.some((x) => x !== 0)) query.set("q0", q0.join(","));
  if (qd0 && qd0.some((x) => x !== 0)) query.set("qd0", qd0.join(","));
  const text = query.toString();
  return `${base}${text ? `?${text}` : ""}`;
}
