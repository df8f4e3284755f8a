// Account pages: the admin's user list (/admin) and one's own API tokens (/account).
// Every change goes through the JSON API (/api/users, /api/auth/tokens); csrf.js adds the CSRF header.
// Errors show the server's own message (e.g. "you cannot demote or disable your own account").
(function () {
  "use strict";
  const $ = (id) => document.getElementById(id);

  const call = (method, url, body) => window.LFApi.json(method, url, body, "nothing was changed");
  const describe = window.LFApi.describe;

  const cell = (text, className) => {
    const td = document.createElement("td");
    td.textContent = text;
    if (className) td.className = className;
    return td;
  };
  const when = (iso) => (iso ? iso.slice(0, 19).replace("T", " ") : "never");

  // ---- /admin: users ----
  function userRow(user, me, roles) {
    const tr = document.createElement("tr");
    tr.dataset.userId = String(user.id);
    tr.dataset.username = user.username;
    tr.appendChild(cell(String(user.id)));
    const name = cell(user.username, "username");
    if (user.id === me) {
      const you = document.createElement("span");
      you.className = "hint";
      you.textContent = " (you)";
      name.appendChild(you);
    }
    tr.appendChild(name);
    const select = document.createElement("select");
    select.className = "user-role";
    select.setAttribute("aria-label", `Role of ${user.username}`);
    for (const role of roles) {
      const option = new Option(role, role, false, role === user.role);
      select.appendChild(option);
    }
    const roleCell = document.createElement("td");
    roleCell.appendChild(select);
    tr.appendChild(roleCell);
    tr.appendChild(cell(user.disabled ? "disabled" : "active", "user-state"));
    const toggle = document.createElement("button");
    toggle.type = "button";
    toggle.className = user.disabled ? "user-toggle" : "user-toggle danger";
    toggle.dataset.disabled = String(user.disabled);
    toggle.textContent = user.disabled ? "Enable" : "Disable";
    const toggleCell = document.createElement("td");
    toggleCell.appendChild(toggle);
    tr.appendChild(toggleCell);
    return tr;
  }

  function initUsers() {
    const table = $("users");
    if (!table) return;
    const me = Number(table.dataset.me);
    const roles = Array.from(document.querySelectorAll("#new-user select[name=role] option"), (o) => o.value);
    const status = (text) => { $("users-status").textContent = text; $("users-error").textContent = ""; };
    const fail = (text) => { $("users-error").textContent = text; $("users-status").textContent = ""; };

    async function reload() {
      const res = await call("GET", "/api/users");
      if (!res.ok) { fail(describe(res)); return; }
      $("user-rows").replaceChildren(...res.data.map((u) => userRow(u, me, roles)));
    }

    async function change(row, body, done) {
      const res = await call("PATCH", `/api/users/${row.dataset.userId}`, body);
      if (!res.ok) fail(`${row.dataset.username}: ${describe(res)}`);
      else status(`${row.dataset.username}: ${done}`);
      await reload(); // on failure this puts back what the server still has
    }

    $("user-rows").addEventListener("change", (ev) => {
      if (!ev.target.classList.contains("user-role")) return;
      const row = ev.target.closest("tr");
      change(row, { role: ev.target.value }, `role is now ${ev.target.value}`);
    });
    $("user-rows").addEventListener("click", (ev) => {
      const button = ev.target.closest("button.user-toggle");
      if (!button) return;
      const disable = button.dataset.disabled !== "true";
      button.disabled = true;
      change(button.closest("tr"), { disabled: disable }, disable ? "disabled" : "enabled");
    });
    $("new-user").addEventListener("submit", async (ev) => {
      ev.preventDefault();
      const form = ev.target;
      const f = form.elements; // not form.role: that is the ARIA role property (DOM clobbering)
      const body = { username: f.username.value.trim(), password: f.password.value, role: f.role.value };
      $("new-user-error").textContent = "";
      const res = await call("POST", "/api/users", body);
      if (!res.ok) { $("new-user-error").textContent = describe(res); return; }
      form.reset();
      status(`created ${res.data.username} (${res.data.role})`);
      await reload();
    });
    $("reset-password").addEventListener("submit", async (ev) => {
      ev.preventDefault();
      const f = ev.target.elements;
      $("reset-password-error").textContent = "";
      const res = await call("PATCH", `/api/users/${f.user.value}`, { password: f.password.value });
      if (!res.ok) { $("reset-password-error").textContent = describe(res); return; }
      ev.target.reset();
      status(`${res.data.username}: password reset; a new one must be chosen at the next login`);
    });
  }

  // ---- /account: own password ----
  function initPassword() {
    const form = $("change-password");
    if (!form) return;
    form.addEventListener("submit", async (ev) => {
      ev.preventDefault();
      const f = form.elements;
      $("password-error").textContent = ""; $("password-status").textContent = "";
      if (f.new_password.value !== f.repeat.value) { $("password-error").textContent = "the two new passwords differ"; return; }
      const res = await call("POST", "/api/auth/password", {
        current_password: f.current_password.value, new_password: f.new_password.value,
      });
      if (!res.ok) { $("password-error").textContent = describe(res); return; }
      form.reset();
      $("password-status").textContent = "Password changed; your other browsers are signed out.";
      if ($("must-change")) $("must-change").hidden = true;
    });
  }

  // ---- /account: own API tokens ----
  function tokenRow(token) {
    const tr = document.createElement("tr");
    tr.dataset.tokenId = String(token.id);
    tr.append(cell(String(token.id)), cell(token.name, "token-name"), cell(when(token.created_at)),
      cell(when(token.last_used_at)));
    const revoke = document.createElement("button");
    revoke.type = "button";
    revoke.className = "token-revoke danger";
    revoke.textContent = "Revoke";
    const td = document.createElement("td");
    td.appendChild(revoke);
    tr.appendChild(td);
    return tr;
  }

  function initTokens() {
    if (!$("tokens")) return;
    const fail = (text) => { $("tokens-error").textContent = text; };

    async function reload() {
      const res = await call("GET", "/api/auth/tokens");
      if (!res.ok) { fail(describe(res)); return; }
      $("token-rows").replaceChildren(...res.data.map(tokenRow));
      $("tokens-empty").hidden = res.data.length > 0;
    }

    $("token-rows").addEventListener("click", async (ev) => {
      const button = ev.target.closest("button.token-revoke");
      if (!button) return;
      button.disabled = true;
      fail("");
      const res = await call("DELETE", `/api/auth/tokens/${button.closest("tr").dataset.tokenId}`);
      if (!res.ok) fail(describe(res));
      await reload();
    });
    $("new-token").addEventListener("submit", async (ev) => {
      ev.preventDefault();
      const form = ev.target;
      $("new-token-error").textContent = "";
      const res = await call("POST", "/api/auth/tokens", { name: form.elements.name.value.trim() });
      if (!res.ok) { $("new-token-error").textContent = describe(res); return; }
      form.reset();
      $("new-token-value").textContent = res.data.token;
      $("new-token-box").hidden = false;
      await reload();
    });
    $("copy-token").addEventListener("click", async () => {
      try {
        await navigator.clipboard.writeText($("new-token-value").textContent);
        $("copy-token").textContent = "Copied";
      } catch (_) { // no clipboard permission (plain HTTP): select the text for Ctrl+C instead
        window.getSelection().selectAllChildren($("new-token-value"));
      }
    });
  }

  document.addEventListener("DOMContentLoaded", () => { initUsers(); initTokens(); initPassword(); });
})();
