// The REST API of cmdshape's server, as the page uses it: a fetch wrapper that turns the
// error envelope {"error": {"code", "message", "field"}} into an ApiError, one function per
// endpoint, and downloads. Nothing here knows about the page's controls. The live routes
// (design, sensitivity) go over the live channel (live.js) while it is open.

import * as live from "./live.js";

/** An error the server (or the network) reported, with the request field at fault. */
export class ApiError extends Error {
  constructor(status, code, message, field = null, retryAfter = null) {
    super(message);
    this.name = "ApiError";
    this.status = status;
    this.code = code;
    this.field = field;
    this.retryAfter = retryAfter;
  }
}

async function send(path, { method = "GET", body, signal, accept } = {}) {
  const headers = {};
  if (body !== undefined) headers["content-type"] = "application/json";
  if (accept) headers.accept = accept;
  let res;
  try {
    res = await fetch(path, {
      method,
      headers,
      body: body === undefined ? undefined : JSON.stringify(body),
      signal,
    });
  } catch (e) {
    if (e.name === "AbortError") throw e;
    throw new ApiError(0, "network", `cannot reach the server (${e.message})`);
  }
  if (!res.ok) {
    let envelope = null;
    try {
      envelope = await res.json();
    } catch {
      // not JSON: fall back to the status line
    }
    const err = envelope && envelope.error ? envelope.error : {};
    throw new ApiError(
      res.status,
      err.code || `http_${res.status}`,
      err.message || `${res.status} ${res.statusText}`,
      err.field || null,
      res.headers.get("retry-after"),
    );
  }
  return res;
}

/**
 * JSON in, JSON out; throws ApiError (or AbortError when `signal` aborts). `opts.timing`, an
 * object, gets the `performance.now()` of each stage: `sent` (fetch called), `head` (the
 * response's head arrived), `body` (its text), `parsed`.
 */
export async function api(path, opts = {}) {
  const timing = opts.timing ?? {};
  timing.sent = performance.now();
  const res = await send(path, opts);
  timing.head = performance.now();
  if (res.status === 204) return null;
  const text = await res.text();
  timing.body = performance.now();
  const value = text ? JSON.parse(text) : null;
  timing.parsed = performance.now();
  return value;
}

/** The error of a non-2xx answer's envelope. */
function apiError(status, envelope) {
  const err = envelope?.error ?? {};
  return new ApiError(status, err.code || `http_${status}`, err.message || `HTTP ${status}`, err.field || null);
}

/**
 * POST `body` to live route `path` (JSON in, JSON out, as `api`): over the live channel when
 * it is open (`timing.via` = "socket"), else — or if it closes before answering — as a POST.
 */
async function livePost(path, body, signal, timing = {}) {
  const post = () => api(path, { method: "POST", body, signal, timing });
  const sent = live.send(path, body, { signal, timing, retry: () => post().then((b) => ({ status: 200, body: b })) });
  if (!sent) return post();
  const { status, body: answer } = await sent;
  if (status < 200 || status >= 300) throw apiError(status, answer);
  return answer;
}

export const defaults = (signal) => api("/api/defaults", { signal });
export const design = (request, signal, timing) => livePost("/api/design", request, signal, timing);
export const sensitivity = (body, signal) => livePost("/api/sensitivity", body, signal);
export const modes = (theta2List, signal) =>
  api(`/api/modes?theta2=${theta2List.map((v) => +v.toFixed(4)).join(",")}`, {
    signal,
  });
export const startSimulation = (body) =>
  api("/api/simulate", { method: "POST", body });
export const startSweep = (body) => api("/api/sweep", { method: "POST", body });
export const startOptimize = (body) => api("/api/optimize", { method: "POST", body });
export const job = (id, signal) =>
  api(`/api/jobs/${encodeURIComponent(id)}`, { signal });
export const cancelJob = (id) =>
  api(`/api/jobs/${encodeURIComponent(id)}`, { method: "DELETE" });
export const jobResultUrl = (id, format) =>
  `/api/jobs/${encodeURIComponent(id)}/result${format ? `?format=${format}` : ""}`;

/** The body of `path` as text (a CSV), throwing ApiError as `api` does. */
export async function fetchText(path, { method = "GET", body } = {}) {
  const res = await send(path, { method, body });
  return res.text();
}

/** Saves `text` as the file `name`, one click for the user. */
export function save(name, text, type = "text/csv") {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = document.createElement("a");
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
  return name;
}
