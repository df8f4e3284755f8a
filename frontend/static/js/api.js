// JSON requests to our API for every page script: one result shape, {ok, status, data}, whether the server
// answered with an error, with a non-JSON body, or not at all (offline), and the server's message for it.
(function () {
  "use strict";

  /** method + url (+ JSON body) -> {ok, status, data}; offline: status 0 and `offline` as the detail. */
  async function json(method, url, body, offline) {
    const res = await fetch(url, {
      method,
      headers: body ? { "Content-Type": "application/json" } : {},
      body: body ? JSON.stringify(body) : undefined,
    }).catch(() => null);
    if (!res) return { ok: false, status: 0, data: { detail: `the server is not reachable: ${offline}` } };
    let data = null;
    try { data = await res.json(); } catch (_) { /* an empty or HTML body: the status says enough */ }
    return { ok: res.ok, status: res.status, data };
  }

  /** What went wrong, in the server's words: a string detail, or a 422's field errors as "field: message; ...". */
  function describe(res) {
    const detail = res.data && res.data.detail;
    if (typeof detail === "string") return detail;
    if (Array.isArray(detail)) return detail.map((e) => `${(e.loc || []).slice(-1)[0]}: ${e.msg}`).join("; ");
    return `request failed (HTTP ${res.status})`;
  }

  window.LFApi = { json, describe };
})();
