// The live channel (docs/api.md, "The live channel"): one WebSocket to GET /api/live that
// carries the page's live requests — a slider step's design, the robot's simulation of it —
// each answered as one message, exactly as its POST would be. A step over `fetch` pays the
// browser's per-request work on the page's main thread (a URL loader, the response's head and
// body as separate tasks); over the open socket a request is one message each way. While the
// socket is not open (connecting, refused, closed) the caller sends the POST instead.

/** After the socket failed to open, the page waits this long before trying again. */
const RETRY_AFTER_MS = 5000;

let socket = null; // the WebSocket, open or opening
let failedAt = -Infinity;
let nextId = 1;
const waiting = new Map(); // message id → {resolve, reject, timing}

/** Opens the socket unless it is open, opening, or failed in the last RETRY_AFTER_MS. */
export function connect() {
  if (socket || performance.now() - failedAt < RETRY_AFTER_MS) return;
  const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/api/live`);
  socket = ws;
  ws.onmessage = (e) => {
    const at = performance.now();
    const m = JSON.parse(e.data);
    const w = waiting.get(m.id);
    if (!w) return; // aborted
    waiting.delete(m.id);
    Object.assign(w.timing, { head: at, body: at, parsed: performance.now(), serverMs: m.server_ms, via: "socket" });
    w.resolve({ status: m.status, body: m.body });
  };
  ws.onerror = () => {
    failedAt = performance.now();
  };
  ws.onclose = () => {
    if (socket === ws) socket = null;
    // the answers still owed are asked again over POST (the caller's `retry`)
    for (const w of waiting.values()) w.retry();
    waiting.clear();
  };
}

/**
 * Sends `body` to POST route `path` over the socket: a Promise of {status, body}, or null when
 * the socket is not open (the caller then POSTs; the socket is opened for the next request).
 * `retry()` is called instead of settling if the socket closes before the answer; `signal`
 * aborts as fetch's does; `timing` gets `sent`, `head`, `body`, `parsed`, `serverMs`, `via`.
 */
export function send(path, body, { signal, timing = {}, retry }) {
  if (!socket || socket.readyState !== WebSocket.OPEN) {
    connect();
    return null;
  }
  const id = nextId++;
  return new Promise((resolve, reject) => {
    const abort = () => {
      waiting.delete(id);
      reject(new DOMException("aborted", "AbortError"));
    };
    if (signal?.aborted) return abort();
    signal?.addEventListener("abort", abort, { once: true });
    const done = (f) => (v) => {
      signal?.removeEventListener("abort", abort);
      f(v);
    };
    waiting.set(id, { resolve: done(resolve), reject: done(reject), retry: () => retry().then(done(resolve), done(reject)), timing });
    timing.sent = performance.now();
    socket.send(JSON.stringify({ id, path, body }));
  });
}
