// CSRF for every state-changing request the page makes: same-origin fetch() calls send the
// X-CSRF-Token header, and POST forms get a hidden csrf_token field, both from the lf_csrf cookie.
(function () {
  "use strict";
  const SAFE = new Set(["GET", "HEAD", "OPTIONS"]);
  const token = () => (document.cookie.match(/(?:^|;\s*)lf_csrf=([^;]+)/) || [])[1] || "";

  const originalFetch = window.fetch.bind(window);
  window.fetch = function (input, init) {
    const options = init || {};
    const method = (options.method || (input instanceof Request ? input.method : "GET")).toUpperCase();
    const url = new URL(input instanceof Request ? input.url : String(input), window.location.href);
    if (!SAFE.has(method) && url.origin === window.location.origin && token()) {
      const headers = new Headers(options.headers || (input instanceof Request ? input.headers : undefined));
      headers.set("X-CSRF-Token", token());
      return originalFetch(input, { ...options, headers });
    }
    return originalFetch(input, init);
  };

  document.addEventListener("submit", (event) => {
    const form = event.target;
    // getAttribute, not form.method: a field named "method" would shadow the property (DOM clobbering).
    const method = (form.getAttribute("method") || "get").toLowerCase();
    if (!(form instanceof HTMLFormElement) || method !== "post" || !token()) return;
    let field = form.querySelector("input[name=csrf_token]");
    if (!field) {
      field = document.createElement("input");
      field.type = "hidden";
      field.name = "csrf_token";
      form.appendChild(field);
    }
    field.value = token();
  }, true);
})();
